"""Transfer experiment: reduced-profile learning from scratch vs from projected full-profile weights.

    python benchmarks/transfer.py [--out runs/transfer] [--source-steps N] [--target-steps N]
                                  [--seeds 0 1 2] [--reuse-source]

1. trains scenarios/transfer-source.yaml (full 9x9/7x7, leader + 1 follower) into OUT/source;
2. exports follower 1 with the embedded profile (formation.export.export_run: the value function
   projected onto 5x5/3x3 by formation.transfer) to OUT/transfer.json;
3. for each seed, trains scenarios/transfer-target.yaml (5x5/3x3) from scratch (OUT/scratch-sS) and
   from the transferred weights (OUT/transfer-sS, formation.transfer.init_weights);
4. prints a table: metrics.json stabilisation_step (first step from which the trailing
   `stabilisation_window` 3x3 share stays >= 95 %), the first step at which that share reaches
   95 % (from curves.npz), the final windowed 3x3 share, and the ratio
   transfer / scratch (a run that never stabilises counts as the full run length, marked ">").
The same commands by hand: `formation run scenarios/transfer-source.yaml`, `formation export RUN
--profile embedded -o t.json`, `formation run scenarios/transfer-target.yaml` and `formation
run-from scenarios/transfer-target.yaml --init-weights t.json`.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from embedded import weights as weights_file
from formation.export import export_run
from formation.run import Trainer, with_run_overrides
from formation.scenario import load_scenario
from formation.transfer import init_weights

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "scenarios" / "transfer-source.yaml"
TARGET = ROOT / "scenarios" / "transfer-target.yaml"


def train(scenario_path: Path, out: Path, *, steps: int | None, seed: int | None = None, init: dict | None = None) -> dict:
    scenario = with_run_overrides(load_scenario(scenario_path), steps=steps, seed=seed)
    trainer = Trainer(scenario, out, record=False)
    if init is not None:
        init_weights(trainer.agents, init)
    trainer.start()
    return trainer.train(progress=False)


def first_reach(run_dir: Path, threshold: float = 0.95) -> int | None:
    """First sampled step at which the trailing stabilisation-window 3x3 share is >= threshold."""
    with np.load(run_dir / "curves.npz") as curves:
        above = np.flatnonzero(curves["follower_1/stable_share_3x3"] >= threshold)
        return int(curves["steps"][above[0]]) if len(above) else None


def result(metrics: dict) -> tuple[int | None, float, int]:
    follower = metrics["followers"]["follower_1"]
    return follower["stabilisation_step"], follower["window"]["share_3x3"], metrics["steps"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/transfer")
    parser.add_argument("--source-steps", type=int, help="override the source scenario's run.steps")
    parser.add_argument("--target-steps", type=int, help="override the target scenario's run.steps")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="target-run seeds")
    parser.add_argument("--reuse-source", action="store_true", help="reuse OUT/source if it finished")
    parser.add_argument("--reuse-targets", action="store_true", help="reuse finished target runs (table only)")
    args = parser.parse_args()
    out = Path(args.out)
    started = time.perf_counter()
    source = out / "source"
    if not (args.reuse_source and (source / "metrics.json").is_file()):
        train(SOURCE, source, steps=args.source_steps)
    source_metrics = json.loads((source / "metrics.json").read_text())
    doc = export_run(source, profile="embedded")
    weights_file.dump(doc, str(out / "transfer.json"))
    rows = []
    for seed in args.seeds:
        if not (args.reuse_targets and (out / f"scratch-s{seed}" / "metrics.json").is_file()):
            train(TARGET, out / f"scratch-s{seed}", steps=args.target_steps, seed=seed)
        if not (args.reuse_targets and (out / f"transfer-s{seed}" / "metrics.json").is_file()):
            train(TARGET, out / f"transfer-s{seed}", steps=args.target_steps, seed=seed, init=doc)
        runs = [out / f"scratch-s{seed}", out / f"transfer-s{seed}"]
        rows.append((seed, *(result(json.loads((r / "metrics.json").read_text())) + (first_reach(r),) for r in runs)))
    src_step, src_share, src_steps = result(source_metrics)
    print(f"{platform.machine()}, {time.strftime('%Y-%m-%d')}, total wall time {time.perf_counter() - started:.0f} s")
    print(f"source (full 9x9/7x7): {src_steps} steps, stabilised at {src_step}, final window 3x3 share {src_share:.3f}")
    print("seed | scratch: stabilised at | first >= 95 % | 3x3 share | transfer: stabilised at | first >= 95 %"
          " | 3x3 share | transfer/scratch (stabilised)")
    for seed, (s_step, s_share, s_total, s_first), (t_step, t_share, t_total, t_first) in rows:
        s_eff = s_step if s_step is not None else s_total
        t_eff = t_step if t_step is not None else t_total
        mark = (">" if s_step is None else "") + str(s_eff), (">" if t_step is None else "") + str(t_eff)
        ratio = f"{t_eff / s_eff:.1%}" if s_eff else "n/a"
        print(f"{seed:4d} | {mark[0]:>22} | {str(s_first):>13} | {s_share:9.3f} | {mark[1]:>23} | {str(t_first):>13}"
              f" | {t_share:9.3f} | {ratio}")


if __name__ == "__main__":
    main()
