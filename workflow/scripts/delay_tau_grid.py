"""The policy delay d x target rate tau grid (TD3): two heat maps and the grid's table.

Left: final return, per cell the mean over seeds of each seed's mean return over its evaluations
in the last 10% of its steps (final_scores.LAST_FRACTION, valuestats.final_returns). Right: final
estimation error, per cell the mean over seeds of estimate_min_paired - true_value at the seed's last
measurement. Each cell shows its value and n (seeds); a cell with diverged runs is hatched and says how
many.
"""

import numpy as np
import pandas as pd
from matplotlib.colors import TwoSlopeNorm
from matplotlib.patches import Rectangle

from td3workflow import joblog, table_text, valuestats
from td3workflow import valueplots as vp


def heatmap(ax, table: pd.DataFrame, column: str, title: str, cmap: str, centred: bool, fmt="{:.2f}"):
    ds = sorted(table["d"].unique())
    taus = sorted(table["tau"].unique())
    m = table.pivot(index="d", columns="tau", values=column).reindex(index=ds, columns=taus)
    data = m.to_numpy(dtype=float)
    ok = data[np.isfinite(data)]
    norm = None
    if centred and ok.size:
        span = max(float(np.abs(ok).max()), 1e-9)
        norm = TwoSlopeNorm(vcenter=0.0, vmin=-span, vmax=span)
    im = ax.imshow(np.ma.masked_invalid(data), cmap=cmap, norm=norm, aspect="auto", origin="lower")
    ax.figure.colorbar(im, ax=ax, shrink=0.85)
    ax.set_xticks(range(len(taus)), [f"{t:g}" for t in taus])
    ax.set_yticks(range(len(ds)), [str(d) for d in ds])
    ax.set_xlabel("target update rate τ")
    ax.set_ylabel("policy delay d")
    ax.set_title(title, fontsize=10)
    ax.grid(False)
    cells = table.set_index(["d", "tau"])
    for i, d in enumerate(ds):
        for j, tau in enumerate(taus):
            if (d, tau) not in cells.index:
                continue
            c = cells.loc[(d, tau)]
            text = "no data" if not np.isfinite(c[column]) else fmt.format(c[column])
            text += f"\nn={int(c['n_seeds'])}"
            if c["n_diverged"]:
                text += f"\n{int(c['n_diverged'])} diverged"
                ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="///", edgecolor="black", lw=1.2))
            ax.text(
                j,
                i,
                text,
                ha="center",
                va="center",
                fontsize=7,
                bbox=dict(boxstyle="round,pad=0.15", fc="white", alpha=0.6, lw=0),
            )


def make_outputs(evaluations, values, runs, png, pdf, csv, md):
    table = valuestats.grid(evaluations, values, runs)
    fig, (ax, bx) = vp.axes_row(2, ["", ""], width=5.2, height=4.4)
    heatmap(ax, table, "final_return", "final return (mean of last 10% of evaluations)", "viridis", False)
    heatmap(bx, table, "final_error", "final estimation error: min(Q1,Q2) − true value", "RdBu_r", True)
    fig.suptitle("TD3: policy delay d × target update rate τ (hatched: cell with diverged runs)", fontsize=10)
    vp.save(fig, png, pdf)
    table.to_csv(csv, index=False)
    show = table[
        [
            "d",
            "tau",
            "final_return",
            "final_return_std",
            "final_error",
            "final_error_std",
            "final_estimate",
            "final_true_value",
            "n_seeds",
            "n_diverged",
            "return_steps",
        ]
    ].copy()
    show["tau"] = show["tau"].map(lambda t: f"{t:g}")
    table_text.to_markdown(show, md)
    return table


if __name__ == "__main__":
    joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
    i, o = snakemake.input, snakemake.output  # noqa: F821
    make_outputs(pd.read_csv(i.evaluations), pd.read_csv(i.values), pd.read_csv(i.runs), o.png, o.pdf, o.csv, o.md)
