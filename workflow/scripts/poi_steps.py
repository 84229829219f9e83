"""TD3 against each ablation as training goes: from when does a component's effect show, if it does?

At every evaluation step that all seeds reached, each seed's running final score is the mean of its
last 10 evaluations up to that step (the study's final score, had training stopped there; it lags
the policy by about half its window). Per ablation (comparison_tables.poi_over_steps): the paired
difference TD3 − ablation over the seeds that pair, with its 95% bootstrap CI, and the paired PoI;
beside them the unpaired PoI (rliable's), labelled. The table lists every step; its Markdown gives,
per ablation, the last step's numbers and the step from which each CI stays clear of its null
(0 for the difference, 0.5 for a PoI) to the end (comparison_tables.resolved_from).
"""

import textwrap

import pandas as pd

from td3workflow import comparison_tables, final_scores, joblog, plotting, table_text

K = final_scores.K  # evaluations in a final score (final_scores.LAST_K: Table 3's)


def _from(summary: pd.DataFrame) -> list[str]:
    return ["" if pd.isna(s) else f"{int(s):,} ({d})" for s, d in zip(summary["resolved_from"], summary["direction"])]


def summary_table(poi: pd.DataFrame) -> pd.DataFrame:
    paired = comparison_tables.resolved_from(poi, "diff", null=0.0)
    unpaired = comparison_tables.resolved_from(poi)
    last = poi[poi["step"] == poi.groupby("method_b")["step"].transform("max")].set_index("method_b")
    last = last.loc[paired["method_b"]]
    return pd.DataFrame(
        {
            "TD3 against": paired["method_b"].map(lambda m: plotting.METHOD_SHORT.get(m, m)),
            "last step": paired["final_step"],
            "paired seeds": last["n"].to_numpy(),
            "TD3 − B, paired [95% CI]": [
                f"{d:+.2f} [{lo:+.2f}, {hi:+.2f}]" for d, lo, hi in zip(last["diff"], last["diff_lo"], last["diff_hi"])
            ],
            "paired CI clear of 0 from step": _from(paired),
            "unpaired PoI [95% CI]": [
                f"{p:.2f} [{lo:.2f}, {hi:.2f}]" for p, lo, hi in zip(last["poi"], last["poi_lo"], last["poi_hi"])
            ],
            "unpaired CI clear of 0.5 from step": _from(unpaired),
        }
    )


def make_outputs(ev: pd.DataFrame, runs: pd.DataFrame, png: str, pdf: str, csv: str, md: str) -> pd.DataFrame:
    poi = comparison_tables.poi_over_steps(ev[["method", "seed", "step", "mean_return"]], "td3", k=K, runs=runs)
    poi.to_csv(csv, index=False)
    table_text.to_markdown(summary_table(poi), md)

    methods = list(dict.fromkeys(poi["method_b"]))
    # At least two panels' width: the title and the legend below need it with one ablation in.
    width = 3.3 * max(2, len(methods))
    fig, axes = plotting.plt.subplots(
        2, len(methods), figsize=(width, 5.6), constrained_layout=True, sharex=True, squeeze=False
    )
    steps = sorted(poi["step"].unique())
    every = int(min(b - a for a, b in zip(steps, steps[1:]))) if len(steps) > 1 else 0
    for j, method in enumerate(methods):
        t = poi[poi["method_b"] == method]
        color, short = plotting.METHOD_COLORS.get(method), plotting.METHOD_SHORT.get(method, method)
        top, bottom = axes[0, j], axes[1, j]
        top.plot(t["step"], t["diff"], color=color, lw=1.6)
        top.fill_between(t["step"], t["diff_lo"], t["diff_hi"], color=color, alpha=0.2, lw=0)
        top.axhline(0.0, color="grey", ls=":", lw=1)
        top.set_title(f"TD3 − {short} ({int(t['n'].max())} pairs)")
        bottom.plot(t["step"], t["paired_poi"], color=color, lw=1.6)
        bottom.fill_between(t["step"], t["paired_poi_lo"], t["paired_poi_hi"], color=color, alpha=0.2, lw=0)
        bottom.plot(t["step"], t["poi"], color="black", lw=1.1, ls="--")
        for bound in ("poi_lo", "poi_hi"):
            bottom.plot(t["step"], t[bound], color="black", lw=0.6, ls=":")
        bottom.axhline(0.5, color="grey", ls=":", lw=1)
        bottom.set_ylim(-0.02, 1.02)
        bottom.set_xlabel("environment steps")
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
            ax.set_xlim(left=0)
    # One legend below the panels: inside, it would cover a curve.
    handles = [
        plotting.plt.Line2D([], [], color="grey", lw=1.6, label="paired by seed (band: 95% bootstrap CI)"),
        plotting.plt.Line2D([], [], color="black", lw=1.1, ls="--", label="unpaired PoI, rliable (dotted: 95% CI)"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=8)
    axes[0, 0].set_ylabel("paired difference in final score\n(95% bootstrap CI)")
    axes[1, 0].set_ylabel("P(TD3 > ablation)")
    window = f"the mean of the last {K} evaluations up to the step"
    if every:
        window += f" ({K * every:,} steps: it lags the policy by about {K * every // 2:,})"
    # Wrapped to the figure's width (about 14 characters an inch at this size).
    title = textwrap.fill(f"running final score: {window}", int(14 * width))
    fig.suptitle(f"TD3 against each ablation as training goes\n{title}", fontsize=9)
    plotting.save(fig, png, pdf)
    return poi


if __name__ == "__main__":
    joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
    o = snakemake.output  # noqa: F821
    make_outputs(pd.read_csv(snakemake.input.evaluations), pd.read_csv(snakemake.input.runs), o.png, o.pdf, o.csv, o.md)  # noqa: F821
