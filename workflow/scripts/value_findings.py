"""Value findings: per experiment x method x tau at the final measurement, and the paper's claims.

Table columns (valuestats.findings): estimate = mean over seeds of min(Q1, Q2) on the true-value
pairs (Q for a single critic), estimate_q1, true_value, bias = estimate - true_value (bias_q1
with Q1), bias_std, n_seeds, n_measured, n_overestimating, n_diverged. The markdown adds a
mechanical verdict on each of the study's findings, with the numbers it rests on, at every step the
runs measured (a claim that holds at the last measurement only says so): the overestimation
experiment's bias by step, TD3 against OurDDPG paired by seed (valuestats.paired_bias_by_step), and
whether each fixed-policy critic has settled (valuestats.settling). The steps table
(value_findings_steps.csv) holds the overestimation bias by step and the paired differences.
"""

import lib_path  # noqa: F401  isort: skip (workflow/lib on the path, before the imports below)

import numpy as np
import pandas as pd

import comparison_tables
import joblog
import valuestats

COLUMNS = [
    "experiment",
    "method",
    "tau",
    "d",
    "step",
    "estimate",
    "estimate_q1",
    "true_value",
    "bias",
    "bias_q1",
    "bias_std",
    "n_seeds",
    "n_measured",
    "n_overestimating",
    "n_diverged",
]


def table(values_list, runs_list) -> pd.DataFrame:
    parts = [valuestats.findings(v, r) for v, r in zip(values_list, runs_list)]
    parts = [p for p in parts if not p.empty]
    if not parts:
        return pd.DataFrame(columns=COLUMNS)
    return pd.concat(parts, ignore_index=True)[COLUMNS]


def _row(t, experiment, method=None, tau=None):
    r = t[t["experiment"] == experiment]
    if method is not None:
        r = r[r["method"] == method]
    if tau is not None:
        r = r[np.isclose(r["tau"].astype(float), float(tau))]
    return r


def _steps(by_step: pd.DataFrame, method: str, holds) -> tuple[str, str]:
    """(word, per-step numbers) of a claim about one method's bias at every measured step."""
    mine = by_step[by_step["method"] == method].sort_values("step")
    ok = [bool(holds(r)) for r in mine.itertuples()]
    if all(ok):
        word = "holds at every measured step" if len(ok) > 1 else "holds"
    elif not any(ok):
        word = "does not hold at any measured step" if len(ok) > 1 else "does not hold"
    else:
        word = "holds at step " + ", ".join(f"{r.step:,}" for r, k in zip(mine.itertuples(), ok) if k) + " only"
    numbers = "; ".join(
        f"{r.step:,}: bias {r.bias:+.3g} [{r.lo:+.3g}, {r.hi:+.3g}], {r.n_overestimating}/{r.n_measured} seeds above"
        for r in mine.itertuples()
    )
    return word, numbers


