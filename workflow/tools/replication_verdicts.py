"""The pre-registered replication's verdicts, by the rules fixed in docs/results/horizon/PLAN.md.

    python workflow/tools/replication_verdicts.py docs/results/horizon/tables/paired_comparisons.csv

Reads the paired comparisons (the paired_comparisons exhibit's table) and applies the plan's primary
analysis to the rows of the final evaluation (score `final`: the seeds whose runs have one, 10-19):
per ablation, TD3 − ablation paired by seed with Holm's adjustment over the three, family-wise
alpha 0.05, two-sided. H-DP: confirmed if Holm p < alpha and the mean difference > 0 (reversed if
< 0). H-TPS: confirmed if Holm p < alpha and the mean < 0 (reversed if > 0). H-CDQ: confirmed if Holm
p >= alpha and the 95% CI lies inside [-MARGIN, +MARGIN]; refuted if Holm p < alpha; else
inconclusive. Prints one line per hypothesis, with its numbers; with --final (the ablations' final
evaluation table), also each method's IQM of the final evaluation over its seeds (unpaired, the
plan's third secondary analysis; the other secondaries are rows of the paired comparisons).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from td3workflow import final_scores, studystats
from td3workflow.study_paths import seed_spec

ALPHA, MARGIN = 0.05, 0.3
# Hypothesis -> (the ablation, the sign of TD3 − ablation it predicts; 0: no effect of MARGIN or more).
HYPOTHESES = {"H-DP": ("td3-dp", +1), "H-TPS": ("td3-tps", -1), "H-CDQ": ("td3-cdq", 0)}


def verdict(row: pd.Series, sign: int) -> str:
    """The plan's verdict on one comparison's row (paired_comparisons.csv)."""
    significant = row["holm_p"] < ALPHA
    if sign == 0:
        if significant:
            return "refuted"
        inside = row["diff_lo"] >= -MARGIN and row["diff_hi"] <= MARGIN
        return "confirmed" if inside else "inconclusive"
    if not significant:
        return "not confirmed"
    return "confirmed" if row["diff"] * sign > 0 else "reversed"


def verdicts(table: pd.DataFrame) -> list[dict]:
    """Per hypothesis: its verdict and the primary analysis's numbers (score `final`)."""
    primary = table[(table["score"] == "final") & (table["seed_set"] == "final")].set_index("method_b")
    missing = [m for m, _ in HYPOTHESES.values() if m not in primary.index]
    if missing:
        raise ValueError(
            f"no final-evaluation comparison of td3 with {', '.join(missing)}: the plan's runs are not all in"
        )
    out = []
    for name, (method, sign) in HYPOTHESES.items():
        row = primary.loc[method]
        out.append({"hypothesis": name, "ablation": method, "verdict": verdict(row, sign)} | row.to_dict())
    return out


def final_iqm(final: pd.DataFrame) -> list[dict]:
    """Per method (in the table's order): the IQM over seeds of each seed's final score of its final
    evaluation (final_scores.FINAL_EVALUATION: its mean return), with its 95% bootstrap CI
    (studystats.iqm_ci), and the seeds it covers."""
    out = []
    for method, rows in final.groupby("method", sort=False):
        per_seed = final_scores.final_score(rows, final_scores.FINAL_EVALUATION)
        iqm = studystats.iqm_ci(per_seed.to_numpy())
        seeds = seed_spec(list(per_seed.index))
        out.append({"method": method, "iqm": iqm.point, "iqm_lo": iqm.low, "iqm_hi": iqm.high, "seeds": seeds})
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("table", type=Path, help="paired_comparisons.csv")
    p.add_argument("--final", type=Path, help="ablations_final.csv: also each method's IQM of the final evaluation")
    a = p.parse_args(argv)
    try:
        rows = verdicts(pd.read_csv(a.table))
    except (OSError, ValueError, KeyError) as e:
        print(f"error: {a.table}: {e}", file=sys.stderr)
        return 2
    try:
        iqms = final_iqm(pd.read_csv(a.final)) if a.final else []
    except (OSError, ValueError, KeyError) as e:
        print(f"error: --final {a.final}: {e}", file=sys.stderr)
        return 2
    for r in rows:
        print(
            f"{r['hypothesis']} (TD3 − {r['ablation']}, seeds {r['seeds']}): {r['verdict']} — paired difference"
            f" {r['diff']:+.3f} [{r['diff_lo']:+.3f}, {r['diff_hi']:+.3f}], TD3 ahead on {r['won']}/{r['n']},"
            f" Wilcoxon p {r['wilcoxon_p']:.4f}, Holm p {r['holm_p']:.4f}"
        )
    for r in iqms:
        interval = f"{r['iqm']:.2f} [{r['iqm_lo']:.2f}, {r['iqm_hi']:.2f}]"
        print(f"IQM of the final evaluation, {r['method']} (seeds {r['seeds']}): {interval}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
