"""Probability of improvement of TD3 over each ablation and DDPG (rliable), with bootstrap CIs.

PoI = P(final score of a random TD3 seed > that of a random seed of the other method), final
score = mean of a seed's last 10 evaluations; 95% CI by bootstrap over seeds of both groups.
"""

import pandas as pd

import comparison_tables
import joblog
import plotting

joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
ev = pd.read_csv(snakemake.input.evaluations)  # noqa: F821
poi = comparison_tables.pairwise_poi(ev[["method", "seed", "step", "mean_return"]], "td3", k=10)
poi.to_csv(snakemake.output.csv, index=False)  # noqa: F821

fig, ax = plotting.plt.subplots(figsize=(6.0, 1.2 + 0.45 * len(poi)), constrained_layout=True)
y = range(len(poi))
for i, row in poi.iterrows():
    color = plotting.METHOD_COLORS.get(row["method_b"])
    ax.errorbar(
        row["poi"], i, xerr=[[row["poi"] - row["lo"]], [row["hi"] - row["poi"]]], fmt="o", color=color, capsize=4
    )
ax.axvline(0.5, color="grey", ls=":", lw=1)
ax.set_yticks(list(y), [f"TD3 > {plotting.METHOD_SHORT.get(m, m)}" for m in poi["method_b"]])
ax.set_xlim(-0.03, 1.03)
ax.invert_yaxis()
ax.set_xlabel("probability of improvement (95% bootstrap CI)")
ax.set_title("P(TD3 ends above the other method), per seed pair")
plotting.save(fig, snakemake.output.png, snakemake.output.pdf)  # noqa: F821
