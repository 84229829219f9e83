"""Value error of every Table 3 method at its final measurement, and how much target smoothing explains.

Per method (returns_table's runs), each seed at its final measurement:
- bias = estimate (min(Q1, Q2), Q for one critic) - true value, on identical replay pairs;
- smoothing_gap = value of the policy acting with target smoothing's noise - true value: the
  smoothed target's fixed point lies this far below the true value, whether the method smooths or not;
  split into its control-cost part (smoothing_gap_ctrl, the -|a|^2 terms) and distance part;
- residual = estimate - smoothed policy's value: what smoothing leaves unexplained;
- cdq_min = min(Q1, Q2) - Q1: what clipped double Q's minimum adds on the same pairs.
Means over seeds with 95% bootstrap CIs (valuestats.smoothing_decomposition). Policy delays of the
policy_delay experiment that no Table 3 method has (d = 4) join as td3-d<d>.
"""

import numpy as np
import pandas as pd

# isort: off
from td3workflow import joblog, plotting
import matplotlib.pyplot as plt
# isort: on

from td3workflow import table_text, valueplots, valuestats

OTHER_DELAY_COLOR = "#17becf"  # td3-d4: a colour no method has
COLUMNS = ["method", "target_policy_smoothing", "clipped_double_q", "step", "estimate", "true_value"]
COLUMNS += ["true_value_smoothed"]
for name in valuestats.DECOMPOSITION:
    COLUMNS += [name, f"{name}_lo", f"{name}_hi"]
COLUMNS += ["n_seeds", "n_measured", "n_diverged"]


def with_other_delays(values, runs, delay_values, delay_runs):
    """Append policy_delay's td3 cells whose d no Table 3 cell of td3 has, as method td3-d<d>."""
    have = set(runs.loc[runs["run_method"] == "td3", "d"]) if "run_method" in runs else set()
    extra = sorted(set(delay_runs["d"]) - have)
    if not extra:
        return values, runs
    label = lambda df: df.assign(method="td3-d" + df["d"].astype(int).astype(str))  # noqa: E731
    dv, dr = delay_values[delay_values["d"].isin(extra)], delay_runs[delay_runs["d"].isin(extra)]
    return pd.concat([values, label(dv)], ignore_index=True), pd.concat([runs, label(dr)], ignore_index=True)


