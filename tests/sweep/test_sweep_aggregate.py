"""results.csv rows, the per-combination summary and summary.png, from hand-made metrics."""

import csv
import math
from pathlib import Path

import pytest

from formation.sweep.aggregate import columns, format_table, summarise, trial_row, write_csv
from formation.report import draw_summary, x_positions
from formation.sweep.spec import load_sweep
from formation.sweep.stats import t975
from formation.sweep.trial import TrialOutcome

QUICK = Path(__file__).resolve().parents[2] / "scenarios" / "quick.yaml"


def fake_metrics(shares, optimal, stable, steps_per_second=1000.0):
    followers = {
        f"follower_{i + 1}": {"window": {"share_3x3": s, "share_optimal_cell": o}, "stabilisation_step": t}
        for i, (s, o, t) in enumerate(zip(shares, optimal, stable))
    }
    return {"steps": 500, "steps_per_second": steps_per_second, "wall_time_s": 0.5, "followers": followers}


@pytest.fixture
def sweep(tmp_path):
    path = tmp_path / "sweep.yaml"
    path.write_text(f"base: {QUICK}\nseeds: [0, 1, 2]\ngrid:\n  learner.lam: [0.0, 0.8]\nset: {{run.steps: 500}}\n")
    return load_sweep(path)


def test_trial_row_means_over_followers(sweep):
    trial = sweep.trials[0]
    row = trial_row(trial, TrialOutcome(trial.name, "ran"), fake_metrics([0.5, 0.7], [0.2, 0.4], [300, 100]))
    assert row["trial"] == "lam=0.0_seed=0" and row["learner.lam"] == 0.0 and row["seed"] == 0
    assert (row["status"], row["source"], row["error"]) == ("ok", "ran", None)
    assert row["follower_2.share_3x3"] == 0.7 and row["follower_1.stabilisation_step"] == 300
    assert row["mean.share_3x3"] == pytest.approx(0.6) and row["mean.share_optimal_cell"] == pytest.approx(0.3)
    assert row["mean.stabilisation_step"] == 200 and row["stabilised"] == 2
    never = trial_row(trial, None, fake_metrics([0.5, 0.7], [0.2, 0.4], [300, None]))
    assert never["source"] == "reused" and never["mean.stabilisation_step"] is None and never["stabilised"] == 1


def test_rows_without_metrics(sweep):
    trial = sweep.trials[0]
    failed = trial_row(trial, TrialOutcome(trial.name, "failed", error="ValueError: x"), None)
    assert (failed["status"], failed["error"]) == ("failed", "ValueError: x") and "mean.share_3x3" not in failed
    assert trial_row(trial, None, None)["status"] == "pending"
    assert trial_row(trial, TrialOutcome(trial.name, "interrupted"), None)["status"] == "interrupted"


def test_csv_round_trip(sweep, tmp_path):
    rows = [trial_row(t, TrialOutcome(t.name, "ran"), fake_metrics([0.5], [0.25], [None])) for t in sweep.trials[:2]]
    rows.append(trial_row(sweep.trials[2], TrialOutcome(sweep.trials[2].name, "failed", error="boom, with comma"), None))
    path = write_csv(rows, tmp_path / "results.csv")
    with path.open(newline="") as handle:
        read = list(csv.DictReader(handle))
    assert list(read[0]) == columns(rows)
    assert read[0]["mean.share_3x3"] == "0.5" and read[0]["mean.stabilisation_step"] == ""
    assert read[2]["error"] == "boom, with comma" and read[2]["follower_1.share_3x3"] == ""


def test_summary_is_mean_and_t_interval_over_seeds(sweep, tmp_path):
    shares = {0: [0.5, 0.6, 0.7], 1: [0.9, 0.9, 0.9]}
    rows = []
    for trial in sweep.trials:
        k = 0 if trial.overrides["learner.lam"] == 0.0 else 1
        s = shares[k][trial.seed]
        stable = [1000 + 100 * trial.seed] if k == 0 or trial.seed else [None]
        rows.append(trial_row(trial, TrialOutcome(trial.name, "ran"), fake_metrics([s], [s / 2], stable)))
    first, second = summarise(sweep, rows)
    assert (first.group, first.ok, first.trials) == ("lam=0.0", 3, 3)
    assert first.share_3x3.mean == pytest.approx(0.6)
    assert first.share_3x3.half_width == pytest.approx(t975(2) * 0.1 / math.sqrt(3))  # s = 0.1
    assert first.stabilisation_step.mean == pytest.approx(1100) and first.stabilisation_step.n == 3
    assert second.share_3x3.half_width == pytest.approx(0.0)
    assert second.stabilisation_step.n == 2 and second.stabilisation_step.mean == pytest.approx(1150)
    table = format_table([first, second]).splitlines()
    assert table[0].split()[:2] == ["combination", "ok"]
    assert table[1].startswith("lam=0.0") and "60.0 ± 24.8" in table[1] and "(3/3)" in table[1]
    assert "90.0 ± 0.0" in table[2] and "(2/3)" in table[2]

    png = draw_summary(sweep, [first, second], tmp_path / "summary.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert x_positions(sweep, [first, second]) == ([0.0, 0.8], ["0", "0.8"], "learner.lam")


def test_x_positions_for_non_numeric_grids(tmp_path):
    path = tmp_path / "sweep.yaml"
    path.write_text(f"base: {QUICK}\nseeds: [0]\ngrid:\n  state.source: [sensors, absolute]\n")
    sweep = load_sweep(path)
    rows = [trial_row(t, TrialOutcome(t.name, "failed"), None) for t in sweep.trials]
    summaries = summarise(sweep, rows)
    assert x_positions(sweep, summaries) == ([0.0, 1.0], ["source=sensors", "source=absolute"], "combination")
    assert "-" in format_table(summaries).splitlines()[1]


def test_plot_keeps_its_x_range_when_nothing_stabilised(sweep):
    from formation.report import summary_figure

    rows = [trial_row(t, TrialOutcome(t.name, "ran"), fake_metrics([0.4], [0.1], [None])) for t in sweep.trials]
    summaries = summarise(sweep, rows)
    share_ax, stable_ax = summary_figure(sweep, summaries).axes
    assert stable_ax.get_xlim() == share_ax.get_xlim() and share_ax.get_xlim()[0] < 0.0 < 0.8 < share_ax.get_xlim()[1]
    assert any("no seed stabilised" in text.get_text() for text in stable_ax.texts)
    assert [text.get_text() for text in stable_ax.texts if "/" in text.get_text()] == ["0/3", "0/3"]
