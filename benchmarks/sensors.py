"""IR sensor benchmarks: scan cost vs a Pymunk ray fan, and estimator accuracy.

    python benchmarks/sensors.py              # median us per scan, R = 2, 5, 9, 17, 33
    python benchmarks/sensors.py --accuracy [--aperture-deg A]  # estimator vs ground truth
    python benchmarks/sensors.py --equivalence  # worst excess of the Pymunk fans (test layouts)
    python benchmarks/sensors.py --estimator    # estimator v2 cost (compiled, stdlib) vs the v1 formula

Timing: robots scattered in a 1 m box arena (4 thin walls), default sensor profile. The Pymunk
column casts ``segment_query_first`` rays from every sensor (3 rays per cone like Enki, or a fan
at 1 deg spacing like the equivalence test: 71 rays at the default 70 deg) in a prepared Space; it
is what the analytic pass replaces. Accuracy: a leader placed at centre distances 0.08-0.20 m and
bearings -60..60 deg in front of a follower (the grid of tests/sensors/test_sensor_estimator.py), no
walls, no noise.
"""

import argparse
import math
import platform
import time
import timeit

import numpy as np
import pymunk

from formation.sensors.estimator import absolute_errors, estimate_from_readings
from formation.sensors.kernels import SensingKernels
from formation.sensors.proximity import (
    APERTURE_RAD,
    BODY_RADIUS_M,
    IR_BEARINGS_RAD,
    RANGE_M,
    activation,
    scan,
)

BOX = np.array([[0, 0, 1, 0], [1, 0, 1, 1], [1, 1, 0, 1], [0, 1, 0, 0]], dtype=np.float64)


def layout(n_robots: int, rng: np.random.Generator) -> np.ndarray:
    """Non-overlapping robots in the 1 m box, random headings."""
    centres: list[np.ndarray] = []
    while len(centres) < n_robots:
        c = rng.uniform(0.05, 0.95, 2)
        if all(np.linalg.norm(c - o) > 2 * BODY_RADIUS_M + 1e-3 for o in centres):
            centres.append(c)
    return np.column_stack([np.array(centres), rng.uniform(-np.pi, np.pi, n_robots)])


