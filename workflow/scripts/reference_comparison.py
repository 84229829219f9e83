"""Our TD3/DDPG/OurDDPG against the published curves at fixed steps (mean ± std over seeds).

Rows appear only where every one of our seeds reached the step (scales below paper compare at
their own, earlier steps: config scales.<scale>.reference_steps).
"""

import sys

import pandas as pd

from td3workflow import comparison_tables, joblog, references, table_text

joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
ev = pd.read_csv(snakemake.input.evaluations)  # noqa: F821
refs = references.load_references(snakemake.input.references)  # noqa: F821
table = comparison_tables.reference_comparison(
    ev[["method", "seed", "step", "mean_return"]], refs, steps=tuple(snakemake.params.reference_steps)
)  # noqa: F821
table.to_csv(snakemake.output.csv, index=False)  # noqa: F821
table_text.to_markdown(table, snakemake.output.md)  # noqa: F821
if table.empty:
    print("no step of", snakemake.params.reference_steps, "was reached by all seeds", file=sys.stderr)  # noqa: F821
