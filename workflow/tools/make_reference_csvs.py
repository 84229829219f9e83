"""Convert the published learning curves (Reacher; the authors' Hopper, Walker2d, HalfCheetah) into tidy CSVs.

One-off converter (run by hand, outputs committed): the raw data lives outside the repository
(sfujim .npy per seed, tianshou wide CSVs), while figures need one tidy format:
``source, algorithm, env, seed, step, mean_return`` (one row per seed x evaluation).

    python workflow/tools/make_reference_csvs.py [--src /work/shared/reference]
                                                    [--out workflow/resources/reference]
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import numpy as np
import pandas as pd

COLUMNS = ["source", "algorithm", "env", "seed", "step", "mean_return"]
SFUJIM_EVAL_EVERY = 5000  # README: index 0 untrained, then one evaluation every 5,000 steps
TIANSHOU_SEED = re.compile(r"^rew:seed_(\d+)_")


# The TD3 authors' folders: task as in their file names (TD3_<task>-v1_<seed>.npy).
SFUJIM_TASKS = {"reacher": "Reacher", "hopper": "Hopper", "walker2d": "Walker2d", "halfcheetah": "HalfCheetah"}


def sfujim(src: Path, task: str = "Reacher") -> pd.DataFrame:
    """TD3 authors' curves: one .npy per seed, index i is step i * 5000."""
    files = sorted(src.glob(f"TD3_{task}-v1_*.npy"))
    if not files:
        raise FileNotFoundError(f"no TD3_{task}-v1_*.npy in {src}")
    frames = []
    for f in files:
        seed = int(f.stem.rsplit("_", 1)[1])
        values = np.load(f).astype(float).ravel()
        frames.append(
            pd.DataFrame(
                {
                    "source": "sfujim",
                    "algorithm": "td3",
                    "env": f"{task}-v1",
                    "seed": seed,
                    "step": np.arange(len(values), dtype=np.int64) * SFUJIM_EVAL_EVERY,
                    "mean_return": values,
                }
            )
        )
    return pd.concat(frames, ignore_index=True)


def tianshou(csv: Path, algorithm: str) -> pd.DataFrame:
    """Tianshou benchmark CSV: env_step, rew (mean), rew:shaded, then one column per seed.

    Only the per-seed columns are kept; the mean and spread are recomputed downstream.
    """
    wide = pd.read_csv(csv)
    seed_cols = {c: int(m.group(1)) for c in wide.columns if (m := TIANSHOU_SEED.match(c))}
    if not seed_cols:
        raise ValueError(f"{csv}: no per-seed 'rew:seed_N_...' columns")
    long = (
        wide[["env_step", *seed_cols]]
        .rename(columns={"env_step": "step", **seed_cols})
        .melt(id_vars="step", var_name="seed", value_name="mean_return")
        .dropna(subset=["mean_return"])
    )
    long.insert(0, "source", "tianshou")
    long.insert(1, "algorithm", algorithm)
    long.insert(2, "env", "Reacher-v2")
    return long


def main(argv=None) -> None:
    here = Path(__file__).resolve().parents[1]
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--src", type=Path, default=Path("/work/shared/reference"))
    p.add_argument("--out", type=Path, default=here / "resources" / "reference")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    outputs = {
        f"sfujim_td3_{name}_v1.csv": sfujim(args.src / f"sfujim_td3_{name}_v1", task)
        for name, task in SFUJIM_TASKS.items()
    }
    for algo in ("td3", "ddpg", "sac"):
        csv = args.src / "tianshou_reacher_v2" / f"{algo}_test_rew_10seeds.csv"
        outputs[f"tianshou_{algo}_reacher_v2.csv"] = tianshou(csv, algo)

    for name, df in outputs.items():
        df = df[COLUMNS].astype({"seed": np.int64, "step": np.int64, "mean_return": float})
        df = df.sort_values(["seed", "step"], kind="stable")
        # float_format keeps full precision but a stable textual form across runs
        df.to_csv(args.out / name, index=False, float_format="%.10g")
        print(
            f"{args.out / name}: {len(df)} rows, {df['seed'].nunique()} seeds, "
            f"steps {df['step'].min()}..{df['step'].max()}"
        )


if __name__ == "__main__":
    main()
