"""Value findings: per experiment x method x tau at the final measurement, and the paper's claims.

Table columns (valuestats.findings): estimate = mean over seeds of min(Q1, Q2) on the true-value
pairs (Q for a single critic), estimate_q1, true_value, bias = estimate - true_value (bias_q1
with Q1), bias_std, n_seeds, n_measured, n_overestimating, n_diverged. The markdown adds a
mechanical verdict on each of the study's findings (the claims registry, claims.CLAIMS), with the
numbers it rests on, at every step the runs measured (a claim that holds at the last measurement only
says so): the overestimation experiment's bias by step, TD3 against OurDDPG paired by seed
(valuestats.paired_bias_by_step), and whether each fixed-policy critic has settled
(valuestats.settling). The steps table (value_findings_steps.csv) holds the overestimation bias by
step and the paired differences.
"""

import pandas as pd

from td3workflow import claims, joblog, table_text, valuestats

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


def evidence(values: pd.DataFrame, runs: pd.DataFrame) -> dict:
    """What the claims read beyond the table (claims.Evidence), for the experiments and methods their
    entries name: the step claims' bias by step, the paired claim's difference, the fixed policy's trends."""
    (steps,) = {c.experiment for c in claims.reading(claims.at_every_step)}
    (paired,) = claims.reading(claims.paired_at_every_step)
    (fixed,) = {c.experiment for c in claims.reading(claims.converges_for_every_tau)}
    return {
        "by_step": valuestats.mean_bias_by_step(values, steps),
        "paired": valuestats.paired_bias_by_step(values, runs, paired.experiment, *paired.methods),
        "settled": valuestats.settling(values[values["experiment"] == fixed]),
    }


def verdicts(t: pd.DataFrame, by_step: pd.DataFrame | None = None, paired=None, settled=None) -> list[str]:
    """One line per finding of the study (claims.CLAIMS, in order): holds / does not hold / not measured,
    with numbers. by_step, paired, settled: as evidence() computes them (each optional: without them the
    final measurement alone is read)."""
    ev = claims.Evidence(t, by_step, paired, settled)
    return [line for claim in claims.CLAIMS for line in claim.sentences(ev)]


def steps_table(by_step: pd.DataFrame, paired: pd.DataFrame) -> pd.DataFrame:
    """The step claims' experiment by step: each method's bias, then the paired claim's a − b paired by seed."""
    (claim,) = claims.reading(claims.paired_at_every_step)
    label = " - ".join(claim.methods) + " (paired)"  # td3 - ourddpg (paired)
    p = paired.rename(columns={"diff": "bias", "diff_lo": "bias_lo", "diff_hi": "bias_hi", "n": "n_measured"}).assign(
        method=label
    )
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
    text = table_text.to_markdown(show, float_format="{:.3g}")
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
        steps_csv=o.value_findings_steps_csv,
        **evidence(every_value, every_run),
    )
