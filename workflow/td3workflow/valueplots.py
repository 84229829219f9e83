"""Plot helpers of the value-estimate figures (Figs 3-5 and the d x tau grid).

Style as in plotting.py: mean over seeds with a 95% bootstrap band of that mean
(studystats.mean_ci_band via valuestats.band; BAND says so in every legend). A diverged run gets a
marker on the top edge of the panel at its divergence step (its value there is not a number to
draw) and, when values span orders of magnitude, the y axis becomes symlog. Legends sit below the
panels, where they cover no curve.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

# isort: off
from . import plotting  # sets the Agg backend before pyplot is imported
import matplotlib.pyplot as plt
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter, SymmetricalLogLocator
# isort: on

from . import joblog, valuestats

# Target update rates, slow to fast (light to dark would hide tau = 1; use distinct hues).
TAU_COLORS = {1.0: "#d62728", 0.1: "#ff7f0e", 0.01: "#2ca02c", 0.005: "#1f77b4", 0.001: "#9467bd"}
TRUE_COLOR = "#1f77b4"  # blue true value, red estimate: as in the study's Figure 3
ESTIMATE_COLOR = "#d62728"
ESTIMATE_Q1_COLOR = "#7f0000"  # Q1 alone beside min(Q1, Q2): a darker red, drawn on top
# A symlog axis is used when finite values exceed this many times the typical magnitude.
SYMLOG_RATIO = 30.0
# What every band of these figures is (plotting.BAND: the same for the learning curves).
BAND = plotting.BAND


def tau_color(tau: float):
    return TAU_COLORS.get(float(tau))


def tau_label(tau: float) -> str:
    return f"τ = {float(tau):g}"


def draw_band(ax, b: pd.DataFrame, label: str, color, ls="-", lw=1.6, alpha=0.18, fill=True, on_top=False):
    """A mean_ci_band frame as line (+ band); label gets the largest number of seeds it averages.
    on_top: drawn above the other lines, with hollow dots (a second estimate that may lie on the first)."""
    if b is None or b.empty:
        return
    n = int(b["n_seeds"].max())
    # Small dots: a curve of one measurement (e.g. a run that diverged early) stays visible.
    dots = {"marker": "o", "ms": 2.5} | ({"mfc": "white", "ms": 3.5, "zorder": 3} if on_top else {})
    ax.plot(b["step"], b["mean"], color=color, ls=ls, lw=lw, label=f"{label} (n={n} seeds)", **dots)
    if fill:
        ax.fill_between(b["step"], b["mean_lo"], b["mean_hi"], color=color, alpha=alpha, lw=0)


def kind_band(ax, values: pd.DataFrame, kind: str, label: str, color, **kw):
    c = valuestats.curves(values, kind)
    if c.empty:
        return None
    b = valuestats.band(values, kind)
    draw_band(ax, b, label, color, **kw)
    return b


def bias_band(ax, values: pd.DataFrame, label: str, color, estimate=valuestats.ESTIMATE, **kw):
    c = valuestats.bias_curves(values, estimate)
    if c.empty:
        return None
    from . import studystats

    b = studystats.mean_ci_band(c)
    draw_band(ax, b, label, color, **kw)
    return b


def mark_divergence(ax, values: pd.DataFrame, runs: pd.DataFrame, kind: str, color) -> int:
    """A marker on the panel's top edge at each diverged run's divergence step; returns their count.

    At its divergence a run's |Q| is past the bound or non-finite, and it measures nothing from there:
    no value to draw, so the marker says when, not how much (its curve ends at its last measurement).
    """
    from matplotlib.transforms import blended_transform_factory

    div = valuestats.divergence(runs)
    div = div[div["diverged"]]
    edge = blended_transform_factory(ax.transData, ax.transAxes)  # x in steps, y in the panel's height
    last = values["step"].max() if len(values) else 0
    for _, r in div.iterrows():
        x = r["diverged_step"] if np.isfinite(r["diverged_step"]) else last
        ax.plot([x], [0.97], marker="v", ms=8, color=color, mec="black", mew=0.8, ls="none", zorder=5, transform=edge)
    return int(len(div))


def divergence_legend_handle(n: int):
    return Line2D(
        [],
        [],
        marker="v",
        ms=8,
        color="grey",
        mec="black",
        mew=0.8,
        ls="none",
        label=f"a run diverged here (|Q| > bound or non-finite; {n} in all)",
    )


class _OutsideLinear(SymmetricalLogLocator):
    """A symlog axis's ticks at 0 and at the powers of ten outside its linear part: inside it, ±1
    would sit on top of 0."""

    def __init__(self, linthresh: float):
        super().__init__(base=10, linthresh=linthresh, subs=[1.0])
        self.threshold = linthresh

    def tick_values(self, vmin, vmax):
        ticks = super().tick_values(vmin, vmax)
        return [t for t in ticks if t == 0 or abs(t) >= self.threshold]


def maybe_symlog(ax, arrays, force: bool = False) -> bool:
    """Symlog y axis when values span orders of magnitude (e.g. a diverging run), or if forced.

    Linear within +-(median |value|, at least 1), logarithmic beyond; the y label says so. Call
    after set_ylabel.
    """
    vals = np.concatenate([np.asarray(a, dtype=float).ravel() for a in arrays] or [np.zeros(0)])
    vals = np.abs(vals[np.isfinite(vals)])
    if vals.size == 0:
        return False
    typical = max(float(np.median(vals)), 1.0)
    if force or vals.max() > SYMLOG_RATIO * typical:
        ax.set_yscale("symlog", linthresh=typical)
        ax.yaxis.set_major_locator(_OutsideLinear(typical))
        ax.set_ylabel(f"{ax.get_ylabel()}\n(symlog axis: linear within ±{typical:.3g})")
        return True
    return False


def axes_row(n: int, titles, width=4.6, height=5.4):
    fig, axes = plt.subplots(1, n, figsize=(width * n, height), constrained_layout=True, squeeze=False)
    axes = axes[0]
    for ax, t in zip(axes, titles):
        ax.set_title(t, fontsize=10)
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
    return fig, axes


def steps_xlim(axes, runs: pd.DataFrame):
    """x from 0 to the longest planned run, so short or stopped runs are seen as such."""
    if "steps" in runs and len(runs):
        longest = float(runs["steps"].max())
        for ax in axes:
            ax.set_xlim(0, longest * 1.02)
            if longest >= 100_000:  # six-digit step labels run into each other on a panel this narrow
                ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1000:g}k" if x else "0"))


def save(fig, png: str, pdf: str | None = None):
    plotting.save(fig, png, pdf)


def figure_job(snakemake, make_figure):
    """A value figure's Snakemake job: its values and runs tables -> make_figure -> png, pdf."""
    joblog.to_log(snakemake)
    make_figure(
        pd.read_csv(snakemake.input.values),
        pd.read_csv(snakemake.input.runs),
        snakemake.output.png,
        snakemake.output.pdf,
    )


