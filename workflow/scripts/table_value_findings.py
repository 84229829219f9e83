"""Value findings: per experiment x method x tau at the final measurement, and the paper's claims.

Table columns (valuestats.findings): estimate = mean over seeds of min(Q1, Q2) on the true-value
pairs (Q for a single critic), estimate_q1, true_value, bias = estimate - true_value (bias_q1
with Q1), bias_std, n_seeds, n_measured, n_overestimating, n_diverged. The markdown adds a
mechanical verdict on each of the study's findings, with the numbers it rests on.
"""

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


def verdicts(t: pd.DataFrame) -> list[str]:
    """One line per finding of the study: holds / does not hold / not measured, with numbers."""
    out = []
    dd, td = _row(t, "overestimation", "ourddpg"), _row(t, "overestimation", "td3")
    if len(dd) and np.isfinite(dd["bias"].iloc[0]):
        b = dd.iloc[0]
        out.append(
            f"Single critic overestimates (OurDDPG): {'holds' if b.bias > 0 else 'does not hold'}"
            f" — bias {b.bias:+.3g} (estimate {b.estimate:.3g} vs true {b.true_value:.3g};"
            f" {b.n_overestimating}/{b.n_measured} seeds above the true value)."
        )
    else:
        out.append("Single critic overestimates (OurDDPG): not measured.")
    if len(td) and np.isfinite(td["bias"].iloc[0]):
        b = td.iloc[0]
        if b.bias <= 0:
            word = "holds"
        elif len(dd) and np.isfinite(dd["bias"].iloc[0]) and b.bias < dd["bias"].iloc[0]:
            word = "partly (CDQ reduces the overestimation but stays above the true value)"
        else:
            word = "does not hold"
        out.append(
            f"Clipped double Q at or below the true value (TD3): {word} — bias {b.bias:+.3g}"
            f" with min(Q1, Q2), {b.bias_q1:+.3g} with Q1 alone;"
            f" {b.n_overestimating}/{b.n_measured} seeds above the true value."
        )
    else:
        out.append("Clipped double Q at or below the true value (TD3): not measured.")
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
        # Converged: no run diverged and the estimate is within the true value's own magnitude of it
        # (a critic 2.6e4 below a true value of -7.5 has not diverged past the bound, nor converged).
        far = [r for r in fp.itertuples() if not abs(r.bias) <= abs(r.true_value)]
        if fp["n_diverged"].sum():
            word = "does not hold (a run diverged)"
        elif far:
            word = (
                "does not hold at this scale (|bias| > |true value| at τ = "
                + ", ".join(f"{r.tau:g}" for r in far)
                + ")"
            )
        else:
            word = "holds"
        per_tau = "; ".join(
            f"τ={r.tau:g}: {r.n_diverged}/{r.n_seeds} diverged, bias {r.bias:+.3g}" for r in fp.itertuples()
        )
        out.append(f"A fixed policy converges for every τ (no divergence, |bias| ≤ |true value|): {word} — {per_tau}.")
    else:
        out.append("A fixed policy converges for every τ: not measured.")
    return out


def write(t: pd.DataFrame, csv: str, md: str, scale: str = ""):
    t.to_csv(csv, index=False)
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
    lines += [f"- {v}" for v in verdicts(t)]
    with open(md, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
    i, o = snakemake.input, snakemake.output  # noqa: F821
    t = table([pd.read_csv(p) for p in i.values], [pd.read_csv(p) for p in i.runs])
    write(t, o.csv, o.md, snakemake.config.get("scale", ""))  # noqa: F821