def pymunk_fan_scan(space: pymunk.Space, poses: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    out = np.full((len(poses), len(IR_BEARINGS_RAD)), np.inf)
    for i, (x, y, heading) in enumerate(poses):
        own = pymunk.ShapeFilter(group=i + 1)
        for k, bearing in enumerate(IR_BEARINGS_RAD):
            axis = heading + bearing
            ox, oy = x + BODY_RADIUS_M * math.cos(axis), y + BODY_RADIUS_M * math.sin(axis)
            for off in offsets:
                a = axis + off
                hit = space.segment_query_first(
                    (ox, oy), (ox + RANGE_M * math.cos(a), oy + RANGE_M * math.sin(a)), 0.0, own
                )
                if hit is not None and hit.alpha * RANGE_M < out[i, k]:
                    out[i, k] = hit.alpha * RANGE_M
    return out


def build_space(poses: np.ndarray) -> pymunk.Space:
    space = pymunk.Space()
    for i, (x, y, _) in enumerate(poses):
        body = pymunk.Body(body_type=pymunk.Body.STATIC)
        body.position = (x, y)
        shape = pymunk.Circle(body, BODY_RADIUS_M)
        shape.filter = pymunk.ShapeFilter(group=i + 1)
        space.add(body, shape)
    for w in BOX:
        space.add(pymunk.Segment(space.static_body, (w[0], w[1]), (w[2], w[3]), 0.0))
    return space


def median_us(fn, number: int, repeat: int = 15) -> float:
    """Median process CPU time per call in us (CPU time: robust on a shared machine)."""
    runs = timeit.repeat(fn, number=number, repeat=repeat, timer=time.process_time)
    return float(np.median(runs) / number * 1e6)


def timing() -> None:
    rng = np.random.default_rng(0)
    fan3 = np.array([-0.5, 0.0, 0.5]) * APERTURE_RAD
    fan1deg = np.linspace(-0.5, 0.5, math.ceil(math.degrees(APERTURE_RAD)) + 1) * APERTURE_RAD
    machine = platform.processor() or platform.machine()
    print(f"{machine}, numpy {np.__version__}, pymunk {pymunk.version}")
    print("median CPU us per scan (all sensors of all robots), 4 box walls")
    print("robots | compiled scan us | analytic numpy scan us | pymunk 3 rays/cone us"
          f" | pymunk 1-deg fan ({len(fan1deg)} rays) us")
    for n in (2, 5, 9, 17, 33):
        poses = layout(n, rng)
        space = build_space(poses)
        scan(poses, BOX)  # warm the per-wall cache
        sensing = SensingKernels(body_radius=BODY_RADIUS_M, bearings=IR_BEARINGS_RAD, range_m=RANGE_M,
                                 aperture_rad=APERTURE_RAD, optimal_distance=0.0, use=range(8))
        compiled = median_us(lambda: sensing.scan(poses, BOX), number=2000)
        analytic = median_us(lambda: scan(poses, BOX), number=2000)
        three = median_us(lambda: pymunk_fan_scan(space, poses, fan3), number=max(1, 200 // n))
        dense = median_us(
            lambda: pymunk_fan_scan(space, poses, fan1deg), number=max(1, 20 // n), repeat=5
        )
        print(f"{n:6d} | {compiled:16.1f} | {analytic:22.1f} | {three:21.0f} | {dense:29.0f}")
    print("(1 m box arena; thin walls. Pymunk column: a prepared Space, queries only.)")


def grid_readings(aperture_rad: float = APERTURE_RAD) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(distances (G, 8), true centre distance (G,), true bearing (G,)) over the placement grid."""
    distances = np.linspace(0.08, 0.20, 25)
    bearings = np.radians(np.linspace(-60.0, 60.0, 49))
    readings, true_d, true_b = [], [], []
    for d in distances:
        for b in bearings:
            poses = np.array([[d * math.cos(b), d * math.sin(b), 0.0], [0.0, 0.0, 0.0]])
            readings.append(scan(poses, np.zeros((0, 4)), aperture_rad=aperture_rad)[1])
            err_d, err_b = absolute_errors(poses, 0.0)
            true_d.append(err_d[0])
            true_b.append(err_b[0])
    return np.array(readings), np.array(true_d), np.array(true_b)


def v1_estimate(readings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The replaced estimator v1: nearest reading + 2r, activation-weighted mean bearing."""
    front = [0, 1, 2, 5, 6, 7]
    d = readings[:, front]
    b = np.asarray(IR_BEARINGS_RAD)[front]
    a = activation(d)
    return d.min(axis=1) + 2 * BODY_RADIUS_M, np.arctan2(a @ np.sin(b), a @ np.cos(b))


def proposed_estimate(readings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """PROPOSAL, not used by the package: squared-activation bearing + geometric range.

    bearing = atan2(sum a_k^2 sin b_k, sum a_k^2 cos b_k); the centre distance then solves
    |c - o_k| = d_k + r for the nearest sensor k, with c at that bearing:
    D = r cos(beta - b_k) + sqrt((d_k + r)^2 - r^2 sin^2(beta - b_k)).
    """
    front = [0, 1, 2, 5, 6, 7]
    d = readings[:, front]
    b = np.asarray(IR_BEARINGS_RAD)[front]
    w = activation(d) ** 2
    beta = np.arctan2(w @ np.sin(b), w @ np.cos(b))
    k = np.argmin(d, axis=1)
    dk, off = d[np.arange(len(d)), k], beta - b[k]
    r = BODY_RADIUS_M
    dist = r * np.cos(off) + np.sqrt((dk + r) ** 2 - (r * np.sin(off)) ** 2)
    return dist, beta


def table_inversion_estimate(
    readings: np.ndarray, aperture_rad: float = APERTURE_RAD
) -> tuple[np.ndarray, np.ndarray]:
    """REFERENCE for what the readings can tell at best (not a proposal for the robot).

    Nearest neighbour, in front-sensor activation space, in a table of exact scans of a leader
    at 0.074-0.210 m (2 mm steps) and -75..75 deg (1 deg steps), offset from the test grid.
    """
    front = [0, 1, 2, 5, 6, 7]
    table, params = [], []
    for d in np.arange(0.074, 0.2101, 0.002):
        for b in np.radians(np.arange(-75.0, 75.01, 1.0)):
            poses = np.array([[d * math.cos(b), d * math.sin(b), 0.0], [0.0, 0.0, 0.0]])
            scanned = scan(poses, np.zeros((0, 4)), aperture_rad=aperture_rad)[1]
            table.append(activation(scanned)[front])
            params.append((d, b))
    table_arr, params_arr = np.array(table), np.array(params)
    act = activation(readings)[:, front]
    best = np.argmin(((act[:, None, :] - table_arr[None]) ** 2).sum(axis=-1), axis=1)
    return params_arr[best, 0], params_arr[best, 1]


def summary(name: str, dist_err: np.ndarray, bear_err: np.ndarray) -> None:
    ad, ab = np.abs(dist_err) * 1e3, np.degrees(np.abs(bear_err))
    print(
        f"{name:9s} distance mm: mean {ad.mean():.2f} p95 {np.percentile(ad, 95):.2f}"
        f" max {ad.max():.2f}"
        f" | bearing deg: mean {ab.mean():.2f} p95 {np.percentile(ab, 95):.2f} max {ab.max():.2f}"
    )


def accuracy(aperture_rad: float) -> None:
    readings, true_d, true_b = grid_readings(aperture_rad)
    print(f"aperture {math.degrees(aperture_rad):.1f} deg")
    est_d, est_b, lost = estimate_from_readings(readings, optimal_distance=0.0, aperture_rad=aperture_rad)
    print(f"grid: {len(true_d)} placements (0.08-0.20 m x -60..60 deg), lost: {int(lost.sum())}")
    summary("v2", est_d - true_d, est_b - true_b)
    bands = [(0, 10), (10, 30), (30, 45), (45, 60)]
    for lo, hi in bands:
        sel = (np.degrees(np.abs(true_b)) >= lo) & (np.degrees(np.abs(true_b)) <= hi)
        summary(f" |b| {lo}-{hi}", est_d[sel] - true_d[sel], est_b[sel] - true_b[sel])
    v1_d, v1_b = v1_estimate(readings)
    summary("v1", v1_d - true_d, v1_b - true_b)
    wrong_d, wrong_b, _ = estimate_from_readings(readings, optimal_distance=0.0)
    summary("v2 @70deg", wrong_d - true_d, wrong_b - true_b)  # aperture not passed: the default
    prop_d, prop_b = proposed_estimate(readings)
    summary("proposed", prop_d - true_d, prop_b - true_b)
    tab_d, tab_b = table_inversion_estimate(readings, aperture_rad)
    summary("table", tab_d - true_d, tab_b - true_b)
    one = np.isfinite(readings[:, [0, 1, 2, 5, 6, 7]]).sum(axis=1) == 1
    bearing_err = np.degrees(np.abs(est_b - true_b))
    print(f"placements seen by one front sensor only: {int(one.sum())};"
          f" v2 max bearing error there {bearing_err[one].max(initial=0.0):.2f} deg,"
          f" elsewhere {bearing_err[~one].max(initial=0.0):.2f} deg")


def estimator_timing() -> None:
    """Median CPU us per estimate_from_readings call (v2, the compiled kernel) vs the v1 formula, F followers."""
    import sys

    sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[1]))
    from embedded.estimator import Estimator

    readings, _, _ = grid_readings(APERTURE_RAD)
    rng = np.random.default_rng(0)
    est = Estimator(body_radius=BODY_RADIUS_M, bearings=IR_BEARINGS_RAD, range_m=RANGE_M, optimal_distance=0.0)
    print("followers | v2 compiled (estimate_from_readings) us/call | v1 formula numpy us/call | v2 embedded (stdlib) us/call")
    for f in (1, 4, 16):
        batch = readings[rng.choice(len(readings), f)]
        rows = batch.tolist()
        v2 = median_us(lambda: estimate_from_readings(batch, optimal_distance=0.0), number=2000)
        v1 = median_us(lambda: v1_estimate(batch), number=2000)
        stdlib = median_us(lambda: [est(r) for r in rows], number=2000)
        print(f"{f:9d} | {v2:44.1f} | {v1:24.1f} | {stdlib:28.1f}")


def equivalence() -> None:
    """Worst fan excess over the equivalence test's 1000 layouts (imports the test module)."""
    import pathlib
    import sys

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests" / "sensors"))
    import test_proximity_vs_pymunk as eq

    rng = np.random.default_rng(20261212)  # the test's seed
    worst, worst_ratio, total, finite, near_range_misses = 0.0, 0.0, 0, 0, 0
    for _ in range(eq.N_LAYOUTS):
        poses, walls, wall_radius, aperture = eq.random_layout(rng)
        exact = scan(poses, walls, aperture_rad=aperture, wall_radius=wall_radius)
        fan, spacing = eq.pymunk_fan(poses, walls, wall_radius, aperture)
        kappa = min(BODY_RADIUS_M, wall_radius) if wall_radius > 0 else BODY_RADIUS_M
        tol = eq.tangent_disc_excess(RANGE_M, kappa, spacing / 2) + eq.NUDGE
        both = np.isfinite(exact) & np.isfinite(fan)
        if both.any():
            excess = float((fan[both] - exact[both]).max())
            worst, worst_ratio = max(worst, excess), max(worst_ratio, excess / tol)
        total += exact.size
        finite += int(np.isfinite(exact).sum())
        near_range_misses += int((np.isfinite(exact) & np.isinf(fan)).sum())
    print(f"{eq.N_LAYOUTS} layouts, {total} readings, {finite} finite; worst fan - analytic"
          f" {worst:.3g} m = {worst_ratio:.2f} x its tolerance; fan misses near the range:"
          f" {near_range_misses}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--accuracy", action="store_true", help="estimator accuracy, not timing")
    parser.add_argument("--equivalence", action="store_true", help="Pymunk equivalence stats")
    parser.add_argument("--estimator", action="store_true", help="estimator cost, v2 vs v1")
    parser.add_argument("--aperture-deg", type=float, default=math.degrees(APERTURE_RAD),
                        help="cone aperture for --accuracy (default: the package default)")
    args = parser.parse_args()
    if args.estimator:
        estimator_timing()
    elif args.equivalence:
        equivalence()
    elif args.accuracy:
        accuracy(math.radians(args.aperture_deg))
    else:
        timing()


if __name__ == "__main__":
    main()
