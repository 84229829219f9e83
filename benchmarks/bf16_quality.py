"""Learning quality of `--precision bf16` against fp32: TD3 on Reacher-v5, same seeds, side by side.

    python benchmarks/bf16_quality.py --out bench/bf16 [--seeds 0,1,2,3] [--steps 100000] [--jobs 2]
    python benchmarks/bf16_quality.py --out bench/bf16 --summarize     # only print the table

Trains TD3 for each seed in both precisions (one thread per run, `--jobs` runs at a time; a
finished run is kept and not trained again), then prints per-seed evaluations at a few steps, the
mean over the last five evaluations, and the paired difference bf16 - fp32 with its spread. On 2
cores the default (4 seeds, 100k steps) takes about 30 minutes.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PRECISIONS = ("fp32", "bf16")


def run_dir(out: Path, precision: str, seed: int) -> Path:
    return out / f"{precision}_s{seed}"


def train(out: Path, precision: str, seed: int, steps: int) -> None:
    d = run_dir(out, precision, seed)
    if (d / "run.json").exists():
        return
    cmd = [sys.executable, "-m", "td3core", "train", "--method", "td3", "--seed", str(seed), "--precision", precision,
           "--total-steps", str(steps), "--threads", "1", "--out", str(d), "--log-every", "10000"]
    with open(out / f"{precision}_s{seed}.log", "w") as log:
        subprocess.run(cmd, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, check=True,
                       env={**os.environ, "OMP_NUM_THREADS": "1"})


def evaluations(d: Path) -> dict[int, float]:
    with open(d / "evaluations.csv") as f:
        return {int(r["step"]): float(r["mean_return"]) for r in csv.DictReader(f)}


def summarize(out: Path, seeds: list[int]) -> None:
    runs = {(p, s): evaluations(run_dir(out, p, s)) for p in PRECISIONS for s in seeds
            if (run_dir(out, p, s) / "run.json").exists()}
    seeds = [s for s in seeds if all((p, s) in runs for p in PRECISIONS)]
    if not seeds:
        raise SystemExit(f"no seed has both precisions finished under {out}")
    last = max(runs[("fp32", seeds[0])])
    marks = [m for m in (20_000, 50_000, last) if m <= last]

    def tail(ev):  # mean of the last five evaluations: steadier than the final one
        return statistics.fmean([ev[k] for k in sorted(ev)[-5:]])

    print(f"TD3, Reacher-v5, {last:,} steps, seeds {','.join(map(str, seeds))}: average return of 10 "
          f"evaluation episodes\n")
    print("| precision | seed | " + " | ".join(f"at {m // 1000}k" for m in marks) + " | mean of last 5 | learning steps/s |")
    print("|---|---|" + "---|" * len(marks) + "---|---|")
    for p in PRECISIONS:
        for s in seeds:
            ev = runs[(p, s)]
            sps = json.loads((run_dir(out, p, s) / "run.json").read_text())["learning_steps_per_second"]
            print(f"| {p} | {s} | " + " | ".join(f"{ev[m]:.2f}" for m in marks) + f" | {tail(ev):.2f} | {sps:.0f} |")
    print()
    for p in PRECISIONS:
        finals = [runs[(p, s)][last] for s in seeds]
        tails = [tail(runs[(p, s)]) for s in seeds]
        print(f"{p}: at {last // 1000}k {statistics.fmean(finals):.2f} +- {statistics.pstdev(finals):.2f}; "
              f"mean of last 5 {statistics.fmean(tails):.2f} +- {statistics.pstdev(tails):.2f}  (mean +- std over seeds)")
    diff = [tail(runs[("bf16", s)]) - tail(runs[("fp32", s)]) for s in seeds]
    print(f"paired bf16 - fp32 (mean of last 5): {statistics.fmean(diff):+.2f} "
          f"(per seed {', '.join(f'{d:+.2f}' for d in diff)})")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True, help="folder for the runs (kept between invocations)")
    p.add_argument("--seeds", default="0,1,2,3")
    p.add_argument("--steps", type=int, default=100_000)
    p.add_argument("--jobs", type=int, default=2, help="runs at a time (one thread each)")
    p.add_argument("--summarize", action="store_true", help="only print the table of finished runs")
    a = p.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    a.out.mkdir(parents=True, exist_ok=True)
    if not a.summarize:
        with ThreadPoolExecutor(a.jobs) as pool:
            for f in [pool.submit(train, a.out, pr, s, a.steps) for s in seeds for pr in PRECISIONS]:
                f.result()
    summarize(a.out, seeds)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
