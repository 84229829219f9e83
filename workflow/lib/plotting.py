"""Shared plotting style: colours per method, confidence bands, published-curve overlays.

Every learning-curve figure draws the mean over seeds with a bootstrap 95% confidence band of
that mean (studystats.mean_ci_band) and the published curves as labelled dashed lines.
"""

from __future__ import annotations

import json

import matplotlib

matplotlib.use("Agg")  # files only; no display on compute nodes
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from . import study_paths, studystats  # noqa: E402

METHOD_COLORS = {
    "td3": "#d62728",  # red, as in the study's figures
    "td3-cdq": "#1f77b4",
    "td3-dp": "#2ca02c",
    "td3-tps": "#9467bd",
    "ourddpg": "#ff7f0e",
    "ddpg": "#8c564b",
}
METHOD_LABELS = {
    "td3": "TD3",
    "td3-cdq": "TD3-CDQ (no clipped double Q)",
    "td3-dp": "TD3-DP (no delay)",
    "td3-tps": "TD3-TPS (no smoothing)",
    "ourddpg": "OurDDPG (TD3 settings, no tricks)",
    "ddpg": "DDPG (Lillicrap et al. settings)",
}
METHOD_SHORT = {
    "td3": "TD3",
    "td3-cdq": "TD3-CDQ",
    "td3-dp": "TD3-DP",
    "td3-tps": "TD3-TPS",
    "ourddpg": "OurDDPG",
    "ddpg": "DDPG",
}
# Policy delay, coloured as in the study's Figure 6 (d = 2 red, 4 blue, 1 green).
DELAY_COLORS = {1: "#2ca02c", 2: "#d62728", 4: "#1f77b4", 8: "#9467bd"}
REFERENCE_STYLES = {  # (source, algorithm) -> colour; all dashed
    ("sfujim", "td3"): "#444444",
    ("tianshou", "td3"): "#e377c2",
    ("tianshou", "ddpg"): "#bcbd22",
    ("tianshou", "sac"): "#17becf",
}
REFERENCE_NAMES = {"sfujim": "TD3 authors", "tianshou": "Tianshou"}
# What every band of the curve figures is (their legends' title).
BAND = "line: mean over n seeds; band: 95% bootstrap CI of that mean"


def new_axes(title: str, figsize=(6.4, 4.2)):
    fig, ax = plt.subplots(figsize=figsize, constrained_layout=True)
    ax.set_title(title)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("average return of the evaluation episodes")
    ax.grid(alpha=0.3)
    return fig, ax


def band(ax, curves: pd.DataFrame, label: str, color: str, confidence: float = 0.95):
    """Mean over seeds with a bootstrap CI band of the mean; label gets the number of seeds."""
    b = studystats.mean_ci_band(curves[["seed", "step", "mean_return"]], confidence=confidence)
    n = int(b["n_seeds"].max())
    ax.plot(b["step"], b["mean"], color=color, lw=1.6, label=f"{label} (n={n} seeds)")
    ax.fill_between(b["step"], b["lo"], b["hi"], color=color, alpha=0.2, lw=0)
    return b


def overlay_references(ax, references: pd.DataFrame, algorithms=("td3",), max_step=None):
    """Published mean curves (over their seeds) as labelled dashed lines, cut at our last step."""
    if references is None or references.empty:
        return
    refs = references[references["algorithm"].isin(algorithms)]
    if max_step is not None:
        refs = refs[refs["step"] <= max_step]
    for (source, algo, env), ref in refs.groupby(["source", "algorithm", "env"], sort=True):
        mean = ref.groupby("step")["mean_return"].mean()
        name = f"{REFERENCE_NAMES.get(source, source)} {algo.upper()} {env} (published)"
        ax.plot(
            mean.index, mean.values, ls="--", lw=1.1, color=REFERENCE_STYLES.get((source, algo), "grey"), label=name
        )


def curve_figure(evaluations: pd.DataFrame, groups, title: str, references=None, reference_algorithms=("td3",)):
    """One band per group; groups = [(label, colour, mask over evaluations)].

    The y axis focuses on the learned range (early, poor evaluations would squash differences of
    one point between methods): it spans the bands after the first 10% of training.
    """
    fig, ax = new_axes(title)
    max_step = evaluations["step"].max()
    lows, highs = [], []
    for label, color, mask in groups:
        c = evaluations[mask]
        if c.empty:
            continue
        b = band(ax, c, label, color)
        late = b[b["step"] >= 0.1 * max_step]
        lows.append(late["lo"].min())
        highs.append(late["hi"].max())
    overlay_references(ax, references, reference_algorithms, max_step=max_step)
    if lows:
        lo, hi = min(lows), max(highs)
        pad = 0.08 * ((hi - lo) or 1.0)
        ax.set_ylim(lo - pad, hi + pad)
    ax.legend(fontsize=7, loc="lower right", title=BAND, title_fontsize=7)
    return fig, ax


def method_groups(evaluations: pd.DataFrame, methods):
    return [(METHOD_LABELS.get(m, m), METHOD_COLORS.get(m), evaluations["method"] == m) for m in methods]


# PNG text chunk with what a figure draws (drawn()), so tests check the series, not a file size.
DRAWN_KEY = "td3:drawn"


def drawn(fig) -> list[dict]:
    """Per axes: title, legend entries, number of lines and of images (heat maps), y tick labels."""
    out = []
    for ax in fig.axes:
        legend = ax.get_legend()
        out.append(
            {
                "title": ax.get_title(),
                "legend": [t.get_text() for t in legend.get_texts()] if legend else [],
                "lines": len(ax.get_lines()),
                "images": len(ax.images),
                "yticklabels": [t.get_text() for t in ax.get_yticklabels()],
            }
        )
    return out


def read_drawn(png: str) -> list[dict]:
    """drawn() of the figure saved as `png` by save()."""
    from PIL import Image

    with Image.open(png) as im:
        return json.loads(im.text[DRAWN_KEY])


task_of = study_paths.task_of_path


def save(fig, png: str, pdf: str | None = None):
    """PNG (with what it drew, for the tests) and PDF. Another task than the study's is named on top,
    unless a title already names it (the study's figures stay as they are)."""
    task = task_of(png)
    titles = [ax.get_title() for ax in fig.axes] + [fig._suptitle.get_text() if fig._suptitle else ""]
    if task != study_paths.DEFAULT_ENV and not any(task in t for t in titles):
        fig.suptitle(f"{task}: {fig._suptitle.get_text()}" if fig._suptitle else task, fontsize=10)
    fig.savefig(png, dpi=150, metadata={DRAWN_KEY: json.dumps(drawn(fig))})  # ASCII: latin-1 safe
    if pdf:
        fig.savefig(pdf)
    plt.close(fig)
