"""Figures 7-9: the experiment's methods over seeds (its order), the published curves overlaid.

The registry (workflow/td3workflow/exhibits.py, _curve_figure) gives the title and which published
algorithms to overlay: Figure 7 TD3's learning curve, Figure 8 TD3 against its ablations (CDQ,
DP, TPS), Figure 9 TD3 settings against the DDPG baselines.
"""

import pandas as pd

from td3workflow import joblog, plotting, references, study_paths

joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
ev = pd.read_csv(snakemake.input.evaluations)  # noqa: F821
task = plotting.task_of(snakemake.output.png)  # noqa: F821
refs = references.load_references(snakemake.input.references)  # noqa: F821
methods = list(dict.fromkeys(ev["method"]))  # the experiment's order
# The study's reported numbers are Reacher-v2's, at 0.5M steps: drawn on Reacher only.
marks = [
    (
        f"the study's Table 3, {plotting.METHOD_SHORT[m]}: {references.STUDY_TABLE3[m]} (Reacher-v2, 0.5M)",
        references.STUDY_TABLE3[m],
    )
    for m in snakemake.params.study_marks  # noqa: F821
    if study_paths.is_reacher(task) and m in methods
]
fig, ax = plotting.curve_figure(
    ev,
    plotting.method_groups(ev, methods),
    f"{snakemake.params.title} on {task}",  # noqa: F821
    refs,
    tuple(snakemake.params.reference_algorithms),  # noqa: F821
    marks=marks,
)
plotting.save(fig, snakemake.output.png, snakemake.output.pdf)  # noqa: F821
