"""Table 3: per method, the TD3 paper's max average return and the mean of the last 10 evaluations.

Max average return (TD3 paper): mean over seeds at each evaluation, the best evaluation, and the
std across seeds at that evaluation. With params.extended, also the IQM of per-seed final
scores (mean of each seed's last 10 evaluations) with a 95% bootstrap CI (issue 7).
"""

import pandas as pd

import comparison_tables
import joblog
import study_grid

# The study's own Table 3 (Reacher-v2, 10 seeds x 0.5M steps), for comparison; OurDDPG absent.
STUDY_TABLE3 = {"td3": -6.4, "td3-cdq": -9.1, "td3-dp": -9.0, "td3-tps": -9.1, "ddpg": -7.0}


def pm(mean, std):
    return f"{mean:.2f} ± {std:.2f}"


def table3(ev: pd.DataFrame, extended: bool, study: bool = True) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(numeric table for CSV, display table for Markdown); study: beside the study's Reacher numbers."""
    t = comparison_tables.returns_table(ev[["method", "seed", "step", "mean_return"]], k=10)
    t["study_reacher_v2"] = t["method"].map(STUDY_TABLE3) if study else float("nan")
    cols = ["method", "max_avg", "max_avg_std", "max_avg_step", "last10_mean", "last10_std"]
    if extended:
        cols += ["iqm_final", "iqm_lo", "iqm_hi"]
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
        show["IQM of final [95% CI]"] = [
            f"{q:.2f} [{lo:.2f}, {hi:.2f}]" for q, lo, hi in zip(t["iqm_final"], t["iqm_lo"], t["iqm_hi"])
        ]
    show["seeds"] = t["n_seeds"]
    show["study (Reacher-v2)"] = t["study_reacher_v2"].map(lambda v: "" if pd.isna(v) else f"{v:.1f}")
    return t, show


if __name__ == "__main__":
    joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
    ev = pd.read_csv(snakemake.input.evaluations)  # noqa: F821
    on_reacher = study_grid.task_of_path(snakemake.output.csv).startswith("Reacher-")  # noqa: F821
    numeric, show = table3(ev, snakemake.params.extended, study=on_reacher)  # noqa: F821
    numeric.to_csv(snakemake.output.csv, index=False)  # noqa: F821
    comparison_tables.to_markdown(show, snakemake.output.md)  # noqa: F821
