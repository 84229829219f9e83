"""TD3's value error against the target smoothing noise sigma: does the smoothed policy's value predict it?

    python benchmarks/smoothing_noise.py --out bench/sigma [--sigmas 0.1,0.4] [--seeds 0-4] [--steps 30000]
        [--policy-delay 2] [--with docs/results/verify/tables/returns_table]   # + sigma 0.2: the verify runs

A measurement of the explanation of TD3's underestimation on Reacher (docs/results/verify): the
smoothed Bellman target's fixed point is the value of the policy acting with the target's clipped
noise, so the bias (estimate - true value) should follow that policy's value gap as sigma changes,
the control-cost part growing about as E|clip(eps)|^2. Trains TD3 at each sigma as one group of
the seeds (bf16, the verify scale's measurement settings; `--jobs` groups at a time; a finished
group is kept), then prints per sigma the final measurement's bias, smoothing gap (and its
control-cost part) and residual, means over seeds with 95% bootstrap CIs
(valuestats.smoothing_decomposition), and writes them to OUT/smoothing_noise.csv and .md.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "workflow" / "scripts"))
sys.path.insert(0, str(ROOT))
from td3core.config import parse_seeds  # noqa: E402

# The verify scale's settings (config.yaml scales.verify), so the sweep compares with its td3 runs.
SETTINGS = ["--precision", "bf16", "--eval-every", "5000", "--value-states", "10000"]
SETTINGS += ["--true-value-horizon", "500", "--checkpoint-every", "0"]


def group_dir(out: Path, sigma: float) -> Path:
    return out / f"sigma{sigma:g}"


def train(out: Path, sigma: float, seeds: list[int], steps: int, extra: list[str]) -> None:
    folder = group_dir(out, sigma)
    todo = [s for s in seeds if not (folder / f"seed{s}" / "run.json").exists()]
    if not todo:
        return
    cmd = [sys.executable, "-m", "td3core", "train", "--method", "td3", "--policy-noise", str(sigma)]
    cmd += ["--seeds", ",".join(map(str, todo)), "--out", str(folder / "seed{seed}"), "--total-steps", str(steps)]
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "train.log", "w") as log:
        subprocess.run([*cmd, *SETTINGS, *extra, "--threads", "1"], check=True, stdout=log, stderr=subprocess.STDOUT)


def tables(out: Path, sigma: float, seeds: list[int]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """values and runs in the tidy form of aggregate_runs.py, one cell (method td3 at this sigma)."""
    values, runs = [], []
    for s in seeds:
        run = group_dir(out, sigma) / f"seed{s}"
        info = json.loads((run / "run.json").read_text())
        ids = dict(
            experiment="sigma", method="td3", tau=info["config"]["tau"], d=info["config"]["policy_delay"], seed=s
        )
        values.append(pd.read_csv(run / "values.csv").assign(**ids))
        runs.append({**ids, "diverged": info["diverged"]})
    return pd.concat(values, ignore_index=True), pd.DataFrame(runs)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--sigmas", default="0.1,0.4", help="policy_noise values to train (td3's own is 0.2)")
    p.add_argument("--seeds", default="0-4")
    p.add_argument("--steps", type=int, default=30_000)
    p.add_argument("--jobs", type=int, default=2, help="groups trained at once (one core each)")
    p.add_argument("--policy-delay", type=int, default=2, help="d (2: TD3; 1: TD3-DP)")
    p.add_argument("--measure-every", type=int, default=10_000, help="as the verify scale")
    p.add_argument("--rollouts", type=int, default=500, help="true-value rollouts, as the verify scale")
    p.add_argument(
        "--with",
        dest="shipped",
        type=Path,
        help="tidy tables prefix (…/returns_table) whose td3 runs add sigma = 0.2 (same settings)",
    )
    a = p.parse_args()
    import valuestats

    sigmas, seeds = [float(s) for s in a.sigmas.split(",")], parse_seeds(a.seeds)
    with ThreadPoolExecutor(a.jobs) as pool:
        extra = ["--measure-every", str(a.measure_every), "--true-value-rollouts", str(a.rollouts)]
        extra += ["--policy-delay", str(a.policy_delay)]
        list(pool.map(lambda s: train(a.out, s, seeds, a.steps, extra), sigmas))
    cells = {s: tables(a.out, s, seeds) for s in sigmas}
    if a.shipped:
        v = pd.read_csv(f"{a.shipped}_values.csv")
        r = pd.read_csv(f"{a.shipped}_runs.csv")
        method = "td3" if a.policy_delay == 2 else "td3-dp" if a.policy_delay == 1 else None
        if method is None:
            sys.exit("--with: the shipped runs have d = 1 (td3-dp) and d = 2 (td3) only")
        cells[0.2] = (v[v["method"] == method], r[r["method"] == method])
    rows = []
    for sigma in sorted(cells):
        t = valuestats.smoothing_decomposition(*cells[sigma])
        rows.append({"policy_noise": sigma, **t.iloc[0].drop(["experiment", "method"]).to_dict()})
    t = pd.DataFrame(rows)
    t.to_csv(a.out / "smoothing_noise.csv", index=False)

    def ci(r, name):
        return f"{r[name]:+.2f} [{r[name + '_lo']:+.2f}, {r[name + '_hi']:+.2f}]"

    lines = [
        "| sigma | seeds | bias [95% CI] | smoothing gap | of it control cost | residual | min(Q1,Q2) − Q1 |",
        "|---:|---:|---|---|---|---|---|",
    ]
    for _, r in t.iterrows():
        lines.append(
            f"| {r['policy_noise']:g} | {int(r['n_measured'])} | {ci(r, 'bias')} | {ci(r, 'smoothing_gap')} | "
            f"{ci(r, 'smoothing_gap_ctrl')} | {ci(r, 'residual')} | {ci(r, 'cdq_min')} |"
        )
    text = (
        f"TD3 (d = {a.policy_delay}) on Reacher-v5, {a.steps} steps, final measurement (estimate − true value on"
        " identical pairs);"
        " smoothing gap = value of the policy acting with the target's noise at that sigma − true value.\n\n"
        + "\n".join(lines)
        + "\n"
    )
    (a.out / "smoothing_noise.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
