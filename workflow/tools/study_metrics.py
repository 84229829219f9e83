"""The study's own readings of its Table 3 metric beside the project's, per method, from a scale's tables.

    python workflow/tools/study_metrics.py docs/results/paper/tables [--experiment returns_table]

The report's Table 3 gives an "average return over 10 trials of 0.5 million time steps" and its text
calls TD3's number the "max average return": the two readings, computed over the seeds the tables
hold, are (a) max average return: the maximum over evaluation steps of the across-seed mean curve,
and (b) the mean over every evaluation of every seed. Beside them, the project's scores: the mean
of each seed's last 10 evaluations, and the 100-episode final evaluation on the shared targets;
and the TD3 authors' published Reacher curve (workflow/resources/reference) at the last step.
Descriptive only (docs/results/paper/PLAN.md, secondary analysis 1): no intervals, no tests.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from td3workflow import studystats
from td3workflow.final_scores import FINAL_EVALUATION, LAST_K, final_score

REFERENCE = Path(__file__).resolve().parents[1] / "resources" / "reference" / "sfujim_td3_reacher_v1.csv"


def readings(evaluations: pd.DataFrame, finals: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per method: seeds, max average return (and its step), mean over all evaluations, mean of
    the last 10 evaluations, final evaluation (the mean over seeds of each seed's 100-episode mean):
    the library's readings (studystats.max_average_return, final_scores.final_score)."""
    rows = []
    for method, ev in evaluations.groupby("method", sort=False):
        best = studystats.max_average_return(ev)
        row = {
            "method": method,
            "seeds": ev["seed"].nunique(),
            "max_average_return": best.mean,
            "at_step": best.step,
            "mean_over_all_evaluations": ev["mean_return"].mean(),
            "last10_mean": final_score(ev, LAST_K).mean(),
            "final_evaluation": float("nan"),
        }
        if finals is not None and len(finals):
            f = finals[finals["method"] == method]
            if len(f):
                row["final_evaluation"] = final_score(f, FINAL_EVALUATION).mean()
        rows.append(row)
    return pd.DataFrame(rows)


def authors_at(step: int, reference: Path = REFERENCE) -> float:
    """The TD3 authors' Reacher curve at `step`: its mean over their seeds."""
    ref = pd.read_csv(reference)
    return float(ref[ref["step"] == step]["mean_return"].mean())


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("tables", type=Path, help="a scale's tidy tables, e.g. docs/results/paper/tables")
    p.add_argument("--experiment", default="returns_table", help="whose tables (default returns_table: Table 3)")
    args = p.parse_args(argv)
    ev_path = args.tables / f"{args.experiment}_evaluations.csv"
    if not ev_path.is_file():
        print(f"error: {ev_path}: no such table", file=sys.stderr)
        return 2
    final_path = args.tables / f"{args.experiment}_final.csv"
    finals = pd.read_csv(final_path) if final_path.is_file() else None
    evaluations = pd.read_csv(ev_path)
    table = readings(evaluations, finals)
    last_step = int(evaluations["step"].max())
    print(table.to_string(index=False, float_format=lambda x: f"{x:.2f}"))
    print(f"TD3 authors' Reacher-v1 curve at step {last_step:,}: {authors_at(last_step):.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