def verdicts(t: pd.DataFrame, by_step: pd.DataFrame | None = None, paired=None, settled=None) -> list[str]:
    """One line per finding of the study: holds / does not hold / not measured, with numbers. by_step:
    valuestats.overestimation_by_step; paired: valuestats.paired_bias_by_step; settled: valuestats.settling
    of the fixed-policy runs (each optional: without them the final measurement alone is read)."""
    out = []
    dd, td = _row(t, "overestimation", "ourddpg"), _row(t, "overestimation", "td3")
    if by_step is None or by_step.empty:  # the final measurement alone
        by_step = pd.DataFrame(
            [
                {"method": r.method, "step": int(r.step), "bias": r.bias, "lo": np.nan, "hi": np.nan}
                | {"n_measured": r.n_measured, "n_overestimating": r.n_overestimating}
                for r in pd.concat([dd, td]).itertuples()
                if np.isfinite(r.bias)
            ],
            columns=["method", "step", "bias", "lo", "hi", "n_measured", "n_overestimating"],
        )
    if (by_step["method"] == "ourddpg").any():
        word, numbers = _steps(by_step, "ourddpg", lambda r: r.bias > 0)
        out.append(f"Single critic overestimates (OurDDPG): {word} — {numbers}.")
    else:
        out.append("Single critic overestimates (OurDDPG): not measured.")
    if (by_step["method"] == "td3").any():
        word, numbers = _steps(by_step, "td3", lambda r: r.bias <= 0)
        out.append(f"Clipped double Q at or below the true value (TD3, min(Q1, Q2)): {word} — {numbers}.")
    else:
        out.append("Clipped double Q at or below the true value (TD3): not measured.")
    if paired is not None and len(paired):
        # Lower where the paired CI lies below 0 (with 5 pairs no Wilcoxon p reaches 0.05: 2/32 at least).
        lower = [r.step for r in paired.itertuples() if r.hi < 0]
        if len(lower) == len(paired):
            word = "holds at every measured step"
        elif lower:
            word = "holds at step " + ", ".join(f"{s:,}" for s in lower) + " only"
        else:
            word = "does not hold at any measured step"
        numbers = "; ".join(
            f"{r.step:,}: TD3 − OurDDPG {r.diff:+.3g} [{r.lo:+.3g}, {r.hi:+.3g}], TD3 lower on {r.won}/{r.n},"
            f" |bias| smaller on {r.smaller_abs}/{r.n}, Holm p {r.holm_p:.3f}"
            for r in paired.itertuples()
        )
        left = paired["left_out"].iloc[0] if "left_out" in paired and paired["left_out"].iloc[0] else ""
        out.append(
            "TD3's estimate below OurDDPG's relative to each one's true value, paired by seed (the bias"
            f" difference's 95% bootstrap CI below 0; Wilcoxon with Holm over the steps beside it): {word} — {numbers}"
            + (f" (left out: {left})" if left else "")
            + "."
        )
    lp = _row(t, "target_learned_policy")
    if len(lp):
        fast = lp[np.isclose(lp["tau"].astype(float), 1.0)]
        per_tau = "; ".join(
            f"τ={r.tau:g}: {r.n_diverged}/{r.n_seeds} diverged, bias {r.bias:+.3g}" for r in lp.itertuples()
        )
        if len(fast):
            word = "holds" if fast["n_diverged"].iloc[0] > 0 else "does not hold at this scale"
        else:
            word = "not measured (no τ = 1 cell)"
        out.append(f"τ = 1 diverges with a learned policy: {word} — {per_tau}.")
    else:
        out.append("τ = 1 diverges with a learned policy: not measured.")
    fp = _row(t, "target_fixed_policy")
    if len(fp):
        # Converged: no run diverged, the estimate is within the true value's own magnitude of it (a
        # critic 2.6e4 below a true value of -7.5 has not diverged past the bound, nor converged), and
        # it has settled (valuestats.settling: its trend over the last quarter of the run is small).
        far = [r for r in fp.itertuples() if not abs(r.bias) <= abs(r.true_value)]
        moving = {}
        if settled is not None and len(settled):
            fixed = settled[settled["experiment"] == "target_fixed_policy"]
            for tau, g in fixed.groupby("tau"):
                if (g["relative"] > valuestats.SETTLE_TOLERANCE).any():
                    moving[float(tau)] = g
        if fp["n_diverged"].sum():
            word = "does not hold (a run diverged)"
        elif far or moving:
            why = []
            if far:
                why.append("|bias| > |true value| at τ = " + ", ".join(f"{r.tau:g}" for r in far))
            if moving:
                why.append("still moving at τ = " + ", ".join(f"{tau:g}" for tau in sorted(moving)))
            word = "does not hold at this scale (" + "; ".join(why) + ")"
        else:
            word = "holds"
        per_tau = "; ".join(
            f"τ={r.tau:g}: {r.n_diverged}/{r.n_seeds} diverged, bias {r.bias:+.3g}" for r in fp.itertuples()
        )
        out.append(
            "A fixed policy converges for every τ (no divergence, |bias| ≤ |true value|, and settled:"
            f" its trend over the last {valuestats.SETTLE_WINDOW:.0%} of the run moves the estimate by at most"
            f" {valuestats.SETTLE_TOLERANCE:.0%} of it on every seed): {word} — {per_tau}."
        )
        if settled is not None and len(settled):
            fixed = settled[settled["experiment"] == "target_fixed_policy"].sort_values(["tau", "seed"])
            trend = "; ".join(
                f"τ={tau:g}: " + ", ".join(f"{c:+.3g}" for c in g["trend_change"])
                for tau, g in fixed.groupby("tau", sort=False)
            )
            first = fixed.iloc[0]
            span = f"{int(first.from_step):,} to {int(first.step):,}"
            out.append(f"Fixed-policy critics' trend from step {span}, per seed: {trend}.")
    else:
        out.append("A fixed policy converges for every τ: not measured.")
    return out


def steps_table(by_step: pd.DataFrame, paired: pd.DataFrame) -> pd.DataFrame:
    """The overestimation experiment by step: each method's bias, then TD3 − OurDDPG paired by seed."""
    p = paired.rename(columns={"diff": "bias", "n": "n_measured"}).assign(method="td3 - ourddpg (paired)")
    out = pd.concat([by_step, p.drop(columns=["left_out"], errors="ignore")], ignore_index=True)
    for count in ("n_measured", "n_overestimating", "won", "smaller_abs"):
        if count in out:
            out[count] = out[count].astype("Int64")  # counts stay integers beside the empty cells
    return out


def write(t: pd.DataFrame, csv: str, md: str, scale: str = "", by_step=None, paired=None, settled=None, steps_csv=None):
    t.to_csv(csv, index=False)
    if steps_csv:
        empty = pd.DataFrame(columns=["method", "step"])
        steps_table(by_step if by_step is not None else empty, paired if paired is not None else empty).to_csv(
            steps_csv, index=False
        )
    show = t.copy()
    show["tau"] = show["tau"].map(lambda x: f"{float(x):g}")
    text = comparison_tables.to_markdown(show, float_format="{:.3g}")
    lines = [
        f"# Value estimates at the final measurement{f' (scale {scale})' if scale else ''}",
        "",
        "bias = estimate − true value on the same state-action pairs; estimate = min(Q1, Q2)"
        " (Q for a single critic), means over seeds.",
        "",
        text,
        "## The study's findings",
        "",
    ]
    lines += [f"- {v}" for v in verdicts(t, by_step, paired, settled)]
    with open(md, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
    i, o = snakemake.input, snakemake.output  # noqa: F821
    values, runs = [pd.read_csv(p) for p in i.values], [pd.read_csv(p) for p in i.runs]
    t = table(values, runs)
    every_value, every_run = pd.concat(values, ignore_index=True), pd.concat(runs, ignore_index=True)
    write(
        t,
        o.value_findings_csv,  # two CSVs: keys by file (exhibits.Exhibit.outputs)
        o.md,
        snakemake.config.get("scale", ""),  # noqa: F821
        by_step=valuestats.overestimation_by_step(every_value),
        paired=valuestats.paired_bias_by_step(every_value, every_run),
        settled=valuestats.settling(every_value[every_value["experiment"] == "target_fixed_policy"]),
        steps_csv=o.value_findings_steps_csv,
    )
