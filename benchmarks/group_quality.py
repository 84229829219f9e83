"""Learning quality of group training: 10 seeds as one group (bf16, and fp32) against single fp32 runs.

    python benchmarks/group_quality.py --out bench/quality [--seeds 0-9] [--steps 100000] [--single-seeds 0-9]
    python benchmarks/group_quality.py --out bench/quality --mkl-isa   # also the fp32 group on mkl-isa
    python benchmarks/group_quality.py --out bench/isa --mkl-isa --no-bf16 --single-seeds none   # only that
    python benchmarks/group_quality.py --out bench/quality --summarize     # only print the tables

Trains TD3 on Reacher-v5 three ways with the same seeds: one group of all seeds in fp32, one in
bf16 (each one process, one thread), and each `--single-seeds` seed as its own fp32 run (`--jobs`
processes at a time; a finished arm is kept and not trained again). Prints, per arm, the mean and
the IQM over seeds of each seed's mean of its last five evaluations, with 95% bootstrap CIs, and
the paired differences against the single fp32 runs; and whether every single run is its group
member's twin bit for bit (then the fp32 group stands for the single runs of the seeds not run alone).
With --mkl-isa, a fourth arm trains the fp32 group on the mkl-isa product path (td3core.products) and is
compared, paired by seed, with the fp32 group on the default path: another kernel learns as well.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from td3core.config import parse_seeds

ROOT = Path(__file__).resolve().parents[1]

ARMS = ("single fp32", "group fp32", "group bf16", "group fp32 mkl-isa")


def arm_dir(out: Path, arm: str) -> Path:
    return out / arm.replace(" ", "_")


def run_dir(out: Path, arm: str, seed: int) -> Path:
    return arm_dir(out, arm) / f"seed{seed}"


def train(out: Path, arm: str, seeds: list[int], steps: int) -> None:
    kind, precision, *path = arm.split()
    todo = [s for s in seeds if not (run_dir(out, arm, s) / "run.json").exists()]
    if not todo:
        return
    who = (
        ["--seeds", ",".join(map(str, todo)), "--out", str(arm_dir(out, arm) / "seed{seed}")]
        if kind == "group"
        else ["--seed", str(todo[0]), "--out", str(run_dir(out, arm, todo[0]))]
    )
    cmd = [
        sys.executable,
        "-m",
        "td3core",
        "train",
        "--method",
        "td3",
        *who,
        "--precision",
        precision,
        "--total-steps",
        str(steps),
        "--threads",
        "1",
        "--log-every",
        "10000",
        "--products",
        path[0] if path else "default",
    ]
    log = arm_dir(out, arm) / (f"seed{todo[0]}.log" if kind == "single" else "group.log")
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "a") as f:
        subprocess.run(
            cmd, cwd=ROOT, stdout=f, stderr=subprocess.STDOUT, check=True, env={**os.environ, "OMP_NUM_THREADS": "1"}
        )


def tail_mean(d: Path, k: int = 5) -> float:
    """Mean of a run's last k evaluations (each the mean of 10 episodes): steadier than the final one."""
    with open(d / "evaluations.csv") as f:
        rows = list(csv.DictReader(f))
    return float(np.mean([float(r["mean_return"]) for r in rows[-k:]]))


def mean_ci(x: np.ndarray) -> tuple[float, float]:
    from td3workflow import studystats

    lo, hi = studystats._bootstrap(
        (x,), lambda v, axis=-1: np.mean(v, axis=axis), confidence=0.95, n_resamples=10000, seed=0
    )
    return float(lo), float(hi)


