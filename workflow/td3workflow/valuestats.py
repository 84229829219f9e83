"""Value-estimate statistics: estimate vs true value, divergence, the d x tau grid.

Inputs are the tidy tables written by aggregate_runs.py:
  values: experiment, method, run_method, tau, d, steps, seed, step, kind, value
          (kinds from docs/run-contract.md: estimate_q1, estimate_min, estimate_q1_paired,
          estimate_min_paired, true_value, true_value_episode; at a run's final measurement also
          true_value_ctrl, true_value_smoothed, true_value_smoothed_ctrl);
  runs:   one row per run with run.json flattened (diverged, diverged_step, completed_steps, ...);
  evaluations: ..., step, mean_return.

A run that diverged stopped early: its last measurement is the one before the divergence
(td3core measures only while |Q| is within --divergence-bound). Non-finite values are treated as
missing everywhere (they cannot be averaged); the run still counts in n_seeds and n_diverged.

Plain pandas, no matplotlib, so that the tables and the tests can use it. It computes; the
experiments and methods it reads are the caller's to name, and writing its tables as Markdown is
table_text.py's.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from . import final_scores, pairing, studystats

# The estimate compared with the true value. Paired kinds are measured on exactly the state-action
# pairs the true value was rolled out from, so estimate - true value compares identical pairs.
ESTIMATE = "estimate_min_paired"  # clipped double Q (min over heads); = Q1 for one critic
ESTIMATE_Q1 = "estimate_q1_paired"
TRUE = "true_value"
# Final measurement only: the value of the policy acting with target smoothing's noise (the fixed
# point of the smoothed target), and the control-cost parts of both values.
SMOOTHED, CTRL, SMOOTHED_CTRL = "true_value_smoothed", "true_value_ctrl", "true_value_smoothed_ctrl"
# Run flags of run.json's config, as aggregate_runs.py flattens them into the runs table.
CDQ_COLUMN, SMOOTHING_COLUMN = "config.clipped_double_q", "config.target_policy_smoothing"
# Group keys of a run cell (experiment x method x tau x d).
CELL = ["experiment", "method", "tau", "d"]


def finite(df: pd.DataFrame, column: str = "value") -> pd.DataFrame:
    return df[np.isfinite(pd.to_numeric(df[column], errors="coerce").astype(float))]


def curves(values: pd.DataFrame, kind: str) -> pd.DataFrame:
    """One kind as studystats curves (seed, step, mean_return), non-finite values dropped."""
    c = finite(values[values["kind"] == kind])
    return c[["seed", "step", "value"]].rename(columns={"value": "mean_return"})


def band(values: pd.DataFrame, kind: str, confidence: float = studystats.CONFIDENCE) -> pd.DataFrame:
    """Mean over seeds with a bootstrap CI band per step (studystats.mean_ci_band)."""
    return studystats.mean_ci_band(curves(values, kind), confidence=confidence)


def wide(values: pd.DataFrame, keys=("seed", "step")) -> pd.DataFrame:
    """One row per keys, one column per kind (NaN where missing or non-finite)."""
    v = values.copy()
    v["value"] = pd.to_numeric(v["value"], errors="coerce").astype(float)
    v.loc[~np.isfinite(v["value"]), "value"] = np.nan
    return v.pivot_table(index=list(keys), columns="kind", values="value", aggfunc="first").reset_index()


def bias_curves(values: pd.DataFrame, estimate: str = ESTIMATE, true: str = TRUE) -> pd.DataFrame:
    """Per seed and measurement: estimate - true value on the same pairs (curves format)."""
    w = wide(values)
    if estimate not in w or true not in w:
        return pd.DataFrame(columns=["seed", "step", "mean_return"])
    w["mean_return"] = w[estimate] - w[true]
    return finite(w[["seed", "step", "mean_return"]], "mean_return")


def run_flags(runs: pd.DataFrame, column: str) -> dict:
    """{method: its runs' boolean config flag (e.g. CDQ_COLUMN)}: one value per method, else an error naming it."""
    if column not in runs.columns:
        raise ValueError(f"runs table lacks column {column!r} (run.json's config, flattened by aggregate_runs.py)")
    flags = runs[column].astype(str).str.lower().map({"true": True, "false": False})
    out = {}
    for method, f in flags.groupby(runs["method"], sort=False):
        if f.isna().any() or f.nunique() != 1:
            raise ValueError(
                f"method {method!r}: {column} is {sorted(set(runs.loc[f.index, column].astype(str)))}"
                ", not one true/false value for all its runs"
            )
        out[method] = bool(f.iloc[0])
    return out


def divergence(runs: pd.DataFrame) -> pd.DataFrame:
    """Per run: ids, diverged (bool) and diverged_step (NaN if not)."""
    r = runs.copy()
    if "diverged" not in r:
        r["diverged"] = False
    r["diverged"] = r["diverged"].astype(str).str.lower().isin(["true", "1", "1.0"])
    if "diverged_step" not in r:
        r["diverged_step"] = np.nan
    r["diverged_step"] = pd.to_numeric(r["diverged_step"], errors="coerce")
    keep = [c for c in CELL + ["seed", "steps", "diverged", "diverged_step", "completed_steps"] if c in r]
    return r[keep]


def last_measurements(values: pd.DataFrame) -> pd.DataFrame:
    """Per run (CELL + seed): every kind at the run's last step with a finite true value."""
    if values.empty:  # measurement off (values.csv has only its header)
        return pd.DataFrame(columns=CELL + ["seed", "step", ESTIMATE, ESTIMATE_Q1, TRUE])
    w = wide(values, keys=CELL + ["seed", "step"])
    if TRUE not in w:
        w[TRUE] = np.nan
    w = w[np.isfinite(w[TRUE])].sort_values("step")
    return w.groupby(CELL + ["seed"], sort=False, dropna=False).tail(1).reset_index(drop=True)


def findings(values: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """Per cell (experiment, method, tau, d) at each seed's final measurement.

    Columns: experiment, method, tau, d, step (the last measured step, max over seeds),
    estimate (mean over seeds of estimate_min_paired), estimate_q1 (of estimate_q1_paired),
    true_value (mean over seeds), bias = estimate - true_value, bias_q1, bias_std (population
    std over seeds of the per-seed bias), n_seeds (runs of the cell), n_measured (runs with a
    finite final measurement), n_overestimating (of those, seeds with bias > 0), n_diverged.
    """
    last = last_measurements(values)
    for kind in (ESTIMATE, ESTIMATE_Q1, TRUE):
        if kind not in last:
            last[kind] = np.nan
        last[kind] = last[kind].astype(float)
    last["bias"] = last[ESTIMATE] - last[TRUE]
    div = divergence(runs)
    rows = []
    for key, cell in div.groupby(CELL, sort=False, dropna=False):
        m = last.merge(pd.DataFrame([dict(zip(CELL, key))]), on=CELL)
        m = m[np.isfinite(m["bias"])]
        est, q1, true = m[ESTIMATE].mean(), m[ESTIMATE_Q1].mean(), m[TRUE].mean()
        rows.append(
            {
                **dict(zip(CELL, key)),
                "step": int(m["step"].max()) if len(m) else np.nan,
                "estimate": est,
                "estimate_q1": q1,
                "true_value": true,
                "bias": est - true,
                "bias_q1": q1 - true,
                "bias_std": float(m["bias"].std(ddof=0)) if len(m) else np.nan,
                "n_seeds": int(cell["seed"].nunique()),
                "n_measured": int(len(m)),
                "n_overestimating": int((m["bias"] > 0).sum()),
                "n_diverged": int(cell["diverged"].sum()),
            }
        )
    return pd.DataFrame(rows)


def bias_by_step(values: pd.DataFrame) -> pd.DataFrame:
    """Per cell (experiment, method, tau, d) and measured step: the bias (estimate_min_paired − true
    value) per seed, as rows: CELL, step, seed, bias, estimate (finite measurements only)."""
    if values.empty:
        return pd.DataFrame(columns=CELL + ["step", "seed", "bias", "estimate"])
    w = wide(values, keys=CELL + ["step", "seed"])
    for kind in (ESTIMATE, TRUE):
        if kind not in w:
            w[kind] = np.nan
    w["bias"], w["estimate"] = w[ESTIMATE] - w[TRUE], w[ESTIMATE]
    return w.loc[np.isfinite(w["bias"]), CELL + ["step", "seed", "bias", "estimate"]].reset_index(drop=True)


def mean_bias_by_step(values: pd.DataFrame, experiment: str) -> pd.DataFrame:
    """Per method of `experiment` and measured step: mean bias over seeds with its 95% bootstrap CI
    (studystats.mean_ci), and how many seeds sit above the true value. Columns: method, step, bias,
    bias_lo, bias_hi, n_measured, n_overestimating."""
    b = bias_by_step(values[values["experiment"] == experiment]) if len(values) else bias_by_step(values)
    rows = []
    for (method, step), g in b.groupby(["method", "step"], sort=False):
        bias = studystats.mean_ci(g["bias"])
        rows.append([method, int(step), bias.point, bias.low, bias.high, len(g), int((g["bias"] > 0).sum())])
    return pd.DataFrame(
        rows, columns=["method", "step", "bias", "bias_lo", "bias_hi", "n_measured", "n_overestimating"]
    )


def paired_bias_by_step(values: pd.DataFrame, runs: pd.DataFrame, experiment: str, a: str, b: str) -> pd.DataFrame:
    """a's bias minus b's at every step both measured in `experiment`, paired by seed (pairing.pair on
    its runs): studystats.paired_difference of the per-seed bias, the seeds where a's |bias| is the
    smaller, and Holm over the steps. Columns: step, n, diff, diff_lo, diff_hi, won (seeds where a's bias is
    lower), smaller_abs (seeds where |a's bias| < |b's|), wilcoxon_p, holm_p, left_out."""
    mine = runs[runs["experiment"] == experiment] if "experiment" in runs else runs
    if not {a, b} <= set(mine.get("method", ())):
        return pd.DataFrame(
            columns=["step", "n", "diff", "diff_lo", "diff_hi", "won", "smaller_abs", "wilcoxon_p", "holm_p"]
        )
    pairs = pairing.pair(mine, a, b)
    bias = bias_by_step(values[values["experiment"] == experiment])
    wide_bias = bias.pivot_table(index=["step", "seed"], columns="method", values="bias").reset_index()
    rows = []
    for step, g in wide_bias.groupby("step"):
        g = g[g["seed"].isin(pairs.seeds)].dropna(subset=[a, b])
        d = studystats.paired_difference(g[a].to_numpy(), g[b].to_numpy())
        rows.append(
            {
                "step": int(step),
                "n": d.n,
                "diff": d.diff.point,
                "diff_lo": d.diff.low,
                "diff_hi": d.diff.high,
                "won": int((g[b].to_numpy(float) - g[a].to_numpy(float) > 0).sum()),  # a's bias the lower
                "smaller_abs": int((g[a].abs() < g[b].abs()).sum()),
                "wilcoxon_p": d.wilcoxon_p,
                "left_out": pairs.left_out(),
            }
        )
    out = pd.DataFrame(rows)
    if len(out):
        out.insert(out.columns.get_loc("wilcoxon_p") + 1, "holm_p", studystats.holm(out["wilcoxon_p"]))
    return out


# A critic has settled when, over the last SETTLE_WINDOW of its run, the least-squares trend of its
# estimate moves it by at most SETTLE_TOLERANCE of its value, on every seed.
SETTLE_WINDOW, SETTLE_TOLERANCE = 0.25, 0.10


def settling(values: pd.DataFrame, window: float = SETTLE_WINDOW) -> pd.DataFrame:
    """Per cell and seed: the least-squares trend of the estimate over the measurements in the last
    `window` of the run (at least two), as the change it makes over that window. Columns: CELL, seed,
    step (the last), from_step, estimate (the last), trend_change, relative (|trend_change| / |estimate|)."""
    b = bias_by_step(values).sort_values("step")
    rows = []
    for key, g in b.groupby(CELL + ["seed"], sort=False, dropna=False):
        last = int(g["step"].max())
        w = g[g["step"] >= last * (1 - window)]
        if len(w) < 2:
            w = g.tail(2)
        if len(w) < 2:
            continue
        slope = np.polyfit(w["step"].to_numpy(float), w["estimate"].to_numpy(float), 1)[0]
        change = float(slope * (last - w["step"].min()))
        estimate = float(w["estimate"].iloc[-1])
        rows.append([*key, last, int(w["step"].min()), estimate, change, abs(change) / max(abs(estimate), 1e-12)])
    return pd.DataFrame(rows, columns=CELL + ["seed", "step", "from_step", "estimate", "trend_change", "relative"])


# The decomposition's columns: name -> how a seed's value is computed from its final measurement.
DECOMPOSITION = {
    # what the critic gets wrong
    "bias": lambda w: w[ESTIMATE] - w[TRUE],
    # what taking min(Q1, Q2) instead of Q1 adds on the same pairs (0 for a single critic)
    "cdq_min": lambda w: w[ESTIMATE] - w[ESTIMATE_Q1],
    # what the smoothing noise costs the policy: the smoothed target's fixed point minus the true value
    "smoothing_gap": lambda w: w[SMOOTHED] - w[TRUE],
    "smoothing_gap_ctrl": lambda w: w[SMOOTHED_CTRL] - w[CTRL],  # its -|a|^2 part
    "smoothing_gap_dist": lambda w: (w[SMOOTHED] - w[SMOOTHED_CTRL]) - (w[TRUE] - w[CTRL]),  # its distance part
    # what the smoothed policy's value leaves unexplained
    "residual": lambda w: w[ESTIMATE] - w[SMOOTHED],
}


def smoothing_decomposition(values: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """Per cell at each seed's final measurement: the value error and what target smoothing explains of it.

    If the smoothed target's fixed point is the value of the noisy policy, a method with smoothing
    and one critic (TD3-CDQ) has bias = smoothing_gap (residual ~ 0), and TD3's residual is what
    clipped double Q adds. For each DECOMPOSITION column: mean over seeds and a 95% bootstrap CI
    (_lo, _hi). n_seeds: runs of the cell; n_measured: seeds with all final kinds finite.
    """
    last = last_measurements(values)
    kinds = (ESTIMATE, ESTIMATE_Q1, TRUE, SMOOTHED, CTRL, SMOOTHED_CTRL)
    for kind in kinds:
        last[kind] = last[kind].astype(float) if kind in last else np.nan
    last = last[np.isfinite(last[list(kinds)]).all(axis=1)]
    rows = []
    for key, cell in divergence(runs).groupby(CELL, sort=False, dropna=False):
        m = last.merge(pd.DataFrame([dict(zip(CELL, key))]), on=CELL)
        row = {**dict(zip(CELL, key)), "step": int(m["step"].max()) if len(m) else np.nan}
        row["estimate"], row["true_value"], row["true_value_smoothed"] = (
            m[k].mean() for k in (ESTIMATE, TRUE, SMOOTHED)
        )
        for name, f in DECOMPOSITION.items():
            ci = studystats.mean_ci(f(m) if len(m) else [])
            row[name], row[f"{name}_lo"], row[f"{name}_hi"] = ci.point, ci.low, ci.high
        row["n_seeds"], row["n_measured"] = int(cell["seed"].nunique()), int(len(m))
        row["n_diverged"] = int(cell["diverged"].sum())
        rows.append(row)
    return pd.DataFrame(rows)


def final_returns(evaluations: pd.DataFrame, fraction: float = final_scores.FRACTION) -> pd.DataFrame:
    """Per run (CELL + seed): its final score of the last fraction of its steps (final_scores.LAST_FRACTION:
    a diverged run, stopped early, is judged where it stopped), and which evaluations it averaged.
    Columns: CELL, seed, final_return, n_evaluations, first_step, last_step."""
    run = CELL + ["seed"]
    window = final_scores.last_fraction_window(evaluations, fraction, by=run)
    out = window.groupby(run, dropna=False).agg(
        n_evaluations=("step", "size"), first_step=("step", "min"), last_step=("step", "max")
    )
    score = final_scores.final_score(evaluations, final_scores.LAST_FRACTION, fraction=fraction, by=run)
    out.insert(0, "final_return", score)
    return out.reset_index()


def grid(evaluations: pd.DataFrame, values: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """The d x tau grid: per cell, final return and final estimation error over seeds.

    final_return: mean over seeds of each seed's final return (final_returns: evaluations in the
    last final_scores.FRACTION, 10%, of its steps). final_error: mean over seeds of estimate_min_paired - true_value at
    the seed's last measurement. *_std: population std over seeds.
    """
    fr = final_returns(evaluations)
    f = findings(values, runs)
    rows = []
    for (d, tau), cell in divergence(runs).groupby(["d", "tau"], sort=True):
        r = fr[(fr["d"] == d) & (fr["tau"] == tau)]
        e = f[(f["d"] == d) & (f["tau"] == tau)]
        rows.append(
            {
                "d": int(d),
                "tau": float(tau),
                "n_seeds": int(cell["seed"].nunique()),
                "n_diverged": int(cell["diverged"].sum()),
                "final_return": r["final_return"].mean(),
                "final_return_std": float(r["final_return"].std(ddof=0)) if len(r) else np.nan,
                "final_error": float(e["bias"].iloc[0]) if len(e) else np.nan,
                "final_error_std": float(e["bias_std"].iloc[0]) if len(e) else np.nan,
                "final_estimate": float(e["estimate"].iloc[0]) if len(e) else np.nan,
                "final_true_value": float(e["true_value"].iloc[0]) if len(e) else np.nan,
                "n_measured": int(e["n_measured"].iloc[0]) if len(e) else 0,
                "return_steps": _steps_text(r),
            }
        )
    return pd.DataFrame(rows)


def _steps_text(r: pd.DataFrame) -> str:
    """Which evaluation steps the final returns averaged, per distinct range over seeds:
    e.g. '180000-200000 (5 evals)', or '9000-10000 (2 evals); 3000 (1 eval)' with a run that
    stopped early."""
    parts = []
    for row in r.itertuples():
        lo, hi, n = int(row.first_step), int(row.last_step), int(row.n_evaluations)
        text = (f"{lo}" if lo == hi else f"{lo}-{hi}") + f" ({n} eval{'s' if n > 1 else ''})"
        if text not in parts:
            parts.append(text)
    return "; ".join(parts)
