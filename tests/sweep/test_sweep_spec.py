"""Sweep files: trials are the cross product, names are distinct, errors point at their line."""

import math
import re
from pathlib import Path

import pytest

from formation.scenario import load_scenario
from formation.sweep.spec import format_value, key_problem, load_sweep, short_labels, trial_names
from formation.yamlconfig import ConfigError

REPO = Path(__file__).resolve().parents[2]
QUICK = REPO / "scenarios" / "quick.yaml"


def write(tmp_path, text: str, name: str = "sweep.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def error_of(path: Path) -> str:
    with pytest.raises(ConfigError) as info:
        load_sweep(path)
    return str(info.value)


def test_trials_are_the_cross_product_with_seeds_innermost(tmp_path):
    path = write(tmp_path, f"""\
base: {QUICK}
seeds: [3, 7]
grid:
  learner.lam: [0.0, 0.8]
  learner.alpha: [0.1, 0.2, 0.3]
set:
  run.steps: 500
""")
    sweep = load_sweep(path)
    assert len(sweep.trials) == 2 * 3 * 2
    base = load_scenario(QUICK)
    expected = [(lam, alpha, seed) for lam in (0.0, 0.8) for alpha in (0.1, 0.2, 0.3) for seed in (3, 7)]
    for trial, (lam, alpha, seed) in zip(sweep.trials, expected):
        assert trial.overrides == {"learner.lam": lam, "learner.alpha": alpha}
        assert trial.seed == seed
        s = trial.scenario
        assert (s.learner.lam, s.learner.alpha, s.run.seed, s.run.steps) == (lam, alpha, seed, 500)
        # everything not overridden comes from the base file
        assert s.followers == base.followers and s.learner.gamma == base.learner.gamma and s.world == base.world
    assert sweep.trials[0].name == "lam=0.0_alpha=0.1_seed=3"
    assert sweep.trials[0].group == "lam=0.0_alpha=0.1"
    assert len({t.name for t in sweep.trials}) == 12
    assert len({t.scenario.digest for t in sweep.trials}) == 12


def test_base_is_relative_to_the_sweep_file_and_steps_override_set(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "base.yaml").write_text(QUICK.read_text())
    path = write(tmp_path / "sub", "base: ../base.yaml\nseeds: [0]\nset: {run.steps: 500}\n")
    sweep = load_sweep(path, steps=123)
    assert sweep.base_path == (tmp_path / "base.yaml").resolve()
    [trial] = sweep.trials
    assert trial.name == "seed=0" and trial.group == "all" and trial.overrides == {}
    assert trial.scenario.run.steps == 123


def test_unknown_dotted_key_is_an_error_at_its_line(tmp_path):
    path = write(tmp_path, f"""\
base: {QUICK}
seeds: [0]
grid:
  learner.lam: [0.0]
  learner.lamda: [0.5]
set:
  run.nope: 3
""")
    message = error_of(path)
    assert re.search(rf"{re.escape(str(path))}:5:3: grid\.learner\.lamda: unknown key 'lamda' in learner", message)
    assert f"{path}:7:3: set.run.nope: unknown key 'nope' in run" in message


def test_value_rejected_by_the_scenario_names_line_trial_and_key(tmp_path):
    path = write(tmp_path, f"""\
base: {QUICK}
seeds: [0, 1]
grid:
  learner.lam: [0.4, 1.5]
""")
    message = error_of(path)
    # line 4, column of the second list item; the seed does not matter, so the trial is named without it
    assert message.startswith(f"{path}:4:22: trial lam=1.5: learner.lam = 1.5: learner.lam: ")
    assert "less than or equal to 1" in message
    assert message.count("\n") == 0  # reported once, not once per seed


def test_cross_field_error_blames_the_swept_key(tmp_path):
    path = write(tmp_path, f"""\
base: {QUICK}
seeds: [0]
grid:
  leader.speed_min: [0.02, 0.1]
set:
  leader.speed_max: 0.05
""")
    message = error_of(path)
    assert message.startswith(f"{path}:4:28: trial speed_min=0.1: leader.speed_min = 0.1: leader: ")
    assert "speed_min 0.1 > speed_max 0.05" in message


@pytest.mark.parametrize(
    ("body", "line", "fragment"),
    [
        ("seeds: [0, 1, 0]\n", 2, "seeds[2]: duplicate seed 0"),
        ("seeds: [0, -1]\n", 2, "seeds[1]: a seed is >= 0"),
        ("seeds: []\n", 2, "seeds: List should have at least 1 item"),
        ("seeds: [0.5]\n", 2, "seeds.0: Input should be a valid integer"),
        ("seeds: [0]\ngrid:\n  run.seed: [1, 2]\n", 4, "run.seed cannot be swept: list the seeds under `seeds:`"),
        ("seeds: [0]\ngrid:\n  learner.lam: [0.1, 0.1]\n", 4, "grid.learner.lam[1]: duplicate value 0.1"),
        ("seeds: [0]\ngrid:\n  learner.lam: []\n", 4, "grid.learner.lam: List should have at least 1 item"),
        ("seeds: [0]\ngrid:\n  learner.lam.x: [1]\n", 4, "learner.lam is a value, not a section"),
        ("seeds: [0]\ngrid:\n  learner.lam: [0.1]\nset:\n  learner.lam: 0.2\n", 6, "set.learner.lam: also in grid"),
        ("seeds: [0]\nsteps: 5\n", 3, "steps: unknown key"),
    ],
)
def test_sweep_file_errors_carry_line_numbers(tmp_path, body, line, fragment):
    path = write(tmp_path, f"base: {QUICK}\n{body}")
    message = error_of(path)
    assert message.startswith(f"{path}:{line}:"), message
    assert fragment in message, message


def test_missing_base_is_reported_at_the_base_line(tmp_path):
    path = write(tmp_path, "seeds: [0]\nbase: nowhere.yaml\n")
    assert error_of(path).startswith(f"{path}:2:7: base: no such scenario file {tmp_path / 'nowhere.yaml'}")


def test_errors_in_the_base_scenario_name_the_base_file(tmp_path):
    (tmp_path / "bad.yaml").write_text("learner:\n  lam: 2\n")
    path = write(tmp_path, "base: bad.yaml\nseeds: [0]\n")
    assert error_of(path).startswith(f"{tmp_path / 'bad.yaml'}:2:8: learner.lam:")


def test_key_problem_walks_the_schema():
    assert key_problem("learner.lam") is None
    assert key_problem("world.track.radius") is None
    assert key_problem("world.track") is None  # a whole section may be set to a mapping
    assert "unknown key 'x' in the scenario" in key_problem("x.y")
    assert "name cannot be swept" in key_problem("name")


def test_short_labels_are_the_shortest_unambiguous_suffix():
    assert short_labels(["learner.lam", "learner.alpha"]) == {"learner.lam": "lam", "learner.alpha": "alpha"}
    assert short_labels(["world.track.radius", "track.radius", "leader.speed_min"]) == {
        "world.track.radius": "world.track.radius", "track.radius": "track.radius", "leader.speed_min": "speed_min"}


def test_format_value_is_file_name_safe():
    assert [format_value(v) for v in (0.4, 1e-05, 3, True, "a/b c")] == ["0.4", "1e-05", "3", "true", "a_b_c"]
    assert format_value([0.09, 0.17]) == "_0.09_0.17_"


def test_names_stay_distinct_when_sanitising_collides():
    names = trial_names([{"state.source": "a/b"}, {"state.source": "a_b"}], (0, 1))
    assert len(set(names)) == 4
    assert all(name.startswith("source=a_b~") for name in names)
    assert names[0].endswith("_seed=0") and names[1].endswith("_seed=1")
    assert names[0].rsplit("_seed=", 1)[0] == names[1].rsplit("_seed=", 1)[0]


def test_every_sweep_file_in_scenarios_loads():
    paths = sorted((REPO / "scenarios").glob("sweep-*.yaml"))
    assert paths
    for path in paths:
        sweep = load_sweep(path)
        assert len(sweep.trials) == len(sweep.seeds) * math.prod(len(values) for values in sweep.grid.values())


def test_steps_override_wins_over_grid_and_set(tmp_path):
    path = write(tmp_path, f"base: {QUICK}\nseeds: [0]\ngrid:\n  run.steps: [100, 200]\nset:\n  run.window: 50\n")
    assert [t.scenario.run.steps for t in load_sweep(path).trials] == [100, 200]
    sweep = load_sweep(path, steps=30)
    assert sweep.steps == 30 and sweep.fixed == {"run.window": 50}
    assert [t.scenario.run.steps for t in sweep.trials] == [30, 30]
    assert [t.name for t in sweep.trials] == ["steps=100_seed=0", "steps=200_seed=0"]
