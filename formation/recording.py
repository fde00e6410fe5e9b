"""rerun recording of a formation run: the only module that imports rerun (CONVENTIONS §9).

`Recorder` writes a `.rrd` file (optionally also streaming to a viewer) and takes plain numpy
arrays and dicts, so the run loop decides *when* to record (an interval, see docs/recording.md)
and this module decides *how*. rerun is imported lazily: a disabled recorder never imports it,
and every method of a disabled recorder returns before building any archetype.

Entity paths (time line `step`, a sequence):

| path | archetype | what |
|---|---|---|
| `world` (static) | Transform3D | y-flip, so rerun's y-down 2-D view shows the world y-up |
| `world/arena`, `world/walls`, `world/track` (static) | Boxes2D, LineStrips2D | arena, walls, line |
| `world/robots` | Points2D | robot discs (radius = body radius), labelled by name |
| `world/headings` | LineStrips2D | centre-to-rim heading ticks |
| `world/trails` | LineStrips2D | last `trail_length` recorded positions per robot |
| `world/cones` | LineStrips2D | outlines of the active IR cones (finite reading) in red |
| `heatmaps/<agent_id>` | Image | state visits, log10 share coloured (white = never visited) |
| `heatmaps/<agent_id>/optimal`, `.../block_3x3` (static) | Boxes2D | optimal cell, its 3x3 block |
| `metrics/<name>` | Scalars | e.g. `metrics/follower_1/reward`, batched with `send_columns` |
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

TRAIL_LENGTH = 200
"""Default number of recorded poses kept per robot for its trail."""
SCALAR_BATCH = 64
"""Default number of rows buffered per scalar series before one `send_columns` call."""
SHARE_FLOOR = 1e-4
"""Visit share mapped to the bottom of the log colour scale (1.0 maps to the top)."""

LEADER_RGB = (230, 110, 20)
"""Leader colour (orange)."""
FOLLOWER_RGB = ((31, 119, 180), (44, 160, 44), (148, 103, 189), (23, 190, 207), (140, 86, 75), (227, 119, 194))
"""Follower colours, cycled (tab10 blue, green, purple, cyan, brown, pink)."""
CONE_RGBA = (220, 30, 30, 220)
"""Active IR cone outline colour (red, like the poster's V-REP cones)."""
TRACK_RGB = (120, 120, 120)
"""Colour of the line the leader follows."""
WALL_RGB = (60, 60, 60)
"""Colour of the walls."""

_MODULES: dict[str, ModuleType] = {}


def _rerun() -> tuple[ModuleType, ModuleType]:
    """Import rerun and its blueprint module on first use (the import takes ~0.5 s)."""
    if not _MODULES:
        _MODULES["rr"] = importlib.import_module("rerun")
        _MODULES["rrb"] = importlib.import_module("rerun.blueprint")
    return _MODULES["rr"], _MODULES["rrb"]


# --------------------------------------------------------------------------- pure geometry


def heading_ticks(poses: np.ndarray, length: float) -> np.ndarray:
    """(N, 2, 2) segments from each robot centre to `length` ahead along its heading."""
    poses = np.asarray(poses, dtype=np.float64)
    ticks = np.empty((len(poses), 2, 2))
    ticks[:, 0] = poses[:, :2]
    ticks[:, 1, 0] = poses[:, 0] + length * np.cos(poses[:, 2])
    ticks[:, 1, 1] = poses[:, 1] + length * np.sin(poses[:, 2])
    return ticks


def cone_outlines(
    poses: np.ndarray,
    distances: np.ndarray,
    bearings: np.ndarray,
    *,
    aperture_rad: float,
    range_m: float,
    body_radius: float = 0.0,
    n_arc: int = 9,
) -> np.ndarray:
    """Closed sector outlines (A, n_arc + 2, 2) of the A sensors with a finite reading.

    A sensor sits on the body rim at `body_radius` from the centre, at `heading + bearing`;
    its cone opens `aperture_rad` in total (± aperture/2) and reaches `range_m` from the
    sensor. Each outline runs apex, arc (n_arc points, clockwise to counter-clockwise), apex.
    Rows are ordered robot-major, then sensor.
    """
    poses = np.asarray(poses, dtype=np.float64)
    robot, sensor = np.nonzero(np.isfinite(np.asarray(distances, dtype=np.float64)))
    direction = poses[robot, 2] + np.asarray(bearings, dtype=np.float64)[sensor]
    outlines = np.empty((len(robot), n_arc + 2, 2))
    apex = outlines[:, 0]
    apex[:, 0] = poses[robot, 0] + body_radius * np.cos(direction)
    apex[:, 1] = poses[robot, 1] + body_radius * np.sin(direction)
    angles = direction[:, None] + np.linspace(-aperture_rad / 2, aperture_rad / 2, n_arc)[None, :]
    outlines[:, 1:-1, 0] = apex[:, None, 0] + range_m * np.cos(angles)
    outlines[:, 1:-1, 1] = apex[:, None, 1] + range_m * np.sin(angles)
    outlines[:, -1] = apex
    return outlines


def closed_loop(points_xy: np.ndarray) -> np.ndarray:
    """The polyline with its first point repeated at the end (unless it already is)."""
    points_xy = np.asarray(points_xy, dtype=np.float64)
    if len(points_xy) == 0 or np.array_equal(points_xy[0], points_xy[-1]):
        return points_xy
    return np.concatenate([points_xy, points_xy[:1]])


# --------------------------------------------------------------------------- heatmap colours


TURBO_ANCHORS_RGB = np.array(
    [
        [48, 18, 59], [64, 64, 162], [70, 107, 227], [66, 148, 255], [40, 188, 235], [24, 221, 194],
        [50, 242, 152], [109, 254, 98], [164, 252, 60], [205, 236, 52], [238, 207, 58], [253, 172, 52],
        [251, 126, 33], [235, 80, 14], [208, 47, 5], [169, 22, 1], [122, 4, 3],
    ],
    dtype=np.float64,
)
"""Google's Turbo colour map sampled at t = 0, 1/16, ..., 1 (blue -> green -> yellow -> red)."""


def turbo_rgb(t: np.ndarray) -> np.ndarray:
    """Turbo colour as uint8 RGB (..., 3) for t in [0, 1] (clipped), by linear interpolation.

    Within 3 % of matplotlib's `turbo` (checked in tests), so the viewer's heatmaps and the
    `report.py` figures share one colour scale without this module importing matplotlib.
    """
    t = np.clip(np.asarray(t, dtype=np.float64), 0.0, 1.0)
    knots = np.linspace(0.0, 1.0, len(TURBO_ANCHORS_RGB))
    rgb = np.stack([np.interp(t, knots, TURBO_ANCHORS_RGB[:, k]) for k in range(3)], axis=-1)
    return np.round(rgb).astype(np.uint8)


def log_share_position(visits: np.ndarray, floor: float = SHARE_FLOOR) -> np.ndarray:
    """Position in [0, 1] of each cell's share on the log scale [floor, 1] (NaN if never visited)."""
    visits = np.asarray(visits, dtype=np.float64)
    total = visits.sum()
    with np.errstate(divide="ignore", invalid="ignore"):
        share = visits / total if total > 0 else np.zeros_like(visits)
        position = 1.0 - np.log10(np.clip(share, floor, 1.0)) / np.log10(floor)
    position[visits <= 0] = np.nan
    return position


_TURBO_LUT = turbo_rgb(np.linspace(0.0, 1.0, 256))
"""Turbo at 256 evenly spaced positions: heatmap colours by table look-up."""


def heatmap_image(visits: np.ndarray, floor: float = SHARE_FLOOR) -> np.ndarray:
    """RGB image (n_angle, n_distance, 3) uint8 of a (n_distance, n_angle) visit histogram.

    Columns are distance tiles (left = most negative error), rows are angle tiles with the most
    positive (leftward) angular error at the top, like `report.draw_heatmaps`. Colour = Turbo of
    the log10 share on [floor, 1] (256 levels); never-visited cells are white.
    """
    position = log_share_position(visits, floor)
    visited = ~np.isnan(position)
    index = np.zeros(position.shape, dtype=np.intp)
    index[visited] = np.rint(position[visited] * 255)
    rgb = _TURBO_LUT[index]
    rgb[~visited] = 255
    return np.ascontiguousarray(rgb.transpose(1, 0, 2)[::-1])


# --------------------------------------------------------------------------- buffers


class TrailBuffer:
    """Last `length` positions of each of `n_robots` robots in a preallocated ring buffer."""

    def __init__(self, n_robots: int, length: int) -> None:
        if length < 1:
            raise ValueError(f"trail length must be >= 1, got {length}")
        self._ring = np.zeros((n_robots, length, 2))
        self._ordered = np.zeros_like(self._ring)
        self._restart = np.zeros(n_robots, dtype=bool)
        self._head = 0
        self._count = 0

    @property
    def n_robots(self) -> int:
        """Number of robots the buffer was built for."""
        return self._ring.shape[0]

    def clear(self) -> None:
        """Forget every robot's trail (the next push starts new trails)."""
        self._head = 0
        self._count = 0
        self._restart[:] = False

    def restart(self, robot: int) -> None:
        """Make one robot's trail start afresh at its next position (e.g. after a re-placement).

        The next push fills all of that robot's slots with its new position, so its strip keeps
        the shared length but has no segment back to where it was.
        """
        self._restart[robot] = True

    def push(self, positions_xy: np.ndarray) -> None:
        """Append one (n_robots, 2) position row, overwriting the oldest when full."""
        if self._restart.any():
            self._ring[self._restart] = np.asarray(positions_xy)[self._restart, None, :]
            self._restart[:] = False
        self._ring[:, self._head] = positions_xy
        self._head = (self._head + 1) % self._ring.shape[1]
        self._count = min(self._count + 1, self._ring.shape[1])

    def ordered(self) -> np.ndarray:
        """(n_robots, count, 2) positions oldest first (a view into a preallocated buffer)."""
        length = self._ring.shape[1]
        if self._count < length:
            return self._ring[:, : self._count]
        tail = length - self._head
        self._ordered[:, :tail] = self._ring[:, self._head :]
        self._ordered[:, tail:] = self._ring[:, : self._head]
        return self._ordered


class _ScalarSeries:
    """Preallocated (step, value) rows of one scalar series awaiting `send_columns`."""

    __slots__ = ("steps", "values", "count")

    def __init__(self, capacity: int) -> None:
        self.steps = np.zeros(capacity, dtype=np.int64)
        self.values = np.zeros(capacity, dtype=np.float64)
        self.count = 0


# --------------------------------------------------------------------------- schedule


@dataclass(frozen=True, slots=True)
class RecordSchedule:
    """When to record: metrics at a steady interval, the world in short bursts of consecutive steps.

    Robots move up to 0.13 m/s, so one world frame every few hundred steps is a slide show;
    bursts of consecutive steps give smooth animation and trails at a small average cost.
    Defaults keep recording near 5 % of a 10 000 steps/s run (benchmarks/recording.py).
    """

    metrics_every: int = 1_000
    """Env steps between scalar + heatmap frames (0 = never)."""
    world_every: int = 20_000
    """Env steps between the starts of two world bursts (robots, trails, cones; 0 = never)."""
    world_burst: int = 200
    """Consecutive env steps recorded in each world burst."""

    def metrics_due(self, step: int) -> bool:
        """True if scalars and heatmaps should be logged at `step`."""
        return self.metrics_every > 0 and step % self.metrics_every == 0

    def world_due(self, step: int) -> bool:
        """True if robots and cones should be logged at `step`."""
        return self.world_every > 0 and step % self.world_every < self.world_burst

    def burst_starts(self, step: int) -> bool:
        """True on the first step of a world burst (clear the trails there)."""
        return self.world_every > 0 and step % self.world_every == 0


# --------------------------------------------------------------------------- blueprint


def build_blueprint(
    *, arena_half_size: float | None, follower_ids: list[str], metric_names: list[str]
) -> Any:
    """rerun blueprint: arena view | (one heatmap view per follower, one time series per metric).

    Metric names `agent/metric` are grouped by their last component, so e.g. every follower's
    reward shares one plot.
    """
    _, rrb = _rerun()
    bounds = None
    if arena_half_size is not None:
        h = float(arena_half_size) * 1.05
        bounds = rrb.VisualBounds2D(x_range=[-h, h], y_range=[-h, h])
    arena = rrb.Spatial2DView(name="arena", origin="/", contents=["+ /world/**"], visual_bounds=bounds)
    if follower_ids:
        heat = rrb.Grid(*[rrb.Spatial2DView(name=f"{a} visits", origin=f"/heatmaps/{a}") for a in follower_ids])
    else:
        heat = rrb.Spatial2DView(name="visits", origin="/heatmaps")
    groups: dict[str, list[str]] = {}
    for name in metric_names:
        groups.setdefault(name.rsplit("/", 1)[-1], []).append(name)
    if groups:
        series = rrb.Grid(
            *[
                rrb.TimeSeriesView(name=metric, origin="/metrics", contents=[f"+ /metrics/{n}" for n in names])
                for metric, names in groups.items()
            ]
        )
    else:
        series = rrb.TimeSeriesView(name="metrics", origin="/metrics")
    return rrb.Blueprint(
        rrb.Horizontal(arena, rrb.Vertical(heat, series, row_shares=[1, 1]), column_shares=[3, 2]),
        collapse_panels=True,
    )


# --------------------------------------------------------------------------- recorder


class Recorder:
    """Writes a formation run to a rerun `.rrd` file; all methods are no-ops when disabled.

    Arguments:
        path: the `.rrd` file to write (parent folders are created).
        application_id: rerun application id.
        recording_id: rerun recording id (pass one per run: parallel runs otherwise share one).
        enabled: False makes every method return immediately (rerun is not even imported).
        spawn: also start a local viewer and stream to it.
        connect: also stream to a running viewer at this gRPC address
            (e.g. `rerun+http://127.0.0.1:9876/proxy`).
        trail_length: recorded poses kept per robot for its trail.
        scalar_batch: rows buffered per scalar series before it is sent.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        application_id: str = "formation",
        recording_id: str,
        enabled: bool = True,
        spawn: bool = False,
        connect: str | None = None,
        trail_length: int = TRAIL_LENGTH,
        scalar_batch: int = SCALAR_BATCH,
    ) -> None:
        if spawn and connect is not None:
            raise ValueError("choose either spawn=True or connect=ADDR, not both")
        if trail_length < 1 or scalar_batch < 1:
            raise ValueError("trail_length and scalar_batch must be >= 1")
        self.path = Path(path)
        self.enabled = enabled
        self.trail_length = trail_length
        self.scalar_batch = scalar_batch
        self._trails: TrailBuffer | None = None
        self._series: dict[str, _ScalarSeries] = {}
        self._heatmap_ids: list[str] = []
        self._arena_half_size: float | None = None
        self._body_radius = 0.0
        self._robot_colors: np.ndarray | None = None
        self._styled: dict[str, object] = {}
        self._closed = False
        if not enabled:
            return
        rr, _ = _rerun()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._rec = rr.RecordingStream(application_id, recording_id=recording_id)
        sinks = [rr.FileSink(str(self.path))]
        if spawn:
            rr.spawn(connect=False)
            sinks.append(rr.GrpcSink())
        elif connect is not None:
            sinks.append(rr.GrpcSink(connect))
        self._rec.set_sinks(*sinks)
        self._send_blueprint()

    # ----------------------------------------------------------------- helpers

    def _send_blueprint(self) -> None:
        self._rec.send_blueprint(
            build_blueprint(
                arena_half_size=self._arena_half_size,
                follower_ids=self._heatmap_ids,
                metric_names=list(self._series),
            )
        )

    def _colors_for(self, n_robots: int) -> np.ndarray:
        if self._robot_colors is None or len(self._robot_colors) != n_robots:
            rows = [LEADER_RGB] + [FOLLOWER_RGB[i % len(FOLLOWER_RGB)] for i in range(n_robots - 1)]
            self._robot_colors = np.array(rows[:n_robots], dtype=np.uint8)
        return self._robot_colors

    def _static_once(self, entity: str, key: object, archetype: Any) -> None:
        """Log the static (style) part of `entity` once, again only if `key` changes.

        Static components apply at every time, so each frame then sends only what moves
        (positions, strips, pixels): about half the cost of a full archetype per call.
        """
        if entity in self._styled and self._styled[entity] == key:
            return
        self._rec.log(entity, archetype(), static=True)
        self._styled[entity] = key

    # ----------------------------------------------------------------- logging

    def log_static_world(self, track_xy: np.ndarray, walls: np.ndarray, arena_half_size: float) -> None:
        """Static scene: y-flip, square arena outline, walls (W, 4) as x0,y0,x1,y1, closed track (M, 2)."""
        if not self.enabled:
            return
        rr, _ = _rerun()
        rec = self._rec
        h = float(arena_half_size)
        rec.log("world", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
        rec.log("world/arena", rr.Boxes2D(centers=[[0.0, 0.0]], half_sizes=[[h, h]], colors=[[200, 200, 200]]), static=True)
        walls = np.asarray(walls, dtype=np.float64).reshape(-1, 2, 2)
        rec.log("world/walls", rr.LineStrips2D(walls, radii=0.004, colors=[WALL_RGB]), static=True)
        track = closed_loop(track_xy)
        rec.log("world/track", rr.LineStrips2D([track], radii=0.005, colors=[TRACK_RGB], draw_order=1.0), static=True)
        self._arena_half_size = h
        self._send_blueprint()

    def log_robots(self, step: int, poses: np.ndarray, body_radius: float, names: list[str]) -> None:
        """Robot discs with heading ticks and trails at `step`; poses (N, 3), leader first."""
        if not self.enabled:
            return
        rr, _ = _rerun()
        rec = self._rec
        poses = np.asarray(poses, dtype=np.float64)
        if self._trails is None:
            self._trails = TrailBuffer(len(poses), self.trail_length)
        elif self._trails.n_robots != len(poses):
            raise ValueError(f"robot count changed from {self._trails.n_robots} to {len(poses)}")
        self._trails.push(poses[:, :2])
        self._body_radius = float(body_radius)
        colors = self._colors_for(len(poses))
        style = (float(body_radius), tuple(names))
        self._static_once("world/robots", style, lambda: rr.Points2D.from_fields(
            radii=body_radius, colors=colors, labels=names, draw_order=10.0))
        self._static_once("world/headings", style, lambda: rr.LineStrips2D.from_fields(
            radii=0.004, colors=[[20, 20, 20]], draw_order=11.0))
        self._static_once("world/trails", style, lambda: rr.LineStrips2D.from_fields(
            radii=0.0025, colors=colors, draw_order=2.0))
        rec.set_time("step", sequence=int(step))
        rec.log("world/robots", rr.Points2D.from_fields(positions=poses[:, :2]))
        rec.log("world/headings", rr.LineStrips2D.from_fields(strips=heading_ticks(poses, body_radius)))
        rec.log("world/trails", rr.LineStrips2D.from_fields(strips=self._trails.ordered()))

    def clear_trails(self, robot: int | None = None) -> None:
        """Forget all trails (e.g. at the start of a recording burst), or restart one robot's."""
        if not self.enabled or self._trails is None:
            return
        if robot is None:
            self._trails.clear()
        else:
            self._trails.restart(robot)

    def log_cones(
        self,
        step: int,
        poses: np.ndarray,
        distances: np.ndarray,
        bearings: np.ndarray,
        aperture_rad: float,
        range_m: float,
        *,
        body_radius: float | None = None,
    ) -> None:
        """Red outlines of the IR cones with a finite reading (distances (N, 8), inf = nothing).

        The cone apex is on the body rim: `body_radius`, or the radius last given to `log_robots`.
        """
        if not self.enabled:
            return
        rr, _ = _rerun()
        radius = self._body_radius if body_radius is None else float(body_radius)
        outlines = cone_outlines(poses, distances, bearings, aperture_rad=aperture_rad, range_m=range_m, body_radius=radius)
        self._static_once("world/cones", None, lambda: rr.LineStrips2D.from_fields(
            radii=0.0015, colors=[CONE_RGBA], draw_order=5.0))
        self._rec.set_time("step", sequence=int(step))
        self._rec.log("world/cones", rr.LineStrips2D.from_fields(strips=outlines))

    def log_heatmaps(self, step: int, visits: dict[str, np.ndarray]) -> None:
        """One image per follower of its (n_distance, n_angle) visit counts on a log colour scale."""
        if not self.enabled:
            return
        rr, _ = _rerun()
        rec = self._rec
        rec.set_time("step", sequence=int(step))
        new_ids = False
        for agent_id, counts in visits.items():
            if agent_id not in self._heatmap_ids:
                self._heatmap_ids.append(agent_id)
                self._log_heatmap_outlines(agent_id, *np.shape(counts))
                new_ids = True
            image = heatmap_image(counts)
            height, width = image.shape[:2]
            self._static_once(f"heatmaps/{agent_id}", (width, height), lambda: rr.Image.from_fields(
                format=rr.components.ImageFormat(width=width, height=height, color_model="RGB", channel_datatype="U8")))
            rec.log(f"heatmaps/{agent_id}", rr.Image.from_fields(buffer=image.tobytes()))
        if new_ids:
            self._send_blueprint()

    def _log_heatmap_outlines(self, agent_id: str, n_distance: int, n_angle: int) -> None:
        """Static outlines of the optimal (central) cell and its 3x3 block, in image pixels."""
        rr, _ = _rerun()
        column, row = n_distance // 2, n_angle - 1 - n_angle // 2
        self._rec.log(
            f"heatmaps/{agent_id}/optimal",
            rr.Boxes2D(mins=[[column, row]], sizes=[[1, 1]], colors=[[0, 0, 0]], radii=0.04, draw_order=20.0),
            static=True,
        )
        self._rec.log(
            f"heatmaps/{agent_id}/block_3x3",
            rr.Boxes2D(mins=[[column - 1, row - 1]], sizes=[[3, 3]], colors=[[60, 60, 60]], radii=0.025, draw_order=19.0),
            static=True,
        )

    def log_scalars(self, step: int, values: dict[str, float]) -> None:
        """Scalars at `step`, e.g. {"follower_1/reward": -0.2}; sent in batches of `scalar_batch`."""
        if not self.enabled:
            return
        new_names = False
        for name, value in values.items():
            series = self._series.get(name)
            if series is None:
                series = self._series[name] = _ScalarSeries(self.scalar_batch)
                new_names = True
            series.steps[series.count] = step
            series.values[series.count] = value
            series.count += 1
            if series.count == self.scalar_batch:
                self._send_series(name, series)
        if new_names:
            self._send_blueprint()

    def _send_series(self, name: str, series: _ScalarSeries) -> None:
        rr, _ = _rerun()
        n = series.count
        self._rec.send_columns(
            f"metrics/{name}",
            indexes=[rr.TimeColumn("step", sequence=series.steps[:n].copy())],
            columns=rr.Scalars.columns(scalars=series.values[:n].copy()),
        )
        series.count = 0

    def flush(self) -> None:
        """Send buffered scalars and flush the stream (the file stays open)."""
        if not self.enabled or self._closed:
            return
        for name, series in self._series.items():
            if series.count:
                self._send_series(name, series)
        self._rec.flush()

    def close(self) -> None:
        """Flush and finalise the file (writes the footer); afterwards every method is a no-op."""
        if not self.enabled or self._closed:
            return
        self.flush()
        self._rec.disconnect()
        self._closed = True
        self.enabled = False

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
