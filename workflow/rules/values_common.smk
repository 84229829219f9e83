# Helpers of workflow/rules/values.smk (kept apart from the rules, as snakemake --lint asks).

VALUE_CODE = PLOT_CODE + [os.path.join(SCRIPTS, f) for f in ("valuestats.py", "valueplots.py")]
VALUE_TABLE_CODE = TABLE_CODE + [os.path.join(SCRIPTS, "valuestats.py")]


def value_tables(experiment, kinds=("values", "runs")):
    return {k: tables(experiment)[k] for k in kinds}
