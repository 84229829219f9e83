"""Table 3: per method, the TD3 paper's max average return and the mean of the last 10 evaluations.

Max average return (TD3 paper): mean over seeds at each evaluation, the best evaluation, and the
std across seeds at that evaluation. With params.extended, also the IQM of per-seed final
scores (mean of each seed's last 10 evaluations) with a 95% bootstrap CI (unpaired: rliable's),
the final evaluation's mean where the runs have one, and TD3 − method paired by seed on the last 10
evaluations with its CI, the seeds TD3 wins and the Holm-adjusted Wilcoxon p
(comparison_tables.paired_comparisons, as the paired_comparisons exhibit reports it).
"""

import pandas as pd

from td3workflow import comparison_tables, final_scores, joblog, study_paths, table_text
from td3workflow.references import STUDY_TABLE3  # the report's Table 3


def pm(mean, std):
    return f"{mean:.2f} ± {std:.2f}"


def _paired_columns(t: pd.DataFrame, ev, runs, final) -> pd.DataFrame:
    """Per method: its final evaluation (final_scores.FINAL_EVALUATION: mean, std over seeds, seeds) and
    TD3 − method paired by seed on the last 10 evaluations; and every paired comparison (both scores)."""
    for m in t["method"]:
        scores = comparison_tables.seed_scores(ev, final, m, k=final_scores.K)["final"]
        t.loc[t["method"] == m, ["final_eval_mean", "final_eval_std", "final_eval_n"]] = (
            [scores.mean(), scores.std(ddof=0), len(scores)] if len(scores) else [float("nan"), float("nan"), 0]
        )
    t["final_eval_n"] = t["final_eval_n"].astype(int)
    every = comparison_tables.paired_comparisons(ev, runs, final, "td3", k=final_scores.K)
    pc = every[(every["score"] == "last10") & (every["seed_set"] == "all pairs")].set_index("method_b")
    names = {"diff": "last10_diff", "diff_lo": "last10_diff_lo", "diff_hi": "last10_diff_hi", "won": "last10_won"}
    names |= {"n": "last10_n", "holm_p": "last10_holm_p"}
    return t.join(pc[list(names)].rename(columns=names), on="method"), every


def table3(
    ev: pd.DataFrame, extended: bool, study: bool = True, runs=None, final=None, plan=None
) -> tuple[pd.DataFrame, pd.DataFrame, str]:
    """(numeric table for CSV, display table for Markdown, the note above it); study: beside the study's
    Reacher numbers. extended needs the runs (to pair seeds) and the final evaluations; plan: the scale's
    pre-registered family (comparison_tables.plan_note). Every score column names its score: the mean
    of each seed's last 10 evaluations (last10) or the final evaluation (final_eval)."""
    t = comparison_tables.returns_table(ev[["method", "seed", "step", "mean_return"]], k=final_scores.K)
    t["study_reacher_v2"] = t["method"].map(STUDY_TABLE3) if study else float("nan")
    cols = ["method", "max_avg", "max_avg_std", "max_avg_step", "last10_mean", "last10_std"]
    note = ""
    if extended:
        t, pairs = _paired_columns(t, ev, runs, final)
        note = comparison_tables.plan_note(pairs, plan)
        cols += ["iqm_last10", "iqm_last10_lo", "iqm_last10_hi", "final_eval_mean", "final_eval_std", "final_eval_n"]
        cols += ["last10_diff", "last10_diff_lo", "last10_diff_hi", "last10_won", "last10_n", "last10_holm_p"]
    cols += ["n_seeds", "study_reacher_v2"]
    t = t[cols]
    show = pd.DataFrame(
        {
            "method": t["method"],
            "max average return ± std": [pm(m, s) for m, s in zip(t["max_avg"], t["max_avg_std"])],
            "at step": t["max_avg_step"],
            "last 10 evaluations ± std": [pm(m, s) for m, s in zip(t["last10_mean"], t["last10_std"])],
        }
    )
    if extended:
        iqm = zip(t["iqm_last10"], t["iqm_last10_lo"], t["iqm_last10_hi"])
        show["IQM of the last 10 evaluations [95% CI], unpaired"] = [
            f"{q:.2f} [{lo:.2f}, {hi:.2f}]" for q, lo, hi in iqm
        ]
        if t["final_eval_n"].any():  # where the runs have a final evaluation (td3core.final_eval)
            show["final evaluation ± std (seeds)"] = [
                f"{m:.2f} ± {sd:.2f} ({n})" if n else ""
                for m, sd, n in zip(*(t[c] for c in ("final_eval_mean", "final_eval_std", "final_eval_n")))
            ]
        show["TD3 − method, last 10 evaluations, paired [95% CI]"] = [
            "" if pd.isna(d) else f"{d:+.2f} [{lo:+.2f}, {hi:+.2f}]"
            for d, lo, hi in zip(t["last10_diff"], t["last10_diff_lo"], t["last10_diff_hi"])
        ]
        show["TD3 ahead (last 10)"] = [
            "" if pd.isna(n) else f"{int(w)}/{int(n)}" for w, n in zip(t["last10_won"], t["last10_n"])
        ]
        show["Holm p (last 10)"] = ["" if pd.isna(p) else f"{p:.3f}" for p in t["last10_holm_p"]]
    show["seeds"] = t["n_seeds"]
    show["study (Reacher-v2)"] = t["study_reacher_v2"].map(lambda v: "" if pd.isna(v) else f"{v:.1f}")
    return t, show, note


if __name__ == "__main__":
    joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
    i = snakemake.input  # noqa: F821
    ev = pd.read_csv(i.evaluations)
    on_reacher = study_paths.task_of_path(snakemake.output.csv).startswith("Reacher-")  # noqa: F821
    extra = {"runs": pd.read_csv(i.runs), "final": pd.read_csv(i.final)} if snakemake.params.extended else {}  # noqa: F821
    plan = snakemake.params.get("plan")  # noqa: F821 (table3_extended's setting)
    numeric, show, note = table3(ev, snakemake.params.extended, study=on_reacher, plan=plan, **extra)  # noqa: F821
    numeric.to_csv(snakemake.output.csv, index=False)  # noqa: F821
    table_text.to_markdown(show, snakemake.output.md, note=note)  # noqa: F821
