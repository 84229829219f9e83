"""Figure 3: value estimate vs true value over training, TD3 (clipped double Q) and OurDDPG.

Panels: one per method with its estimates over value_states replay pairs and its true value
(Monte Carlo, gamma = 0.99, horizon true_value_horizon; the truncation at the episode's time limit of the same
rollouts thin and dotted), then the bias estimate - true value on the identical pairs
(estimate_*_paired vs true_value) of every method. Mean over seeds, 95% bootstrap band.
"""

import pandas as pd

from td3workflow import plotting, valuestats
from td3workflow import valueplots as vp

# Which estimates a method shows: (kind, label, line style); single critics have Q1 only.
TWIN = [("estimate_min", "estimate: min(Q1, Q2) (CDQ target)", "-"), ("estimate_q1", "estimate: Q1 alone", "--")]
SINGLE = [("estimate_q1", "estimate: Q (single critic)", "-")]
# The bias panel's true value: the discounted Monte Carlo return (valuestats.TRUE), not the one cut
# at the episode's time limit.
BIAS_TITLE = "bias on identical pairs:\nestimate − true value (discounted MC return)"


def twin_critics(runs: pd.DataFrame) -> dict:
    """{method: whether its runs trained twin critics}, from each run's recorded config."""
    return valuestats.run_flags(runs, valuestats.CDQ_COLUMN)


def make_figure(values: pd.DataFrame, runs: pd.DataFrame, png: str, pdf: str | None = None):
    methods = list(dict.fromkeys(values["method"])) or list(dict.fromkeys(runs["method"]))
    twin = twin_critics(runs)
    names = [plotting.METHOD_SHORT.get(m, m) for m in methods]
    fig, axes = vp.axes_row(len(methods) + 1, names + [BIAS_TITLE])
    n_div, per_panel = 0, []
    for ax, method in zip(axes, methods):
        v, r = values[values["method"] == method], runs[runs["method"] == method]
        seen = []
        for kind, label, ls in TWIN if twin[method] else SINGLE:
            # Q1 alone often lies on min(Q1, Q2): darker, dashed, hollow dots, drawn on top.
            second = ls != "-"
            color = vp.ESTIMATE_Q1_COLOR if second else vp.ESTIMATE_COLOR
            b = vp.kind_band(ax, v, kind, label, color, ls=ls, fill=not second, on_top=second)
            seen.append(b["mean"] if b is not None else [])
        b = vp.kind_band(ax, v, "true_value", "true value (discounted MC return)", vp.TRUE_COLOR)
        seen.append(b["mean"] if b is not None else [])
        vp.kind_band(
            ax,
            v,
            "true_value_episode",
            "true value cut at the episode's time limit",
            vp.TRUE_COLOR,
            ls=":",
            lw=1.0,
            fill=False,
        )
        n_div += vp.mark_divergence(ax, v, r, "estimate_q1", vp.ESTIMATE_COLOR)
        ax.set_ylabel("average value (discounted return)")
        per_panel.append((ax, seen))
    ax = axes[-1]
    for method in methods:
        v = values[values["method"] == method]
        color = plotting.METHOD_COLORS.get(method)
        short = plotting.METHOD_SHORT.get(method, method)
        if twin[method]:
            vp.bias_band(ax, v, f"{short}: min(Q1, Q2)", color)
            q1 = {"estimate": "estimate_q1_paired", "ls": "--", "fill": False, "on_top": True}
            vp.bias_band(ax, v, f"{short}: Q1 alone", color, **q1)
        else:
            vp.bias_band(ax, v, f"{short}: Q", color)
    ax.axhline(0, color="black", lw=0.8)
    ax.set_ylabel("estimate − true value")
    # The method panels share one y range (linear unless a run diverged).
    allv = [s for _, seen in per_panel for s in seen]
    for a, _ in per_panel:
        vp.maybe_symlog(a, allv)
    if len(per_panel) > 1:
        lims = [a.get_ylim() for a, _ in per_panel]
        for a, _ in per_panel:
            a.set_ylim(min(lo for lo, _ in lims), max(hi for _, hi in lims))
    lines = [ln.get_ydata() for ln in ax.get_lines()]
    vp.maybe_symlog(ax, lines)
    for a in axes:
        handles, labels = a.get_legend_handles_labels()
        if n_div and a is not ax:
            handles.append(vp.divergence_legend_handle(n_div))
        if handles:
            vp.below(a, handles, fontsize=6.5)
    vp.steps_xlim(axes, runs)
    vp.save(fig, png, pdf)


if __name__ == "__main__":
    vp.figure_job(snakemake, make_figure)  # noqa: F821 (snakemake script)
