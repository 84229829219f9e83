# Helpers of workflow/rules/values.smk (kept apart from the rules, as snakemake --lint asks).

VALUE_CODE = PLOT_CODE + [os.path.join(SCRIPTS, f) for f in ("valuestats.py", "valueplots.py")]
VALUE_TABLE_CODE = TABLE_CODE + [os.path.join(SCRIPTS, "valuestats.py")]


def value_tables(experiment, kinds=("values", "runs")):
    return {k: tables(experiment)[k] for k in kinds}


# Experiments summarised by the findings table (those enabled).
FINDINGS_EXPERIMENTS = [e for e in ("overestimation", "target_fixed_policy", "target_learned_policy") if enabled(e)]


def findings_experiments(wildcards):
    """Those of the job's task (a task may have some of them and not others)."""
    return [e for e in FINDINGS_EXPERIMENTS if enabled(e, env_of(wildcards))]