def summarize(out: Path, seeds: list[int], single_seeds: list[int]) -> None:
    from td3workflow import studystats

    def scores(arm, ss):
        return np.array([tail_mean(run_dir(out, arm, s)) for s in ss])

    # The group arms whose every seed has finished (an arm not asked for has none).
    groups = {
        arm: scores(arm, seeds) for arm in ARMS[1:] if all((run_dir(out, arm, s) / "run.json").exists() for s in seeds)
    }
    group32 = groups["group fp32"]
    singles = {
        s: tail_mean(run_dir(out, "single fp32", s))
        for s in single_seeds
        if (run_dir(out, "single fp32", s) / "run.json").exists()
    }
    twins = {
        s: (run_dir(out, "single fp32", s) / "evaluations.csv").read_bytes()
        == (run_dir(out, "group fp32", s) / "evaluations.csv").read_bytes()
        for s in singles
    }
    steps = json.loads((run_dir(out, "group fp32", seeds[0]) / "run.json").read_text())["completed_steps"]
    print(
        f"TD3, Reacher-v5, {len(seeds)} seeds x {steps:,} steps; per seed the mean of its last 5 evaluations "
        f"(10 episodes each); 95% bootstrap CIs over seeds\n"
    )
    print("| arm | seeds | mean [95% CI] | IQM [95% CI] |\n|---|---|---|---|")
    arms = [("single fp32", np.array(list(singles.values())), sorted(singles))]
    arms += [(arm, x, seeds) for arm, x in groups.items()]
    for name, x, ss in arms:
        if len(x) < 2:
            continue
        m, (ml, mh) = x.mean(), mean_ci(x)
        q = studystats.iqm_ci(x)
        print(f"| {name} | {len(ss)} | {m:.2f} [{ml:.2f}, {mh:.2f}] | {q.point:.2f} [{q.low:.2f}, {q.high:.2f}] |")
    print("\nPaired differences (same seed), mean [95% bootstrap CI]:")
    pairs = [(f"{arm} - group fp32", x, group32) for arm, x in groups.items() if arm != "group fp32"]
    for name, a, b in pairs:
        d = a - b
        lo, hi = mean_ci(d)
        print(f"  {name}: {d.mean():+.3f} [{lo:+.3f}, {hi:+.3f}]  per seed {', '.join(f'{v:+.2f}' for v in d)}")
    if singles:
        d = np.array([group32[seeds.index(s)] - singles[s] for s in singles])
        print(f"  group fp32 - single fp32 ({len(singles)} seeds): {d.mean():+.3f}, max |d| {np.abs(d).max():.3g}")
        print(
            f"  single fp32 run bit-identical to its group fp32 member (evaluations.csv): "
            f"{sum(twins.values())} of {len(twins)} seeds"
        )
    per_seed = " | ".join(f"{s}" for s in seeds)
    print(f"\n| arm | {per_seed} |\n|---|{'---|' * len(seeds)}")
    for name, x in groups.items():
        print(f"| {name} | " + " | ".join(f"{v:.2f}" for v in x) + " |")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True, help="folder for the runs (kept between invocations)")
    p.add_argument("--seeds", default="0-9")
    p.add_argument("--single-seeds", default="0-9", help="seeds also trained as single fp32 runs (none: no single run)")
    p.add_argument("--steps", type=int, default=100_000)
    p.add_argument("--jobs", type=int, default=2, help="processes at a time (one thread each)")
    p.add_argument("--summarize", action="store_true", help="only print the tables of finished runs")
    p.add_argument("--mkl-isa", action="store_true", help="also train the fp32 group on the mkl-isa product path")
    p.add_argument("--no-bf16", action="store_true", help="leave out the bf16 group (slow where bf16 is emulated)")
    a = p.parse_args()
    seeds = parse_seeds(a.seeds)
    single = [] if a.single_seeds == "none" else parse_seeds(a.single_seeds)
    a.out.mkdir(parents=True, exist_ok=True)
    if not a.summarize:
        tasks = [("group fp32", seeds)] + ([] if a.no_bf16 else [("group bf16", seeds)])
        tasks += [("single fp32", [s]) for s in single]
        tasks += [("group fp32 mkl-isa", seeds)] if a.mkl_isa else []
        with ThreadPoolExecutor(a.jobs) as pool:
            for f in [pool.submit(train, a.out, arm, ss, a.steps) for arm, ss in tasks]:
                f.result()
    summarize(a.out, seeds, single)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
