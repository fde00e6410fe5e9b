"""`buzzwire.kernels` against the numpy functions they compile: edge crossings, I4, the loop
frame, squared norms and the hit test, on wire pieces cut like the env's neighbourhoods."""

import math

import numpy as np
import pytest

from buzzwire import kernels
from buzzwire.features import edge_crossing, linked_segments, roi_point
from buzzwire.geometry import corner_distance_sq, to_loop_frame
from buzzwire.wires import validation_wires


def _pieces(count=300, seed=0):
    """Loop-frame wire pieces: a validation wire seen from a random pose near it, with gaps in
    the index (as the neighbourhood grid leaves) and a progress index among the points."""
    rng = np.random.default_rng(seed)
    wires = validation_wires(20, amp_max=20.0, percent_sine=0.75)
    for _ in range(count):
        wire = wires[int(rng.integers(len(wires)))]
        k = int(rng.integers(len(wire)))
        pose = (*(wire[k] + rng.normal(0.0, 2.0, 2)), float(rng.uniform(-math.pi, math.pi)))
        keep = np.sort(rng.choice(len(wire), size=min(len(wire), int(rng.integers(5, 60))), replace=False))
        keep = np.union1d(keep, np.arange(max(0, k - 8), min(len(wire), k + 8)))
        u, w = to_loop_frame(wire[keep, 0], wire[keep, 1], pose)
        yield pose, wire[keep], u, w, keep.astype(np.int64), int(keep[int(rng.integers(len(keep)))])


def test_edge_crossing_kernel_equals_numpy():
    seen = 0
    for _, _, u, w, index, progress in _pieces():
        linked = linked_segments(index)
        for u_edge, half in ((5.0, 5.0), (-5.0, 5.0), (0.0, 40.0)):
            want = edge_crossing(u, w, index, linked, u_edge, half, progress)
            found, got = kernels.edge_crossing(u, w, index, linked, u_edge, half, progress)
            assert found == (want is not None)
            if found:
                assert got == want
                seen += 1
    assert seen > 50


@pytest.mark.parametrize("extend", [False, True])
@pytest.mark.parametrize("radius", [3.0, 12.0, 1000.0])
def test_roi_point_kernel_equals_numpy(radius, extend):
    for _, _, u, w, index, progress in _pieces(200, seed=1):
        linked, r2 = linked_segments(index), u * u + w * w
        got = kernels.roi_point(u, w, index, linked, radius, progress, r2, extend)
        assert got == roi_point(u, w, index, linked, radius, progress, r2, extend)


def test_loop_frame_norms_and_hits_kernels_equal_numpy():
    hit_some = 0
    for pose, points, u, w, _, _ in _pieces(300, seed=2):
        got_u, got_w = kernels.to_loop_frame(points[:, 0], points[:, 1], *pose)
        assert np.array_equal(got_u, u) and np.array_equal(got_w, w)
        r2, nearest = kernels.squared_norms(u, w)
        assert np.array_equal(r2, u * u + w * w) and nearest == int((u * u + w * w).argmin())
        for limit in (0.25, 4.0):
            want = bool(corner_distance_sq(u, w, 10.0, 10.0).min() <= limit)
            assert kernels.hits_corner(u, w, 10.0, 10.0, limit) == want
            hit_some += want
    assert hit_some > 10


def test_encode_kernel_equals_the_bins():
    from buzzwire.features import LoopFeatures, angle_bin, circle_bin, encode, line_bin

    rng = np.random.default_rng(3)
    edges = np.concatenate([np.linspace(-1, 11, 49), rng.uniform(-1, 11, 300)])  # bin edges exactly, too
    for k, d in enumerate(edges):
        d_ac = None if k % 5 == 0 else float(edges[-k])
        d_bd = None if k % 7 == 0 else float(d)
        theta = float(rng.choice([-math.pi, math.pi, rng.uniform(-math.pi, math.pi)]))
        phi = float(rng.uniform(-math.pi / 2, math.pi / 2)) if k % 3 else math.pi / 2
        features = LoopFeatures(d_bd=d_bd, d_ac=d_ac, theta=theta, phi=phi, roi_point=(0.0, 0.0))
        want = np.zeros(50, np.int8)
        if d_bd is not None:
            want[line_bin(d_bd, 10.0, 9)] = 1
        if d_ac is not None:
            want[9 + line_bin(d_ac, 10.0, 9)] = 1
        want[18 + circle_bin(theta, 21)] = 1
        want[39 + angle_bin(phi, 11)] = 1
        got = encode(features, diameter=10.0, n_enc_line=9, n_enc_circle=21, n_enc_angle=11)
        assert np.array_equal(got, want)
        assert np.array_equal(encode(features, diameter=10.0, n_enc_line=9, n_enc_circle=21, n_enc_angle=11, out=np.ones(50, np.int8)), want)


@pytest.mark.parametrize("roi_end", ["last_point", "extended"])
@pytest.mark.parametrize("wire_name", ["validation", "four_left_corners"])
def test_step_features_kernel_equals_the_env_methods(wire_name, roi_end):
    """The fused per-step geometry (`kernels.step_features`) against `_hits` and `_observe`, the
    methods `step` used before it, on poses along and off the wire (hits and fall-backs too)."""
    from buzzwire.env import BuzzWireEnv
    from buzzwire.wires import WIRES

    env = BuzzWireEnv(roi_end=roi_end)
    wires = validation_wires(3, seed=5) if wire_name == "validation" else [WIRES["four_left_corners"]()]
    rng = np.random.default_rng(8)
    seen = {kernels.NO_HIT: 0, kernels.HIT: 0, kernels.FALLBACK: 0}
    for wire in wires:
        env.reset(seed=1, options={"wire": wire})
        cfg = env.config
        for _ in range(700):
            k = int(rng.integers(len(wire)))
            offset = rng.normal(0.0, 6.0, 2) * (20.0 if rng.random() < 0.05 else 1.0)  # a few far off the wire
            pose = (float(wire[k, 0] + offset[0]), float(wire[k, 1] + offset[1]), float(rng.uniform(-math.pi, math.pi)))
            near = env._grid.around(pose[0], pose[1])
            outcome, progress, front, w_front, back, w_back, i4u, i4w, phi = kernels.step_features(
                near.x, near.y, near.n_wire, near.wire_index, near.linked, *pose, cfg.diameter, cfg.length,
                env._r2, env._grid_r2, cfg.distance_roi, roi_end == "extended")
            seen[outcome] += 1
            assert (outcome == kernels.HIT) == env._hits(pose)
            if outcome == kernels.NO_HIT:
                want_progress, want = env._observe(pose)
                half_d = cfg.diameter / 2.0
                assert progress == want_progress
                assert (half_d - w_front if front else None) == want.d_bd
                assert (half_d - w_back if back else None) == want.d_ac
                assert (i4u, i4w) == want.roi_point and phi == want.phi
    assert min(seen.values()) > 0, seen  # every outcome was exercised
