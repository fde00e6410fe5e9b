"""Recorder writes a .rrd that rerun's own reader (rerun.chunk.RrdReader) reads back correctly."""

import math
import subprocess
import sys
import warnings

import numpy as np
import pyarrow as pa
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from formation.recording import Recorder, build_blueprint, turbo_rgb

BEARINGS = np.radians([-17, -49, -90, -153, 153, 90, 49, 17])
NAMES = ["leader", "follower_1", "follower_2"]
BODY = 0.037
TRAIL = 4
BATCH = 3
STEPS = list(range(0, 70, 10))  # 7 frames: 2 full scalar batches + 1 left for close()


def poses_at(step: int) -> np.ndarray:
    """Three robots on a circle of radius 0.5, heading tangentially (CCW)."""
    phase = 0.01 * step - np.array([0.0, 0.2, 0.4])
    return np.c_[0.5 * np.cos(phase), 0.5 * np.sin(phase), phase + math.pi / 2]


def distances_at(step: int) -> np.ndarray:
    """Follower i sees its predecessor on ps0 and ps7 on even frames, nothing on odd frames."""
    d = np.full((3, 8), np.inf)
    if (step // 10) % 2 == 0:
        d[1:, 0] = 0.08
        d[1:, 7] = 0.09
    return d


def visits_at(step: int) -> dict[str, np.ndarray]:
    v1 = np.zeros((9, 9), dtype=np.int64)
    v1[4, 5] = 740 + step
    v1[3:6, 4:7] += 30
    v1[0, 0] = 1
    v2 = np.zeros((5, 5), dtype=np.int64)
    v2[2, 2] = 10
    v2[4, 1] = step + 1
    return {"follower_1": v1, "follower_2": v2}


TRACK = np.c_[0.5 * np.cos(np.linspace(0, 2 * math.pi, 60, endpoint=False)), 0.5 * np.sin(np.linspace(0, 2 * math.pi, 60, endpoint=False))]
WALLS = np.array([[-1.0, -1.0, 1.0, -1.0], [1.0, -1.0, 1.0, 1.0], [1.0, 1.0, -1.0, 1.0], [-1.0, 1.0, -1.0, -1.0]])


@pytest.fixture(scope="module", autouse=True)
def strict_rerun():
    """A malformed log call raises instead of warning (restored afterwards for other test areas)."""
    previous = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(previous)


@pytest.fixture(scope="module")
def rrd(tmp_path_factory, strict_rerun):
    path = tmp_path_factory.mktemp("rec") / "sub" / "recording.rrd"
    recorder = Recorder(path, recording_id="test-run", trail_length=TRAIL, scalar_batch=BATCH)
    recorder.log_static_world(TRACK, WALLS, 1.0)
    for step in STEPS:
        poses = poses_at(step)
        recorder.log_robots(step, poses, BODY, NAMES)
        recorder.log_cones(step, poses, distances_at(step), BEARINGS, math.radians(40), 0.15)
        recorder.log_heatmaps(step, visits_at(step))
        recorder.log_scalars(step, {"follower_1/reward": -0.01 * step, "follower_2/share_3x3": step / 100})
    recorder.log_scalars(75, {"follower_1/reward": 7.5})  # a scalar-only step
    recorder.close()
    recorder.close()  # idempotent
    recorder.log_robots(99, poses_at(99), BODY, NAMES)  # after close: ignored, no error
    return path


def chunks(path, entity):
    return [c for c in RrdReader(path).stream().to_chunks() if c.entity_path == entity]


def table(path, entity, static=False):
    """All rows of `entity` as one pyarrow table (sorted by step unless static)."""
    found = [pa.Table.from_batches([c.to_record_batch()]) for c in chunks(path, entity) if c.is_static == static]
    assert found, f"no {'static ' if static else ''}data for {entity}"
    merged = pa.concat_tables(found, promote_options="permissive")
    return merged if static else merged.sort_by("step")


def test_closed_file_has_its_footer(rrd):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the reader warns on a file without footer/manifest
        RrdReader(rrd).recordings()


def test_store_ids_and_entities(rrd):
    [store] = RrdReader(rrd).recordings()
    assert (store.application_id, store.recording_id) == ("formation", "test-run")
    entities = {c.entity_path for c in RrdReader(rrd).stream().to_chunks()}
    expected = {
        "/world", "/world/arena", "/world/walls", "/world/track", "/world/robots", "/world/headings",
        "/world/trails", "/world/cones", "/heatmaps/follower_1", "/heatmaps/follower_2",
        "/heatmaps/follower_1/optimal", "/heatmaps/follower_1/block_3x3",
        "/metrics/follower_1/reward", "/metrics/follower_2/share_3x3",
    }
    assert expected <= entities


def test_static_world(rrd):
    track = table(rrd, "/world/track", static=True).column("LineStrips2D:strips").to_pylist()[0]
    np.testing.assert_allclose(track[0], np.r_[TRACK, TRACK[:1]], atol=1e-6)  # float32 storage, closed loop
    walls = table(rrd, "/world/walls", static=True).column("LineStrips2D:strips").to_pylist()[0]
    np.testing.assert_allclose(walls, WALLS.reshape(-1, 2, 2))
    scale = table(rrd, "/world", static=True).column("Transform3D:scale").to_pylist()[0]
    assert scale == [[1.0, -1.0, 1.0]]
    half = table(rrd, "/world/arena", static=True).column("Boxes2D:half_sizes").to_pylist()[0]
    assert half == [[1.0, 1.0]]


def test_robot_poses_read_back_equal_logged(rrd):
    robots = table(rrd, "/world/robots")
    assert robots.column("step").to_pylist() == STEPS
    for step, positions in zip(STEPS, robots.column("Points2D:positions").to_pylist()):
        np.testing.assert_allclose(positions, poses_at(step)[:, :2], atol=1e-6)
    style = table(rrd, "/world/robots", static=True)  # logged once, applies at every step
    assert style.column("Points2D:labels").to_pylist() == [NAMES]
    assert style.column("Points2D:radii").to_pylist() == [pytest.approx([BODY])]
    assert len(style.column("Points2D:colors").to_pylist()[0]) == len(NAMES)
    headings = table(rrd, "/world/headings").column("LineStrips2D:strips").to_pylist()
    tips = np.array(headings[-1])[:, 1]
    last = poses_at(STEPS[-1])
    np.testing.assert_allclose(tips, last[:, :2] + BODY * np.c_[np.cos(last[:, 2]), np.sin(last[:, 2])], atol=1e-6)


def test_trails_hold_the_last_k_recorded_positions(rrd):
    trails = table(rrd, "/world/trails").column("LineStrips2D:strips").to_pylist()
    assert [len(frame[0]) for frame in trails] == [min(k + 1, TRAIL) for k in range(len(STEPS))]
    for k, frame in enumerate(trails):  # every frame, not only the last: no aliasing of the ring buffer
        expected = np.stack([poses_at(s)[:, :2] for s in STEPS[max(0, k + 1 - TRAIL) : k + 1]], axis=1)
        np.testing.assert_allclose(np.array(frame), expected, atol=1e-6)


def test_only_active_cones_are_drawn(rrd):
    cones = table(rrd, "/world/cones")
    assert cones.column("step").to_pylist() == STEPS
    counts = [len(strips) for strips in cones.column("LineStrips2D:strips").to_pylist()]
    assert counts == [int(np.isfinite(distances_at(s)).sum()) for s in STEPS] == [4, 0, 4, 0, 4, 0, 4]
    first = np.array(cones.column("LineStrips2D:strips").to_pylist()[0][0])
    pose = poses_at(0)[1]
    apex = pose[:2] + BODY * np.array([math.cos(pose[2] + BEARINGS[0]), math.sin(pose[2] + BEARINGS[0])])
    np.testing.assert_allclose(first[0], apex, atol=1e-6)  # ps0 of follower_1, apex on the rim
    np.testing.assert_allclose(np.linalg.norm(first[1:-1] - apex, axis=1), 0.15, atol=1e-5)


def decode_shares(rgb: np.ndarray, floor: float = 1e-4) -> np.ndarray:
    """Invert the colour scale by nearest Turbo colour; NaN where white (never visited)."""
    t = np.linspace(0, 1, 4001)
    lut = turbo_rgb(t).astype(float)
    flat = rgb.reshape(-1, 3).astype(float)
    nearest = np.argmin(((flat[:, None, :] - lut[None]) ** 2).sum(-1), axis=1)
    shares = floor ** (1 - t[nearest])
    shares[np.all(flat == 255, axis=1)] = np.nan
    return shares.reshape(rgb.shape[:2])


@pytest.mark.parametrize("agent", ["follower_1", "follower_2"])
def test_heatmap_images_encode_the_log_share(rrd, agent):
    images = table(rrd, f"/heatmaps/{agent}")
    assert images.column("step").to_pylist() == STEPS
    [fmt] = table(rrd, f"/heatmaps/{agent}", static=True).column("Image:format").to_pylist()
    for step, buffer in zip(STEPS, images.column("Image:buffer").to_pylist()):
        visits = visits_at(step)[agent]
        n_d, n_a = visits.shape
        assert (fmt[0]["width"], fmt[0]["height"]) == (n_d, n_a)
        rgb = np.frombuffer(bytes(buffer[0]), dtype=np.uint8).reshape(n_a, n_d, 3)
        grid = rgb[::-1].transpose(1, 0, 2)  # back to (distance, angle), angle index increasing upward
        decoded = decode_shares(grid)
        share = visits / visits.sum()
        assert np.array_equal(np.isnan(decoded), visits == 0)
        visited = visits > 0
        # interpolated-Turbo quantisation: a few percent in log10 share, over 4 decades
        np.testing.assert_allclose(np.log10(decoded[visited]), np.log10(np.maximum(share[visited], 1e-4)), atol=0.12)


def test_heatmap_outlines_mark_the_central_cell(rrd):
    optimal = table(rrd, "/heatmaps/follower_1/optimal", static=True)
    centre = optimal.column("Boxes2D:centers").to_pylist()[0][0]
    assert centre == [4.5, 4.5]  # cell (4, 4) of a 9x9 image spans pixels [4, 5]
    block = table(rrd, "/heatmaps/follower_2/block_3x3", static=True)
    assert block.column("Boxes2D:half_sizes").to_pylist()[0][0] == [1.5, 1.5]
    assert block.column("Boxes2D:centers").to_pylist()[0][0] == [2.5, 2.5]


def test_scalars_at_the_right_steps_including_unflushed_tail(rrd):
    reward = table(rrd, "/metrics/follower_1/reward")
    assert reward.column("step").to_pylist() == STEPS + [75]
    values = [v[0] for v in reward.column("Scalars:scalars").to_pylist()]
    assert values == pytest.approx([-0.01 * s for s in STEPS] + [7.5])
    share = table(rrd, "/metrics/follower_2/share_3x3")
    assert share.column("step").to_pylist() == STEPS
    assert [v[0] for v in share.column("Scalars:scalars").to_pylist()] == pytest.approx([s / 100 for s in STEPS])
    assert len(chunks(rrd, "/metrics/follower_2/share_3x3")) == math.ceil(len(STEPS) / BATCH)  # batched


def test_blueprint_has_arena_heatmap_and_series_views():
    blueprint = build_blueprint(
        arena_half_size=1.0, follower_ids=["follower_1", "follower_2"],
        metric_names=["follower_1/reward", "follower_2/reward", "follower_1/share_3x3"],
    )
    arena, right = blueprint.root_container.contents
    assert type(arena).__name__ == "Spatial2DView"
    heat, series = right.contents
    assert [type(v).__name__ for v in heat.contents] == ["Spatial2DView", "Spatial2DView"]
    assert [type(v).__name__ for v in series.contents] == ["TimeSeriesView", "TimeSeriesView"]  # reward, share_3x3


def test_spawn_and_connect_are_exclusive(tmp_path):
    with pytest.raises(ValueError, match="spawn"):
        Recorder(tmp_path / "x.rrd", recording_id="x", spawn=True, connect="rerun+http://127.0.0.1:1/proxy")
    assert not (tmp_path / "x.rrd").exists()


def test_disabled_recorder_writes_nothing_and_never_imports_rerun(tmp_path):
    script = f"""
import sys, numpy as np
from formation.recording import Recorder
r = Recorder({str(tmp_path / 'off.rrd')!r}, recording_id="off", enabled=False)
r.log_static_world(np.zeros((3, 2)), np.zeros((1, 4)), 1.0)
r.log_robots(0, np.zeros((2, 3)), 0.037, ["leader", "follower_1"])
r.log_cones(0, np.zeros((2, 3)), np.zeros((2, 8)), np.zeros(8), 0.7, 0.15)
r.log_heatmaps(0, {{"follower_1": np.ones((9, 9), int)}})
r.log_scalars(0, {{"follower_1/reward": 1.0}})
r.flush(); r.close()
assert "rerun" not in sys.modules, "rerun imported"
"""
    subprocess.run([sys.executable, "-c", script], check=True)
    assert not (tmp_path / "off.rrd").exists()



def test_flush_makes_buffered_scalars_readable_before_close(tmp_path):
    path = tmp_path / "live.rrd"
    recorder = Recorder(path, recording_id="live", scalar_batch=64)
    recorder.log_scalars(5, {"follower_1/reward": 0.25})
    recorder.log_scalars(6, {"follower_1/reward": 0.5})
    recorder.flush()
    with pytest.warns(Warning, match="no footer"):  # still open: footer not yet written
        reward = table(path, "/metrics/follower_1/reward")
    assert reward.column("step").to_pylist() == [5, 6]
    assert [v[0] for v in reward.column("Scalars:scalars").to_pylist()] == [0.25, 0.5]
    recorder.close()
    assert table(path, "/metrics/follower_1/reward").num_rows == 2  # nothing sent twice


def test_robot_count_may_not_change(tmp_path):
    with Recorder(tmp_path / "n.rrd", recording_id="n") as recorder:
        recorder.log_robots(0, np.zeros((3, 3)), BODY, NAMES)
        with pytest.raises(ValueError, match="robot count"):
            recorder.log_robots(1, np.zeros((2, 3)), BODY, NAMES[:2])
    assert RrdReader(tmp_path / "n.rrd").recordings()[0].recording_id == "n"


def test_clear_trails_in_the_file(tmp_path):
    path = tmp_path / "trails.rrd"
    with Recorder(path, recording_id="trails", trail_length=10) as recorder:
        recorder.clear_trails()  # before any pose: a no-op
        for step in range(3):
            recorder.log_robots(step, poses_at(step), BODY, NAMES)
        recorder.clear_trails()
        recorder.log_robots(100, poses_at(100), BODY, NAMES)
        recorder.clear_trails(robot=2)
        recorder.log_robots(101, poses_at(101), BODY, NAMES)
    trails = table(path, "/world/trails").column("LineStrips2D:strips").to_pylist()
    assert [len(frame[0]) for frame in trails] == [1, 2, 3, 1, 2]
    np.testing.assert_allclose(trails[-1][0], [poses_at(100)[0, :2], poses_at(101)[0, :2]], atol=1e-6)
    np.testing.assert_allclose(trails[-1][2], [poses_at(101)[2, :2]] * 2, atol=1e-6)


def test_logged_arrays_are_copied_not_aliased(tmp_path):
    """The env may reuse its pose/visit arrays in place: what was logged must not change."""
    path = tmp_path / "alias.rrd"
    poses = poses_at(0)
    counts = {"follower_1": np.ones((9, 9), dtype=np.int64)}
    with Recorder(path, recording_id="alias") as recorder:
        recorder.log_robots(0, poses, BODY, NAMES)
        recorder.log_heatmaps(0, counts)
        poses[:] = 9.0
        counts["follower_1"][:] = 0
        counts["follower_1"][0, 0] = 1
        recorder.log_robots(1, poses, BODY, NAMES)
        recorder.log_heatmaps(1, counts)
    positions = table(path, "/world/robots").column("Points2D:positions").to_pylist()
    np.testing.assert_allclose(positions[0], poses_at(0)[:, :2], atol=1e-6)
    np.testing.assert_allclose(positions[1], np.full((3, 2), 9.0))
    first, second = [bytes(b[0]) for b in table(path, "/heatmaps/follower_1").column("Image:buffer").to_pylist()]
    assert first != second and first.count(255) < second.count(255)
