"""Probability of improvement against training steps: does TD3 pull away from its ablations, and from when?

At every evaluation step that all seeds reached, each seed's running final score is the mean of its
last 10 evaluations up to that step (the study's final score, had training stopped there); PoI(TD3 >
ablation) over all seed pairs with its 95% bootstrap CI (comparison_tables.poi_over_steps). The table
lists every step; its Markdown gives, per ablation, the final PoI and the step from which the CI
stays clear of 0.5 to the end (comparison_tables.resolved_from).
"""

import pandas as pd

import comparison_tables
import joblog
import plotting

K = 10  # evaluations in a final score (Table 3's, studystats.last_k_mean)


def make_outputs(ev: pd.DataFrame, png: str, pdf: str, csv: str, md: str) -> pd.DataFrame:
    poi = comparison_tables.poi_over_steps(ev[["method", "seed", "step", "mean_return"]], "td3", k=K)
    poi.to_csv(csv, index=False)
    summary = comparison_tables.resolved_from(poi)
    short = lambda m: plotting.METHOD_SHORT.get(m, m)  # noqa: E731
    show = summary.assign(
        method_a=summary["method_a"].map(short),
        method_b=summary["method_b"].map(short),
        resolved_from=summary["resolved_from"].map(lambda s: "" if pd.isna(s) else f"{int(s):,}"),
    ).rename(
        columns={
            "method_a": "A",
            "method_b": "B",
            "final_step": "last step",
            "poi": "PoI(A > B)",
            "lo": "CI lo",
            "hi": "CI hi",
            "resolved_from": "CI clear of 0.5 from step",
            "direction": "A is",
        }
    )
    comparison_tables.to_markdown(show, md)

    fig, ax = plotting.plt.subplots(figsize=(6.6, 4.0), constrained_layout=True)
    for method, t in poi.groupby("method_b", sort=False):
        color = plotting.METHOD_COLORS.get(method)
        label = f"TD3 > {plotting.METHOD_SHORT.get(method, method)}"
        ax.plot(t["step"], t["poi"], color=color, lw=1.6, label=label)
        ax.fill_between(t["step"], t["lo"], t["hi"], color=color, alpha=0.15, lw=0)
    ax.axhline(0.5, color="grey", ls=":", lw=1)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlim(left=0)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("probability of improvement (95% CI)")
    ax.set_title(f"P(TD3 above each ablation) as training goes\nrunning final score: last {K} evaluations")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    plotting.save(fig, png, pdf)
    return poi


if __name__ == "__main__":
    joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
    o = snakemake.output  # noqa: F821
    ev = pd.read_csv(snakemake.input.evaluations)  # noqa: F821
    make_outputs(ev, o.png, o.pdf, o.csv, o.md)
