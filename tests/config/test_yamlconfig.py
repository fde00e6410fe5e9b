"""The safe YAML loader and scenario validation: every error names file:line:column."""

import re

import pytest

from formation.scenario import Scenario, load_scenario
from formation.yamlconfig import MAX_CONFIG_BYTES, ConfigError


def _write(tmp_path, text, name="s.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _error(path):
    with pytest.raises(ConfigError) as caught:
        load_scenario(path)
    return str(caught.value)


def test_yaml11_exponent_without_dot_is_a_float(tmp_path):
    scenario = load_scenario(_write(tmp_path, "learner:\n  alpha: 1e-3\n  eta: 2E0\n"))
    assert scenario.learner.alpha == 0.001 and isinstance(scenario.learner.alpha, float)
    assert scenario.learner.eta == 2.0


def test_on_is_not_a_boolean(tmp_path):
    message = _error(_write(tmp_path, "name: x\nstate:\n  source: on\n"))
    assert message.endswith("s.yaml:3:11: state.source: Input should be 'sensors' or 'absolute'")


def test_duplicate_key_names_both_lines(tmp_path):
    message = _error(_write(tmp_path, "followers:\n  count: 4\n  count: 5\n"))
    assert re.search(r"s\.yaml:3:3: duplicate key 'count' \(first defined on line 2\)$", message)


def test_unknown_key_points_at_the_key(tmp_path):
    message = _error(_write(tmp_path, "learner:\n  alpha: 0.1\n  colour: red\n"))
    assert message.endswith("s.yaml:3:3: learner.colour: unknown key")


def test_all_errors_reported_at_once_with_lines(tmp_path):
    text = "learner:\n  lam: 1.5\n  epsilon: -1\nrun:\n  steps: ten\n"
    lines = _error(_write(tmp_path, text)).splitlines()
    assert [line.split(": ")[0].rsplit(":", 2)[-2] for line in lines] == ["2", "3", "5"]
    assert "learner.lam" in lines[0] and "learner.epsilon" in lines[1] and "run.steps" in lines[2]


def test_cross_field_rule_is_located(tmp_path):
    message = _error(_write(tmp_path, "leader:\n  speed_min: 0.1\n  speed_max: 0.05\n"))
    assert "s.yaml:2:3: leader: speed_min 0.1 > speed_max 0.05" in message


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("", "file is empty"),
        ("   \n# only a comment\n", "file is empty"),
        ("- 1\n- 2\n", "expected a mapping"),
        ("a: [1, 2\n", "s.yaml:2:1"),
        ("a: !!python/object:os.system {}\n", "YAML tag 'tag:yaml.org,2002:python/object:os.system' is not allowed"),
        ("a: !!binary aGVsbG8=\n", "YAML tag"),
    ],
)
def test_malformed_files(tmp_path, text, expected):
    assert expected in _error(_write(tmp_path, text))


def test_binary_huge_missing_and_folder(tmp_path):
    binary = tmp_path / "b.yaml"
    binary.write_bytes(b"name: x\x00\x01")
    assert "binary file" in _error(binary)
    huge = tmp_path / "h.yaml"
    huge.write_text("a: 1\n" * (MAX_CONFIG_BYTES // 5 + 1))
    assert "limit" in _error(huge)
    assert "no such file" in _error(tmp_path / "missing.yaml")
    assert "is a folder" in _error(tmp_path)
    latin = tmp_path / "l.yaml"
    latin.write_bytes("name: caf\xe9\n".encode("latin-1"))
    assert "not UTF-8" in _error(latin)


def test_defaults_and_derived_values():
    scenario = Scenario()
    assert scenario.followers.optimal_distance == pytest.approx(sum(scenario.followers.distance_band) / 2)
    assert len(scenario.digest) == 64
    changed = scenario.with_overrides({"learner.lam": 0.4, "run.steps": 7})
    assert (changed.learner.lam, changed.run.steps) == (0.4, 7)
    assert changed.digest != scenario.digest and scenario.learner.lam != 0.4


def test_scenario_is_frozen():
    with pytest.raises(Exception):
        Scenario().run.steps = 3  # type: ignore[misc]


def test_epsilon_schedule():
    from formation.scenario import Learner

    assert Learner(epsilon=0.1).epsilon_at(10**6) == 0.1
    schedule = Learner(epsilon=0.1, epsilon_final=0.01, epsilon_decay_steps=1000)
    assert schedule.epsilon_at(0) == 0.1 and schedule.epsilon_at(500) == pytest.approx(0.055)
    assert schedule.epsilon_at(1000) == pytest.approx(0.01) and schedule.epsilon_at(5000) == pytest.approx(0.01)
