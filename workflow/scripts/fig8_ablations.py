"""Figure 8: TD3 against TD3 without each of its components (CDQ, DP, TPS)."""

import sys

import pandas as pd

import plotting
import references

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 (snakemake script)
ev = pd.read_csv(snakemake.input.evaluations)  # noqa: F821
task = plotting.task_of(snakemake.output.png)  # noqa: F821
refs = references.load_references(snakemake.input.references)  # noqa: F821
methods = list(dict.fromkeys(ev["method"]))  # the experiment's order
fig, ax = plotting.curve_figure(
    ev,
    plotting.method_groups(ev, methods),
    f"TD3 and its ablations on {task}",
    refs,
    ("td3",),
)
plotting.save(fig, snakemake.output.png, snakemake.output.pdf)  # noqa: F821
