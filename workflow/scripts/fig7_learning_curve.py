"""Figure 7: learning curve of TD3 over seeds, with the published TD3 curves overlaid."""

import sys

import pandas as pd

import plotting
import references

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 (snakemake script)
ev = pd.read_csv(snakemake.input.evaluations)  # noqa: F821
task = plotting.task_of(snakemake.output.png)  # noqa: F821
refs = references.load_references(snakemake.input.references)  # noqa: F821
fig, ax = plotting.curve_figure(
    ev,
    plotting.method_groups(ev, ["td3"]),
    f"Learning curve of TD3 on {task}",
    refs,
    ("td3",),
)
plotting.save(fig, snakemake.output.png, snakemake.output.pdf)  # noqa: F821
