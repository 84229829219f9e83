"""TD3's value error against target smoothing's noise sigma (experiment smoothing_noise).

The smoothed Bellman target's fixed point is the value of the policy acting with the target's
clipped noise. If target smoothing explains TD3's underestimation on Reacher, the bias follows that
noisy policy's value gap (smoothing_gap) as sigma grows, its control-cost part about as
E|clip(eps)|^2 x sum of gamma^t. Per sigma (the experiment's grid axis policy_noise) and method, each
seed's final measurement: valuestats.smoothing_decomposition, means over seeds with 95% bootstrap CIs.
"""

import numpy as np
import pandas as pd

# isort: off
from td3workflow import joblog, plotting
import matplotlib.pyplot as plt
# isort: on

from td3workflow import table_text, valueplots, valuestats

AXIS = "policy_noise"  # the experiment's grid field (config.yaml experiments.smoothing_noise.grid)
XLABEL = "target smoothing noise σ (policy_noise)"
COLUMNS = [AXIS, "method", "tau", "d", "step", "estimate", "true_value", "true_value_smoothed"]
for _name in valuestats.DECOMPOSITION:
    COLUMNS += [_name, f"{_name}_lo", f"{_name}_hi"]
COLUMNS += ["n_seeds", "n_measured", "n_diverged"]
# (column, marker, legend) of the figure's right panel.
SERIES = [
    ("bias", "o", "bias: estimate − true value"),
    ("smoothing_gap", "v", "smoothing gap: noisy-policy value − true value"),
    ("smoothing_gap_ctrl", "^", "of it control cost (−‖a‖²)"),
    ("residual", "D", "residual: estimate − noisy-policy value"),
]


def table(values: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """One row per (sigma, method): the decomposition at each seed's final measurement."""
    rows = []
    for sigma in sorted(runs[AXIS].unique()):
        t = valuestats.smoothing_decomposition(values[values[AXIS] == sigma], runs[runs[AXIS] == sigma])
        rows += [{AXIS: sigma, **r.to_dict()} for _, r in t.iterrows()]
    return pd.DataFrame(rows, columns=COLUMNS)


def readings(t: pd.DataFrame) -> list[str]:
    """Per method, how bias and smoothing gap move between the smallest and the largest sigma."""
    out = []
    ci = table_text.ci_text
    for method, m in t.groupby("method", sort=False):
        m = m[np.isfinite(m["bias"])].sort_values(AXIS)
        if len(m) < 2:
            continue
        a, b = m.iloc[0], m.iloc[-1]
        name = plotting.METHOD_SHORT.get(method, method)
        out.append(
            f"{name}, σ = {a[AXIS]:g} → {b[AXIS]:g}: the bias moves by {b['bias'] - a['bias']:+.2f}"
            f" ({ci(a, 'bias')} → {ci(b, 'bias')}), the smoothing gap by {b['smoothing_gap'] - a['smoothing_gap']:+.2f}"
            f" ({ci(a, 'smoothing_gap')} → {ci(b, 'smoothing_gap')}), the residual by"
            f" {b['residual'] - a['residual']:+.2f}."
        )
    return out


def write_tables(t: pd.DataFrame, csv: str, md: str, scale: str = "") -> None:
    lead = {
        "σ": [f"{s:g}" for s in t[AXIS]],
        "method": [plotting.METHOD_SHORT.get(m, m) for m in t["method"]],
        "d": t["d"],
    }
    title = "Value error against target smoothing's noise σ at each seed's final measurement"
    title += f" (scale {scale})" if scale else ""
    table_text.write_decomposition(t, lead, csv, md, title, "How the error follows σ", readings(t))


def make_figure(values: pd.DataFrame, t: pd.DataFrame, png: str, pdf: str | None = None) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.2), constrained_layout=True)
    # valuestats' cells are (experiment, method, tau, d): one sigma at a time.
    last = pd.concat(
        [valuestats.last_measurements(values[values[AXIS] == s]).assign(**{AXIS: s}) for s in t[AXIS].unique()]
    )
    ax = axes[0]
    for method, m in t.groupby("method", sort=False):
        color = plotting.METHOD_COLORS.get(method, "black")
        seeds = last[last["method"] == method]
        per_seed = (seeds[valuestats.ESTIMATE] - seeds[valuestats.TRUE]).astype(float)
        ax.scatter(seeds[AXIS], per_seed, s=9, color=color, alpha=0.5, lw=0)
        label = plotting.METHOD_SHORT.get(method, method)
        valueplots.ci_errorbar(ax, m[AXIS], m, "bias", fmt="o-", color=color, capsize=4, label=label)
    ax.axhline(0, color="black", lw=0.8)
    ax.set_xlabel(XLABEL)
    ax.set_ylabel("estimate − true value (final measurement)")
    ax.set_title("Value error against σ: mean, 95% CI, seeds")
    ax.legend(fontsize=7, loc="best")
    ax = axes[1]
    for method, m in t.groupby("method", sort=False):
        tag = "" if t["method"].nunique() == 1 else f"{plotting.METHOD_SHORT.get(method, method)}: "
        for name, marker, label in SERIES:
            valueplots.ci_errorbar(ax, m[AXIS], m, name, fmt=marker + "-", capsize=3, label=tag + label, ms=5)
    valueplots.decomposition_panel(ax, XLABEL)
    plotting.save(fig, png, pdf)


if __name__ == "__main__":
    joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
    i, o = snakemake.input, snakemake.output  # noqa: F821
    values, runs = pd.read_csv(i.values), pd.read_csv(i.runs)
    t = table(values, runs)
    write_tables(t, o.csv, o.md, snakemake.config.get("scale", ""))  # noqa: F821
    make_figure(values, t, o.png, o.pdf)
