"""Figure 6: TD3 with policy delay d in {1, 2, 4} (tau = 0.005)."""

import pandas as pd

from td3workflow import joblog, plotting, references

joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
ev = pd.read_csv(snakemake.input.evaluations)  # noqa: F821
task = plotting.task_of(snakemake.output.png)  # noqa: F821
refs = references.load_references(snakemake.input.references)  # noqa: F821
groups = []
for d in sorted(ev["d"].unique()):
    note = " (no delay)" if d == 1 else " (TD3 default)" if d == 2 else ""
    groups.append((f"d = {d}{note}", plotting.DELAY_COLORS.get(int(d)), ev["d"] == d))
fig, ax = plotting.curve_figure(ev, groups, f"TD3 policy delay d on {task}", refs, ("td3",))
plotting.save(fig, snakemake.output.png, snakemake.output.pdf)  # noqa: F821
