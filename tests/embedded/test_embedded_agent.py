"""Runtime: the control step on hand cases, the learning wiring replayed by hand, atomic save."""

from __future__ import annotations

import math
import random
from pathlib import Path

import pytest

from embedded import weights
from embedded.agent import Runtime
from embedded.calibration import default_calibration
from embedded.document import default_document
from embedded.gq import GQLambda
from embedded.reward import reward

INF = math.inf
CAL = default_calibration()


def _readings(distances: list[float]) -> list[int]:
    return CAL.readings(distances)


def test_reward_by_hand() -> None:
    params = {"distance_weight_per_m": 10.0, "angle_weight_per_rad": 2.0, "lost_penalty": 3.0}
    assert reward(0.0, 0.0, False, **params) == 0.0
    assert reward(-0.01, 0.25, False, **params) == pytest.approx(-(0.1 + 0.5))
    assert reward(0.01, -0.25, False, **params) == reward(-0.01, 0.25, False, **params)
    assert reward(0.0, 0.0, True, **params) == -3.0


def test_greedy_step_by_hand() -> None:
    doc = default_document("embedded", optimal_distance_m=0.13)
    # robot straight ahead at centre distance 0.13 m: inside both 70-deg cones of ps0 / ps7 (+-17 deg),
    # so each reads |c - o| - r = sqrt((0.13 - r cos 17)^2 + (r sin 17)^2) - r -> errors (0, 0)
    # -> distance tile 2, angle tile 2 (of 5) -> state 2*5+2 = 12
    theta = [0.0] * 225
    theta[12 * 9 + 7] = 1.0  # action 7 = (i_left 2, i_right 1)
    doc["theta"] = theta
    rt = Runtime(doc)
    r, b = 0.037, math.radians(17)
    gap = math.hypot(0.13 - r * math.cos(b), r * math.sin(b)) - r
    raw = _readings([gap, INF, INF, INF, INF, INF, INF, gap])
    # the integer reading moves the distance by < 1 mm: still the central tile (+-5 mm)
    assert rt.step(raw) == tuple(doc["actions"]["steps_per_s"][7]) == (667, 0)
    de, ae, lost, state, action = rt.last
    assert (lost, state, action) == (False, 12, 7) and abs(ae) < 1e-12 and abs(de) < 1e-3
    assert rt.greedy_action_of(CAL.distances(raw)) == 7
    # a 10-value reply (some firmwares) is cut to the 8 proximity values
    assert rt.step(raw + [0, 0]) == (667, 0)


def test_lost_stops_the_motors_and_ends_the_episode() -> None:
    rt = Runtime(default_document("embedded"), learn=True, epsilon=0.0)
    rt.step(_readings([0.05] + [INF] * 7))
    assert rt.learner.traces() == {} and rt.updates == 0
    rt.step(_readings([0.05] + [INF] * 7))
    assert rt.learner.traces() != {}
    assert rt.step(_readings([INF] * 8)) == (0, 0)
    assert rt.learner.traces() == {} and rt.lost_steps == 1 and rt.updates == 2
    assert rt.reward_sum < 0.0
    rt.step(_readings([0.05] + [INF] * 7))
    assert rt.updates == 2  # no transition starts from a lost state


def test_epsilon_defaults() -> None:
    doc = default_document("embedded")
    assert Runtime(doc).epsilon == 0.0
    assert Runtime(doc, learn=True).epsilon == doc["hyper"]["epsilon"]
    assert Runtime(doc, epsilon=0.5).epsilon == 0.5
    with pytest.raises(ValueError):
        Runtime(doc, epsilon=1.5)


def _pi_greedy(q: list[float]) -> list[float]:
    best = max(q)
    k = q.count(best)
    return [1.0 / k if v == best else 0.0 for v in q]


@pytest.mark.parametrize("target", ["greedy", "epsilon-greedy"])
def test_learning_replays_by_hand(target: str) -> None:
    """The runtime's updates equal GQ(lambda) driven by hand with SPEC section 6's quantities."""
    doc = default_document("embedded")
    doc["hyper"]["target"] = target
    h, rp = doc["hyper"], doc["reward"]
    eps = 0.3  # behaviour; an epsilon-greedy target keeps the file's epsilon (0.1)

    def pi_of(q: list[float]) -> list[float]:
        greedy = _pi_greedy(q)
        if target == "greedy":
            return greedy
        return [h["epsilon"] / 9 + (1 - h["epsilon"]) * g for g in greedy]
    rt = Runtime(doc, learn=True, epsilon=eps, rng=random.Random(1))
    shadow = GQLambda(225, h["alpha"], h["eta"])
    pick = random.Random(1)
    sensor_rng = random.Random(2)
    prev = None
    est = rt.estimator
    for t in range(400):
        d = [sensor_rng.uniform(0.0, 0.15) if sensor_rng.random() < 0.5 else INF for _ in range(8)]
        if t % 50 == 49:
            d = [INF] * 8
        raw = _readings(d)
        left_right = rt.step(raw)
        de, ae, lost = est(CAL.distances(raw))
        if prev is not None:
            feature, rho = prev
            if lost:
                r = -rp["lost_penalty"]
                shadow.learn({feature: 1.0}, {}, h["lambda"], 0.0, r, rho)
            else:
                s = rt.grid.index(de, ae)
                q = shadow.theta[s * 9 : s * 9 + 9]
                r = -(rp["distance_weight_per_m"] * abs(de) + rp["angle_weight_per_rad"] * abs(ae))
                bar = {s * 9 + a: p for a, p in enumerate(pi_of(q)) if p > 0}
                shadow.learn({feature: 1.0}, bar, h["lambda"], h["gamma"], r, rho)
        if lost:
            shadow.reset_traces()
            prev = None
            assert left_right == (0, 0)
            continue
        s = rt.grid.index(de, ae)
        q = shadow.theta[s * 9 : s * 9 + 9]
        greedy = q.index(max(q))
        a = pick.randrange(9) if pick.random() < eps else greedy
        b = eps / 9 + (1 - eps) * (a == greedy)
        prev = (s * 9 + a, pi_of(q)[a] / b)
        assert left_right == tuple(doc["actions"]["steps_per_s"][a])
    assert rt.updates > 300
    assert max(abs(x - y) for x, y in zip(rt.learner.theta, shadow.theta)) < 1e-9
    assert max(abs(x - y) for x, y in zip(rt.learner.w, shadow.w)) < 1e-9
    assert any(x != 0.0 for x in shadow.theta)


def test_save_is_loadable_and_records_robot_steps(tmp_path: Path) -> None:
    rt = Runtime(default_document("embedded"), learn=True, rng=random.Random(3))
    for k in range(30):
        rt.step(_readings([0.02 + 0.001 * k] + [INF] * 6 + [0.03]))
    path = tmp_path / "learned.json"
    rt.save(str(path))
    rt.save(str(path))  # saving twice does not double-count
    loaded = weights.load(str(path))
    assert loaded["theta"] == rt.learner.theta and loaded["w"] == rt.learner.w
    assert loaded["provenance"]["robot_steps"] == rt.updates == 29
    again = Runtime(loaded, learn=True)
    assert again.document()["provenance"]["robot_steps"] == 29
