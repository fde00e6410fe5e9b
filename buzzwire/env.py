"""The 2D buzz-wire game of the thesis (Ch. 4, App. B-D) as a Gymnasium env."""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from buzzwire import render as draw
from buzzwire.actions import N_ACTIONS, action_table, transition, wrap_angle
from buzzwire.config import BuzzWireConfig
from buzzwire.features import LoopFeatures, encode, loop_features
from buzzwire import kernels
from buzzwire.geometry import goal_index, loop_corners
from buzzwire.neighbours import NeighbourGrid, Neighbourhood
from buzzwire.wires import WIRES, end_walls, sample_wire, validation_wires

Pose = tuple[float, float, float]


class BuzzWireEnv(gym.Env):
    """Guide a loop along a wire to the finish without touching it (thesis Ch. 4).

    ## Description
    A 2D buzz-wire game seen from above. The loop (a ring of diameter ``diameter`` and
    thickness ``length``) is a thin rectangle with inner corners A, B (left) and C, D (right);
    the wire, a polyline of points of radius ``thickness``, runs through it along the loop's
    longitudinal axis u (lateral axis w points to the loop's left). The state is the loop pose
    (x, y, theta) and the wire points (eq. 4.1). Walls of ``n_ele_wall`` points close both
    wire ends (:func:`buzzwire.wires.end_walls`, ``wall_gap`` beyond each end, half-length
    ``diameter + thickness``). Corner labels and feature geometry: :mod:`buzzwire.geometry`,
    :mod:`buzzwire.features`.

    ## Observation space
    ``observation='features'`` (v1, v3): ``MultiBinary(2 n_enc_line + n_enc_circle + n_enc_angle)``
    (int8; 50 with the defaults), four concatenated one-hot blocks:

    | index (defaults) | feature | meaning | unit | range |
    |---|---|---|---|---|
    | 0-8   | d_BD  | distance from B to the wire's crossing of the front edge BD | length | [0, d] |
    | 9-17  | d_AC  | distance from A to the wire's crossing of the back edge AC  | length | [0, d] |
    | 18-38 | theta | loop heading in the global (camera) frame                   | rad | (-pi, pi] |
    | 39-49 | phi   | direction, in the loop frame, of the point where the wire ahead leaves the disc of radius distance_roi | rad | [-pi/2, pi/2] |

    (``roi_end``: once the wire ends inside that disc, phi looks at its last point, 'last_point',
    or along its last segment continued, 'extended'; :mod:`buzzwire.features`.)

    A d_BD or d_AC block is all zeros when the wire does not cross that edge (e.g. the back
    edge at the start). ``observation='image'`` (v0, v2): ``Dict(image=Box(0, 255, (obs_ele_h,
    obs_ele_w, 3), uint8), pose=Box((3,), float64))``: an axis-aligned camera crop centred on
    the loop centre, pixels of obs_pixel_size_h x obs_pixel_size_w, white background, wire
    pixels (centre within ``thickness`` of a wire point, or containing one) dark grey, wall
    pixels likewise grey (the wire is drawn over the walls); ``pose`` is
    the end-effector (loop) pose (x, y, theta).

    ## Action space
    ``Discrete(27)``, Table C.4: ``a = 9 i_w + 3 i_u + i_theta`` with i = 0 (-), 1 (0), 2 (+);
    moves (du, dw, dtheta) = (s_u x_step, s_w y_step, s_theta theta_step), combined translations
    scaled by 1/sqrt(2). ``frame='local'``: du along the loop heading, dw to its left (eq. 4.2);
    ``frame='global'``: du along x, dw along y.

    ## Rewards (eq. 4.6)
    ``r_k = reward_progress / n_wire * (i_k - i_k-1)`` plus ``reward_hit`` if the attempted
    pose puts a corner within ``thickness`` of a wire or wall point, else ``reward_finish``
    if ``i_k >= i_goal``, plus ``reward_checkpoint`` for each checkpoint first reached
    (not on a hit). i_k is the index of the wire point nearest the loop centre after the
    move (and after the return on a hit); n_wire is the number of points of the wire.

    ## Starting state
    The loop at the origin (the wire's first point) with the heading of the first wire
    segment; ``options={"pose": (x, y, theta)}`` overrides it (it must not hit). The wire is,
    in this order of precedence: ``options={"wire": points}`` ((n, 2), n >= 2, points[0] at
    the origin); the next of ``eval_episodes`` fixed validation wires (cycled; a seeded reset
    restarts the cycle); the single wire of ``seed``; the named wire ``wire_set`` in
    :data:`buzzwire.wires.WIRES`; a random wire of ``wire_set`` drawn from ``np_random``.

    ## Episode end
    Terminated when the loop reaches the finish (i_k >= i_goal, eq. 4.5) without a hit.
    The registered ids add a 400-step ``TimeLimit`` (truncation). A hit never ends the
    episode: the loop returns per ``reset_mode`` ('prev_pos': stays at its pose before the
    move; 'checkpoint': the pose at which it first reached the last checkpoint it reached,
    else the start; 'start': the starting pose).

    ``info``: ``loop_pose`` (x, y, theta), ``hit``, ``progress_index`` (i_k), ``finished``,
    ``goal_index`` (i_goal), ``checkpoints_reached``.

    ## Arguments
    Every field of :class:`buzzwire.config.BuzzWireConfig` (Table C.3 names and defaults,
    plus ``frame``, ``observation`` and ``roi_end``) and ``render_mode``: 'rgb_array' (camera view of the
    observation crop with the walls, the wire band and its outline, and the loop outline, 256 px
    on its long side) or
    'full_view' (the whole wire, the loop, its edge and ROI crossings, and the one-hot
    features below), both uint8 (H, W, 3) drawn with numpy.

    ## Version history
    * v0-v3 (Table C.2): v0 global + image, v1 global + features, v2 local + image,
      v3 local + features. First release of this re-implementation.
    """

    metadata = {"render_modes": ["rgb_array", "full_view"], "render_fps": 10}

    def __init__(
        self,
        amp_max: float = 10.0,
        diameter: float = 10.0,
        distance_roi: float = 5.0,
        eval_episodes: int | None = None,
        goal: float = 100.0,
        length: float = 1.0,
        n_checkpoints: int = 1,
        n_ele_wall: int = 1000,
        n_ele_wire: int = 1000,
        n_enc_angle: int = 11,
        n_enc_circle: int = 21,
        n_enc_line: int = 9,
        n_waves_max: float = 2.0,
        obs_ele_h: int = 32,
        obs_ele_w: int = 32,
        obs_pixel_size_h: float = 1.0,
        obs_pixel_size_w: float = 1.0,
        percent_sine: float = 0.5,
        reset_mode: str = "prev_pos",
        reward_checkpoint: float = 0.0,
        reward_finish: float = 1000.0,
        reward_hit: float = -100.0,
        reward_progress: float = 0.0,
        seed: int | None = None,
        thickness: float = 1.0,
        theta_step: float = math.pi / 36.0,
        wire_set: str = "switched",
        x_step: float = 1.0,
        y_step: float = 1.0,
        frame: str = "local",
        observation: str = "features",
        roi_end: str = "last_point",
        render_mode: str | None = None,
    ) -> None:
        arguments = locals()  # the keyword arguments, by name, for the validated config
        self.config = BuzzWireConfig(**{f.name: arguments[f.name] for f in fields(BuzzWireConfig)})
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        cfg = self.config
        self.action_space = spaces.Discrete(N_ACTIONS)
        if cfg.observation == "features":
            self.observation_space = spaces.MultiBinary(cfg.n_features)
        else:
            pose_bound = np.array([np.inf, np.inf, math.pi])
            self.observation_space = spaces.Dict(
                {
                    "image": spaces.Box(0, 255, (cfg.obs_ele_h, cfg.obs_ele_w, 3), np.uint8),
                    "pose": spaces.Box(-pose_bound, pose_bound, dtype=np.float64),
                }
            )
        self._moves = [tuple(float(v) for v in row) for row in action_table(cfg.x_step, cfg.y_step, cfg.theta_step)]
        self._half_t = cfg.length / 2.0
        self._half_d = cfg.diameter / 2.0
        self._r2 = cfg.thickness * cfg.thickness
        self._fixed_wire = None if cfg.seed is None else self._draw_wire(np.random.default_rng(cfg.seed))
        self._validation = None
        if cfg.eval_episodes is not None:
            self._validation = validation_wires(cfg.eval_episodes, **self._wire_params())
        self._validation_cursor = 0
        self._wire: np.ndarray | None = None

    # ------------------------------------------------------------------ episode set-up
    def _wire_params(self) -> dict[str, Any]:
        cfg = self.config
        set_name = cfg.wire_set if cfg.wire_set not in WIRES else "switched"
        return dict(
            wire_set=set_name,
            goal=cfg.goal,
            n_points=cfg.n_ele_wire,
            amp_max=cfg.amp_max,
            n_waves_max=cfg.n_waves_max,
            percent_sine=cfg.percent_sine,
        )

    def _draw_wire(self, rng: np.random.Generator) -> np.ndarray:
        if self.config.wire_set in WIRES:
            return WIRES[self.config.wire_set]()
        params = self._wire_params()
        return sample_wire(rng, params.pop("wire_set"), **params)

    def _next_wire(self, options: dict[str, Any]) -> np.ndarray:
        if "wire" in options:
            return _checked_wire(options["wire"])
        if self._validation is not None:
            wire = self._validation[self._validation_cursor % len(self._validation)]
            self._validation_cursor += 1
            return wire
        if self._fixed_wire is not None:
            return self._fixed_wire
        return self._draw_wire(self.np_random)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        options = options or {}
        if seed is not None:
            self._validation_cursor = 0
        cfg = self.config
        wire = self._next_wire(options)
        self._wire = wire
        self._wire_index = np.arange(len(wire))
        self._wire_linked = np.ones(len(wire) - 1, dtype=bool)
        self._walls = end_walls(wire, cfg.n_ele_wall, cfg.wall_gap, cfg.wall_half_length)
        self._grid = NeighbourGrid(wire, self._walls, self._neighbour_radius(wire))
        self._grid_r2 = self._grid.radius**2
        self._goal_index = goal_index(wire, cfg.goal)
        count = cfg.n_checkpoints
        self._checkpoint_index = [round(j * self._goal_index / (count + 1)) for j in range(1, count + 1)]
        first = wire[1] - wire[0]
        start = (float(wire[0, 0]), float(wire[0, 1]), math.atan2(first[1], first[0]))
        if "pose" in options:
            x, y, theta = (float(v) for v in options["pose"])
            start = (x, y, wrap_angle(theta))
        if self._hits(start):
            self._wire = None  # the env needs a valid reset before it can step
            hint = "" if "pose" in options else (
                ": the wire comes back into the loop near its start (a short goal with a large amp_max or n_waves_max?)")
            raise ValueError(f"the starting pose {start} hits the wire or a wall{hint}")
        self._start_pose = start
        self._checkpoint_pose = start
        self._checkpoints_reached = 0
        self._pose = start
        self._progress, self._features = self._observe(start)
        self._hit = False
        self._finished = False
        return self._observation(), self._info()

    def _neighbour_radius(self, wire: np.ndarray) -> float:
        cfg = self.config
        longest = float(np.max(np.linalg.norm(np.diff(wire, axis=0), axis=1)))
        return max(cfg.corner_reach + cfg.thickness, cfg.distance_roi) + longest

    # ------------------------------------------------------------------ dynamics
    def step(self, action: int) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if self._wire is None:
            raise RuntimeError("call reset() before step()")
        cfg = self.config
        previous_progress = self._progress
        attempted = transition(self._pose, self._moves[int(action)], cfg.frame)
        near = self._grid.around(attempted[0], attempted[1])
        outcome, progress, front, w_front, back, w_back, i4u, i4w, phi = kernels.step_features(
            near.x, near.y, near.n_wire, near.wire_index, near.linked, attempted[0], attempted[1], attempted[2],
            cfg.diameter, cfg.length, self._r2, self._grid_r2, cfg.distance_roi, cfg.roi_end == "extended",
        )  # = _hits, then _observe (tests/buzzwire/test_kernels.py)
        hit = outcome == kernels.HIT
        if outcome == kernels.NO_HIT:
            self._pose, self._progress = attempted, int(progress)
            half_d = cfg.diameter / 2.0
            self._features = LoopFeatures(d_bd=half_d - w_front if front else None,
                                          d_ac=half_d - w_back if back else None,
                                          theta=attempted[2], phi=phi, roi_point=(i4u, i4w))
        elif not hit:  # no wire point near enough: the whole wire
            self._pose = attempted
            self._progress, self._features = self._observe(attempted)
        elif cfg.reset_mode != "prev_pos":
            self._pose = self._start_pose if cfg.reset_mode == "start" else self._checkpoint_pose
            self._progress, self._features = self._observe(self._pose)
        reward = cfg.reward_progress / len(self._wire) * (self._progress - previous_progress)
        finished = False
        if hit:
            reward += cfg.reward_hit
        else:
            while (
                self._checkpoints_reached < len(self._checkpoint_index)
                and self._progress >= self._checkpoint_index[self._checkpoints_reached]
            ):
                self._checkpoints_reached += 1
                self._checkpoint_pose = self._pose
                reward += cfg.reward_checkpoint
            if self._progress >= self._goal_index:
                finished = True
                reward += cfg.reward_finish
        self._hit, self._finished = hit, finished
        return self._observation(), float(reward), finished, False, self._info()

    def _local(self, pose: Pose) -> tuple[Neighbourhood, np.ndarray, np.ndarray]:
        """The grid neighbourhood of ``pose`` and its points (wire, then walls) in the loop frame (u, w)."""
        near = self._grid.around(pose[0], pose[1])
        u, w = kernels.to_loop_frame(near.x, near.y, pose[0], pose[1], pose[2])
        return near, u, w

    def hits_at(self, pose: Pose) -> bool:
        """Whether the loop at ``pose`` would touch the current wire or a wall (the step's hit test)."""
        if self._wire is None:
            raise RuntimeError("call reset() before hits_at()")
        return self._hits(tuple(float(v) for v in pose))

    def _hits(self, pose: Pose, local: tuple[Neighbourhood, np.ndarray, np.ndarray] | None = None) -> bool:
        """Hit test (eq. 4.3 with d_wire <= r_wire) on the wire and wall points near ``pose``.

        Exact: every point within corner reach + r_wire of the centre is in the neighbourhood.
        """
        _, u, w = self._local(pose) if local is None else local
        if not u.size:
            return False
        return bool(kernels.hits_corner(u, w, self.config.diameter, self.config.length, self._r2))  # corner_distance_sq <= r2

    def _observe(
        self, pose: Pose, local: tuple[Neighbourhood, np.ndarray, np.ndarray] | None = None
    ) -> tuple[int, LoopFeatures]:
        """Progress index (eq. 4.4) and raw features of ``pose``, from the nearby wire points.

        Falls back to the whole wire when no nearby point is closer than the grid radius
        (then the nearest point may lie outside the 3 x 3 cells).
        """
        near, u, w = self._local(pose) if local is None else local
        index, linked = near.wire_index, near.linked
        if index.size:
            u, w = u[: near.n_wire], w[: near.n_wire]
            r2, nearest = kernels.squared_norms(u, w)
        if not index.size or r2[nearest] >= self._grid.radius**2:
            index, linked = self._wire_index, self._wire_linked
            u, w = kernels.to_loop_frame(self._wire[:, 0], self._wire[:, 1], pose[0], pose[1], pose[2])
            r2, nearest = kernels.squared_norms(u, w)
        progress = int(index[nearest])
        cfg = self.config
        features = loop_features(
            u,
            w,
            index,
            theta=pose[2],
            progress=progress,
            diameter=cfg.diameter,
            length=cfg.length,
            distance_roi=cfg.distance_roi,
            linked=linked,
            r2=r2,
            roi_end=cfg.roi_end,
        )
        return progress, features

    # ------------------------------------------------------------------ observations
    def _observation(self) -> Any:
        cfg = self.config
        if cfg.observation == "features":
            return encode(
                self._features,
                diameter=cfg.diameter,
                n_enc_line=cfg.n_enc_line,
                n_enc_circle=cfg.n_enc_circle,
                n_enc_angle=cfg.n_enc_angle,
            )
        return {"image": self.camera_image(), "pose": np.array(self._pose, dtype=np.float64)}

    def camera_image(self) -> np.ndarray:
        """The camera crop of the image observation (obs_ele_h x obs_ele_w x 3, uint8)."""
        cfg = self.config
        view = draw.centred_view(
            self._pose[0], self._pose[1], cfg.obs_ele_h, cfg.obs_ele_w, cfg.obs_pixel_size_h, cfg.obs_pixel_size_w
        )
        image = draw.blank(view)
        draw.stamp(image, view, self._walls[:, 0], self._walls[:, 1], cfg.thickness, draw.WALL)
        draw.stamp(image, view, self._wire[:, 0], self._wire[:, 1], cfg.thickness, draw.WIRE)
        return image

    def _info(self) -> dict[str, Any]:
        return {
            "loop_pose": self._pose,
            "hit": self._hit,
            "progress_index": self._progress,
            "finished": self._finished,
            "goal_index": self._goal_index,
            "checkpoints_reached": self._checkpoints_reached,
        }

    # ------------------------------------------------------------------ read-only state
    @property
    def wire(self) -> np.ndarray | None:
        """Points of the current wire, (n, 2), None before the first reset; do not modify."""
        return self._wire

    @property
    def walls(self) -> np.ndarray:
        """Points of the two end walls, (n_ele_wall, 2), of the last reset; do not modify."""
        return self._walls

    @property
    def pose(self) -> Pose:
        """Current loop pose (x, y, theta)."""
        return self._pose

    @property
    def features(self) -> LoopFeatures:
        """Raw (un-encoded) features of the current pose."""
        return self._features

    @property
    def goal_index(self) -> int:
        """i_goal of the current wire."""
        return self._goal_index

    def corners(self) -> np.ndarray:
        """(4, 2) global coordinates of the inner corners A, B, C, D of the loop."""
        return loop_corners(self._pose, self.config.diameter, self.config.length)

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        if self.render_mode is None or self._wire is None:
            return None
        if self.render_mode == "rgb_array":
            return self._render_camera()
        return self._render_full()

    def _render_camera(self) -> np.ndarray:
        cfg = self.config
        extent_h, extent_w = cfg.obs_ele_h * cfg.obs_pixel_size_h, cfg.obs_ele_w * cfg.obs_pixel_size_w
        pixel = max(extent_h, extent_w) / 256.0
        height = max(1, round(extent_h / pixel))
        width = max(1, round(extent_w / pixel))
        view = draw.centred_view(self._pose[0], self._pose[1], height, width, pixel, pixel)
        image = draw.blank(view)
        self._draw_scene(image, view)
        return image

    def _render_full(self) -> np.ndarray:
        cfg = self.config
        everything = np.concatenate((self._wire, self._walls, self.corners()))
        view = draw.fitted_view(everything, cfg.diameter, 512)
        image = draw.blank(view)
        self._draw_scene(image, view)
        self._draw_features(image, view)
        bits = encode(
            self._features,
            diameter=cfg.diameter,
            n_enc_line=cfg.n_enc_line,
            n_enc_circle=cfg.n_enc_circle,
            n_enc_angle=cfg.n_enc_angle,
        )
        strip = draw.feature_strip(bits, cfg.feature_sizes, view.width)
        return np.concatenate((image, strip), axis=0)

    def _draw_scene(self, image: np.ndarray, view: draw.View) -> None:
        """Walls, the wire band (filled, with its exact outline) and the loop outline."""
        cfg = self.config
        draw.stamp(image, view, self._walls[:, 0], self._walls[:, 1], cfg.thickness, draw.WALL)
        draw.stamp(image, view, self._wire[:, 0], self._wire[:, 1], cfg.thickness, draw.WIRE_FILL)
        for edge in draw.wire_outline(self._wire, cfg.thickness):
            draw.stamp(image, view, edge[:, 0], edge[:, 1], 0.0, draw.WIRE)
        outline = draw.loop_outline(self.corners())
        draw.polyline(image, view, outline, draw.LOOP, radius=view.pixel_w)

    def _draw_features(self, image: np.ndarray, view: draw.View) -> None:
        cfg = self.config
        x, y, theta = self._pose
        cos_t, sin_t = math.cos(theta), math.sin(theta)

        def to_world(u: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return x + cos_t * u - sin_t * w, y + sin_t * u + cos_t * w

        angles = np.linspace(-math.pi / 2.0, math.pi / 2.0, 64)
        arc = np.column_stack(to_world(cfg.distance_roi * np.cos(angles), cfg.distance_roi * np.sin(angles)))
        draw.polyline(image, view, arc, draw.ROI)
        marks_u, marks_w = [self._features.roi_point[0]], [self._features.roi_point[1]]
        colours = [draw.ROI]
        for distance, u_edge in ((self._features.d_bd, self._half_t), (self._features.d_ac, -self._half_t)):
            if distance is not None:
                marks_u.append(u_edge)
                marks_w.append(self._half_d - distance)
                colours.append(draw.CROSSING)
        mx, my = to_world(np.array(marks_u), np.array(marks_w))
        for k, colour in enumerate(colours):
            draw.stamp(image, view, mx[k : k + 1], my[k : k + 1], 3 * view.pixel_w, colour)


def _checked_wire(points: Any) -> np.ndarray:
    """A user wire as a float64 (n, 2) array; ValueError unless n >= 2 and it starts at the origin."""
    wire = np.array(points, dtype=np.float64)
    if wire.ndim != 2 or wire.shape[1] != 2 or len(wire) < 2:
        raise ValueError(f"a wire must be an (n, 2) array with n >= 2, got shape {wire.shape}")
    if not np.all(np.isfinite(wire)):
        raise ValueError("wire points must be finite")
    scale = max(1.0, float(np.abs(wire).max()))
    if np.hypot(*wire[0]) > 1e-9 * scale:
        raise ValueError(f"a wire must start at the origin, got {tuple(wire[0])}")
    if np.any(np.linalg.norm(np.diff(wire, axis=0), axis=1) == 0.0):
        raise ValueError("consecutive wire points must differ")
    return wire