def table(values: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    t = valuestats.smoothing_decomposition(values, runs)
    if t.empty:
        return pd.DataFrame(columns=COLUMNS)
    t["target_policy_smoothing"] = t["method"].map(valuestats.run_flags(runs, valuestats.SMOOTHING_COLUMN))
    t["clipped_double_q"] = t["method"].map(valuestats.run_flags(runs, valuestats.CDQ_COLUMN))
    return t[COLUMNS]


def short(method: str) -> str:
    """TD3-CDQ, ...; td3-d4 -> 'TD3 d=4'."""
    if method.startswith("td3-d") and method[5:].isdigit():
        return f"TD3 d={method[5:]}"
    return plotting.METHOD_SHORT.get(method, method)


ci = table_text.ci_text


def readings(t: pd.DataFrame) -> list[str]:
    """What the numbers say about the smoothing explanation, one line each (mechanical, with numbers)."""
    rows = {r["method"]: r for _, r in t.iterrows()}
    out = []
    for m, r in rows.items():
        if not r["target_policy_smoothing"] or not np.isfinite(r["bias"]):
            continue
        text = f"{short(m)}: bias {ci(r, 'bias')};"
        text += f" the smoothing noise costs {ci(r, 'smoothing_gap')}"
        text += f" ({ci(r, 'smoothing_gap_ctrl')} of it control cost); residual {ci(r, 'residual')}"
        if np.isfinite(r["residual_lo"]):
            text += " (CI contains 0)" if r["residual_lo"] <= 0 <= r["residual_hi"] else " (CI excludes 0)"
        out.append(text + ".")
    delays = [(d, m) for d, m in ((1, "td3-dp"), (2, "td3"), (4, "td3-d4"), (8, "td3-d8")) if m in rows]
    if len(delays) > 1:
        out.append("Policy delay: bias " + ", ".join(f"d = {d} {ci(rows[m], 'bias')}" for d, m in delays) + ".")
    if "td3" in rows and np.isfinite(rows["td3"]["cdq_min"]):
        out.append(
            f"Clipped double Q's minimum on TD3's pairs: min(Q1, Q2) − Q1 = {ci(rows['td3'], 'cdq_min')}"
            f" of its bias {ci(rows['td3'], 'bias')}."
        )
    if "td3" in rows and "td3-tps" in rows:
        a, b = rows["td3"], rows["td3-tps"]
        out.append(
            f"Removing smoothing (TD3 → TD3-TPS) moves the bias by {b['bias'] - a['bias']:+.2f};"
            f" TD3's smoothing gap predicts {-a['smoothing_gap']:+.2f}."
        )
    return out


def write_tables(t: pd.DataFrame, csv: str, md: str, scale: str = "") -> None:
    lead = {
        "method": [short(m) for m in t["method"]],
        "smoothing": t["target_policy_smoothing"].map({True: "yes", False: "no"}),
        "CDQ": t["clipped_double_q"].map({True: "yes", False: "no"}),
        "estimate": t["estimate"],
        "true value": t["true_value"],
    }
    title = f"Value error of every method at its final measurement{f' (scale {scale})' if scale else ''}"
    table_text.write_decomposition(t, lead, csv, md, title, "What target smoothing explains", readings(t))


def make_figure(values: pd.DataFrame, t: pd.DataFrame, png: str, pdf: str | None = None) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.2), constrained_layout=True)
    x = np.arange(len(t))
    names = [short(m) for m in t["method"]]
    last = valuestats.last_measurements(values)
    ax = axes[0]
    for i, r in enumerate(t.itertuples()):
        color = plotting.METHOD_COLORS.get(r.method, OTHER_DELAY_COLOR)
        seeds = last[last["method"] == r.method]
        per_seed = (seeds[valuestats.ESTIMATE] - seeds[valuestats.TRUE]).astype(float)
        ax.scatter(np.full(len(per_seed), i) + 0.18, per_seed, s=9, color=color, alpha=0.5, lw=0)
        if np.isfinite(r.bias_lo):
            ax.errorbar(i, r.bias, yerr=[[r.bias - r.bias_lo], [r.bias_hi - r.bias]], fmt="o", color=color, capsize=4)
        else:
            ax.plot(i, r.bias, "o", color=color)
    ax.axhline(0, color="black", lw=0.8)
    ax.set_xticks(x, names)
    ax.set_ylabel("estimate − true value (final measurement)")
    ax.set_title("Value error per method: mean, 95% CI, seeds")
    ax = axes[1]
    series = [
        ("bias", "o", "estimate − true value"),
        ("smoothing_gap", "v", "smoothed-policy value − true value"),
        ("residual", "D", "estimate − smoothed-policy value"),
    ]
    for j, (name, marker, label) in enumerate(series):
        style = dict(fmt=marker, capsize=3, label=label, mfc="white" if j == 2 else None)
        valueplots.ci_errorbar(ax, x + (j - 1) * 0.22, t, name, **style)
    ax.set_xticks(x, names)
    valueplots.decomposition_panel(ax)
    plotting.save(fig, png, pdf)


if __name__ == "__main__":
    joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
    i, o = snakemake.input, snakemake.output  # noqa: F821
    values, runs = pd.read_csv(i.values), pd.read_csv(i.runs)
    if hasattr(i, "delay_values"):  # a Namedlist: names are attributes, `in` looks at paths
        values, runs = with_other_delays(values, runs, pd.read_csv(i.delay_values), pd.read_csv(i.delay_runs))
    t = table(values, runs)
    write_tables(t, o.csv, o.md, snakemake.config.get("scale", ""))  # noqa: F821
    make_figure(values, t, o.png, o.pdf)