def ci_errorbar(ax, x, t: pd.DataFrame, name: str, **style):
    """Column `name` of a table with _lo/_hi CIs at x, with its CI as error bars (none where not finite)."""
    v, lo, hi = (t[c].to_numpy(float) for c in (name, f"{name}_lo", f"{name}_hi"))
    err = np.where(np.isfinite(lo), [v - lo, hi - v], 0.0)
    return ax.errorbar(x, v, yerr=err, **style)


def decomposition_panel(ax, xlabel: str | None = None):
    """The finish of a value-decomposition panel: the zero line, labels, title and legend."""
    ax.axhline(0, color="black", lw=0.8)
    if xlabel:
        ax.set_xlabel(xlabel)
    ax.set_ylabel("value difference")
    ax.set_title("What target smoothing's noise explains")
    ax.legend(fontsize=7, loc="best")


def finish_value_pair(fig, ax, bx, seen, runs, png, pdf, n_div: int, divergence_in_both: bool) -> None:
    """Finish Figures 4-5's two panels (a: estimates, b: bias) and save: labels, zero line, symlog
    where values blow up, legends (with the divergence marker's entry where a run diverged)."""
    ax.set_ylabel("average value (discounted return)")
    bx.axhline(0, color="black", lw=0.8)
    bx.set_ylabel("estimate − true value")
    maybe_symlog(ax, seen)
    maybe_symlog(bx, [ln.get_ydata() for ln in bx.get_lines()])
    for a in (ax, bx):
        handles, _ = a.get_legend_handles_labels()
        if n_div and (divergence_in_both or a is ax):
            handles.append(divergence_legend_handle(n_div))
        if handles:
            below(a, handles)
    steps_xlim((ax, bx), runs)
    save(fig, png, pdf)


def below(ax, handles, fontsize=7):
    """The panel's legend under it (where it covers no curve), titled with what the bands are."""
    ax.legend(
        handles=handles,
        fontsize=fontsize,
        title=BAND,
        title_fontsize=fontsize,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.2),
        ncol=1,
    )


def per_tau(values: pd.DataFrame, runs: pd.DataFrame, policy: str):
    """Figures 4-5's two panels for a `policy` ('fixed', 'learned'), and each tau's (tau, values,
    runs), fastest tau first."""
    taus = sorted(set(runs["tau"]) | set(values["tau"]), reverse=True)
    titles = [f"average value estimate, {policy} policy", "bias on identical pairs: estimate − true value"]
    fig, axes = axes_row(2, titles)
    return fig, axes, [(tau, values[values["tau"] == tau], runs[runs["tau"] == tau]) for tau in taus]
