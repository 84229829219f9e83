"""Figure 9: TD3 settings against the DDPG baselines (DDPG paper settings and OurDDPG)."""

import sys

import pandas as pd

import plotting
import references

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 (snakemake script)
ev = pd.read_csv(snakemake.input.evaluations)  # noqa: F821
task = plotting.task_of(snakemake.output.png)  # noqa: F821
refs = references.load_references(snakemake.input.references)  # noqa: F821
methods = list(dict.fromkeys(ev["method"]))
fig, ax = plotting.curve_figure(
    ev,
    plotting.method_groups(ev, methods),
    f"TD3 against DDPG on {task}",
    refs,
    ("td3", "ddpg"),
)
plotting.save(fig, snakemake.output.png, snakemake.output.pdf)  # noqa: F821
