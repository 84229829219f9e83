"""TD3 against each other method, paired by seed: the study's design compares seed s with seed s.

Seed s of every method starts from the same initial actor, with the same environment seeds, and is
evaluated on the same targets, so the seed's own luck cancels in its difference. Per comparison
(comparison_tables.paired_comparisons): the mean paired difference TD3 − B with its 95% bootstrap CI
(seeds resampled with their pairs), the seeds TD3 wins, the Wilcoxon signed-rank p and its Holm
adjustment over the exhibit's comparisons, the paired PoI (the share of seeds TD3 wins); beside them
the unpaired PoI (rliable's, both groups resampled independently), labelled as such. One block of
rows per final score: the final evaluation where the runs have one, the last 10 evaluations always.
"""

import textwrap

import numpy as np
import pandas as pd
from matplotlib.transforms import ScaledTranslation

from td3workflow import comparison_tables, final_scores, joblog, plotting, table_text

K = final_scores.K  # evaluations in a final score (final_scores.LAST_K: Table 3's)
SCORE_LABELS = {
    ("final", "final"): "final evaluation",
    ("last10", "final's seeds"): "last 10 evaluations, same seeds",
    ("last10", "other seeds"): "last 10 evaluations, the other seeds",
    ("last10", "all pairs"): "last 10 evaluations",
}


def ci(x, lo, hi, fmt="{:+.2f}") -> str:
    return f"{fmt.format(x)} [{fmt.format(lo)}, {fmt.format(hi)}]" if np.isfinite(lo) else fmt.format(x)


def p_text(p) -> str:
    return "" if not np.isfinite(p) else f"{p:.3f}" if p >= 0.001 else f"{p:.1e}"


def markdown_table(t: pd.DataFrame) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "TD3 against": t["method_b"].map(short),
            "score": [SCORE_LABELS[(s, w)] for s, w in zip(t["score"], t["seed_set"])],
            "seeds": t["seeds"],
            "TD3 − B, paired [95% CI]": [ci(*r) for r in zip(t["diff"], t["diff_lo"], t["diff_hi"])],
            "seeds TD3 ahead": [f"{w}/{n}" for w, n in zip(t["won"], t["n"])],
            "Wilcoxon p": t["wilcoxon_p"].map(p_text),
            "Holm p": t["holm_p"].map(p_text),
            "paired PoI [95% CI]": [
                ci(*r, fmt="{:.2f}") for r in zip(t["paired_poi"], t["paired_poi_lo"], t["paired_poi_hi"])
            ],
            "unpaired PoI [95% CI]": [
                ci(*r, fmt="{:.2f}") for r in zip(t["unpaired_poi"], t["unpaired_poi_lo"], t["unpaired_poi_hi"])
            ],
            "left out": t["left_out"],
            "noted": t["noted"],
        }
    )


def short(method: str) -> str:
    return plotting.METHOD_SHORT.get(method, method)


def figure(t: pd.DataFrame, png: str, pdf: str, note: str = "") -> None:
    """Left: the paired difference with its CI per comparison and score. Right: PoI, paired (filled)
    and unpaired (open), with their CIs. A family whose comparisons are on different seeds gives each
    row's seeds beside its name, not in the legend; a note (plan_note) goes under the figure."""
    families = list(dict.fromkeys(zip(t["score"], t["seed_set"])))
    methods = list(dict.fromkeys(t["method_b"]))
    uniform = all(t[(t["score"] == f) & (t["seed_set"] == w)]["seeds"].nunique() == 1 for f, w in families)
    fig, (left, right) = plotting.plt.subplots(
        1, 2, figsize=(9.6, 1.5 + 0.55 * len(methods) * len(families)), constrained_layout=True, sharey=True
    )
    offsets = np.linspace(-0.22, 0.22, len(families)) if len(families) > 1 else [0.0]
    markers = ["o", "s", "D", "^"]
    for (score, seed_set), dy, marker in zip(families, offsets, markers):
        rows = t[(t["score"] == score) & (t["seed_set"] == seed_set)]
        label = SCORE_LABELS[(score, seed_set)] + (f" (seeds {rows['seeds'].iloc[0]})" if uniform else "")
        for _, r in rows.iterrows():
            y, color = methods.index(r["method_b"]) + dy, plotting.METHOD_COLORS.get(r["method_b"], "grey")
            err = [[r["diff"] - r["diff_lo"]], [r["diff_hi"] - r["diff"]]] if np.isfinite(r["diff_lo"]) else None
            left.errorbar(r["diff"], y, xerr=err, fmt=marker, color=color, capsize=3, ms=5)
            for kind, face in (("paired_poi", color), ("unpaired_poi", "white")):
                lo, hi = r[f"{kind}_lo"], r[f"{kind}_hi"]
                shift = -0.07 if kind == "paired_poi" else 0.07
                err = [[r[kind] - lo], [hi - r[kind]]] if np.isfinite(lo) else None
                right.errorbar(r[kind], y + shift, xerr=err, fmt=marker, color=color, mfc=face, capsize=3, ms=5)
        left.plot([], [], marker, color="grey", label=label, ls="")
    right.plot([], [], "o", color="grey", label="paired: P(TD3 wins on the same seed)", ls="")
    right.plot([], [], "o", color="grey", mfc="white", label="unpaired (rliable): random seed pairs", ls="")
    left.axvline(0.0, color="grey", ls=":", lw=1)
    right.axvline(0.5, color="grey", ls=":", lw=1)

    def row_label(m):
        seeds = " / ".join(dict.fromkeys(t.loc[t["method_b"] == m, "seeds"]))
        return f"TD3 − {short(m)}" + ("" if uniform else f"\n(seeds {seeds})")

    left.set_yticks(range(len(methods)), [row_label(m) for m in methods])
    left.invert_yaxis()
    left.set_xlabel("paired difference in final score (95% bootstrap CI)")
    left.set_title("TD3 minus B, seed by seed")
    right.set_xlim(-0.03, 1.03)
    right.set_xlabel("probability of improvement (95% bootstrap CI)")
    right.set_title("P(TD3 > B)")
    # Below the axes (a legend inside would cover an interval), a fixed half inch under each: past its
    # tick labels and x label, and constrained layout makes room for however many score families.
    below = ScaledTranslation(0, -0.5, fig.dpi_scale_trans)
    for ax in (left, right):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, 0), bbox_transform=ax.transAxes + below)
    if note:  # the Holm family is not the plan's: said on the figure itself, wrapped to its width
        fig.suptitle(textwrap.fill(note, 120), fontsize=7, color="firebrick")
    plotting.save(fig, png, pdf)


def make_outputs(ev, runs, final, png, pdf, csv, md, plan=None) -> pd.DataFrame:
    """plan: the scale's pre-registered family (config scales.<scale>.plan), or None."""
    t = comparison_tables.paired_comparisons(ev, runs, final, "td3", k=K)
    t.to_csv(csv, index=False)
    note = comparison_tables.plan_note(t, plan, short)
    table_text.to_markdown(markdown_table(t), md, note=note)
    figure(t, png, pdf, note)
    return t


if __name__ == "__main__":
    joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
    i, o = snakemake.input, snakemake.output  # noqa: F821
    tables = (pd.read_csv(i.evaluations), pd.read_csv(i.runs), pd.read_csv(i.final))
    make_outputs(*tables, o.png, o.pdf, o.csv, o.md, plan=snakemake.params.plan)  # noqa: F821
