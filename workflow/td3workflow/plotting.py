"""Shared plotting style: colours per method, confidence bands, published-curve overlays.

Every learning-curve figure draws the mean over seeds with a bootstrap 95% confidence band of
that mean (studystats.mean_ci_band) and the published curves as labelled dashed lines.
"""

from __future__ import annotations

import json
import textwrap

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


def band(ax, curves: pd.DataFrame, label: str, color: str, confidence: float = studystats.CONFIDENCE):
    """Mean over seeds with a bootstrap CI band of the mean; label gets the number of seeds."""
    b = studystats.mean_ci_band(curves[["seed", "step", "mean_return"]], confidence=confidence)
    n = int(b["n_seeds"].max())
    ax.plot(b["step"], b["mean"], color=color, lw=1.6, label=f"{label} (n={n} seeds)")
    ax.fill_between(b["step"], b["mean_lo"], b["mean_hi"], color=color, alpha=0.2, lw=0)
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
        name = f"{algo.upper()}, {REFERENCE_NAMES.get(source, source)}, {env} (published)"
        # Dashed with hollow markers: told apart from our solid, banded curves by more than colour.
        ax.plot(
            mean.index,
            mean.values,
            ls="--",
            lw=1.1,
            color=REFERENCE_STYLES.get((source, algo), "grey"),
            marker="o",
            mfc="white",
            ms=3,
            markevery=max(1, len(mean) // 12),
            label=name,
        )


# The y axis of a curve figure spans the bands after the first LATE share of training, each band's
# lower bound at its DIP_QUANTILE: a method's few dips (DDPG's) do not decide the scale for all.
LATE, DIP_QUANTILE = 0.1, 0.05


def curve_figure(
    evaluations: pd.DataFrame, groups, title: str, references=None, reference_algorithms=("td3",), marks=()
):
    """One band per group; groups = [(label, colour, mask over evaluations)]; marks: (label, value)
    drawn as labelled horizontal reference lines (the study's reported numbers).

    The y axis focuses on the learned range (early, poor evaluations would squash differences of
    one point between methods): it spans the bands after the first 10% of training (LATE), each
    band's low end at its 5% quantile there (DIP_QUANTILE), and the marks. What that leaves below
    the axis is said on the figure, per curve.
    """
    fig, ax = new_axes(title)
    max_step = evaluations["step"].max()
    lows, highs, bands = [], [], []
    for label, color, mask in groups:
        c = evaluations[mask]
        if c.empty:
            continue
        b = band(ax, c, label, color)
        late = b[b["step"] >= LATE * max_step]
        lows.append(late["mean_lo"].quantile(DIP_QUANTILE, interpolation="lower"))
        highs.append(late["mean_hi"].max())
        bands.append((label.split(" (")[0], b))
    overlay_references(ax, references, reference_algorithms, max_step=max_step)
    for label, value in marks:
        ax.axhline(value, color="black", ls="-.", lw=0.9, label=label)
        lows.append(value)
        highs.append(value)
    if lows:
        lo, hi = min(lows), max(highs)
        pad = 0.08 * ((hi - lo) or 1.0)
        ax.set_ylim(lo - pad, hi + pad)
        notes = [textwrap.fill(n, 120) for n in (partial_note(bands), clipped_note(bands, lo - pad)) if n]
        if notes:  # under the x label, clear of the curves and the legend; constrained layout makes room
            ax.text(0.0, -0.13, "\n".join(notes), transform=ax.transAxes, fontsize=6, va="top", color="dimgrey")
    ax.legend(fontsize=7, loc="lower right", title=BAND, title_fontsize=7)
    return fig, ax


def partial_note(bands) -> str:
    """'' where every curve averages as many seeds; else which has how many: a comparison in progress."""
    seeds = {label: int(b["n_seeds"].max()) for label, b in bands}
    if len(set(seeds.values())) <= 1:
        return ""
    return "partial: " + ", ".join(f"{label} on {n} seeds" for label, n in seeds.items())


def clipped_note(bands, bottom: float) -> str:
    """Which curves (their mean) run below the axis's bottom, where, and how low: '' where none does."""
    said = []
    for label, b in bands:
        below = b[b["mean"] < bottom]
        if below.empty:
            continue
        steps, first = below["step"].to_numpy(), b["step"].to_numpy()[: len(below)]
        # Its first steps only (learning from a poor start), or scattered dips.
        where = f"to step {int(steps.max()):,}" if (steps == first).all() else f"at {len(steps)} of its steps"
        said.append(f"{label} {where} (lowest {below['mean'].min():.1f})")
    return "below the axis: " + "; ".join(said) if said else ""


def method_groups(evaluations: pd.DataFrame, methods):
    return [(METHOD_LABELS.get(m, m), METHOD_COLORS.get(m), evaluations["method"] == m) for m in methods]


# PNG text chunk with what a figure draws (drawn()), so tests check the series, not a file size.
DRAWN_KEY = "td3:drawn"
# PNG text chunk with what a reader could misread (layout_problems()): text past the canvas's edge,
# two legend entries with one label. Kept apart from DRAWN_KEY: what a figure draws is not changed by it.
LAYOUT_KEY = "td3:layout"


def _drawn_texts(fig):
    """The figure's texts that are drawn: titles, axis labels, the tick labels in view, legends,
    annotations and figure texts (a Text object of a tick outside the view is not drawn)."""
    for ax in fig.axes:
        yield from (ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label, *ax.texts)
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            slack = 1e-9 * (hi - lo)
            for tick in axis.get_major_ticks(len(axis.get_majorticklocs())):
                if lo - slack <= tick.get_loc() <= hi + slack:
                    yield from (tick.label1, tick.label2)
    for legend in _legends(fig):
        yield from (legend.get_title(), *legend.get_texts())
    if fig._suptitle is not None:
        yield fig._suptitle
    yield from fig.texts


def _legends(fig):
    return [lg for lg in (*(ax.get_legend() for ax in fig.axes), *fig.legends) if lg is not None]


def layout_problems(fig) -> list[str]:
    """What would mislead a reader of the saved figure: each text whose drawn extent leaves the canvas
    (cut off in the file), and each legend that gives two entries one label."""
    fig.canvas.draw()  # lays the figure out (constrained layout) as savefig will
    renderer, canvas = fig.canvas.get_renderer(), fig.bbox
    problems = []
    for text in _drawn_texts(fig):
        if not text.get_visible() or not text.get_text().strip():
            continue
        box = text.get_window_extent(renderer)
        if box.x0 < canvas.x0 - 1 or box.x1 > canvas.x1 + 1 or box.y0 < canvas.y0 - 1 or box.y1 > canvas.y1 + 1:
            problems.append(f"text past the canvas's edge: {text.get_text()[:60]!r}")
    for legend in _legends(fig):
        labels = [t.get_text() for t in legend.get_texts()]
        problems += [f"legend entries share a label: {x!r}" for x in dict.fromkeys(labels) if labels.count(x) > 1]
    return problems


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


def read_drawn(png: str, key: str = DRAWN_KEY):
    """drawn() of the figure saved as `png` by save() (key=LAYOUT_KEY: its layout_problems())."""
    from PIL import Image

    with Image.open(png) as im:
        return json.loads(im.text[key])


task_of = study_paths.task_of_path


def save(fig, png: str, pdf: str | None = None):
    """PNG (with what it drew, for the tests) and PDF. Another task than the study's is named on top,
    unless a title already names it (the study's figures stay as they are)."""
    task = task_of(png)
    titles = [ax.get_title() for ax in fig.axes] + [fig._suptitle.get_text() if fig._suptitle else ""]
    if task != study_paths.DEFAULT_ENV and not any(task in t for t in titles):
        fig.suptitle(f"{task}: {fig._suptitle.get_text()}" if fig._suptitle else task, fontsize=10)
    meta = {DRAWN_KEY: json.dumps(drawn(fig)), LAYOUT_KEY: json.dumps(layout_problems(fig))}  # ASCII: latin-1 safe
    fig.savefig(png, dpi=150, metadata=meta)
    if pdf:
        fig.savefig(pdf)
    plt.close(fig)
