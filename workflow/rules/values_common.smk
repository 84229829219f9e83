# Helpers of workflow/rules/values.smk (kept apart from the rules, as snakemake --lint asks).

VALUE_CODE = PLOT_CODE + [os.path.join(SCRIPTS, f) for f in ("valuestats.py", "valueplots.py")]
VALUE_TABLE_CODE = TABLE_CODE + [os.path.join(SCRIPTS, "valuestats.py")]
# The value-error decomposition exhibits draw and tabulate.
DECOMPOSITION_CODE = sorted(set(VALUE_CODE + VALUE_TABLE_CODE))


def value_tables(experiment, kinds=("values", "runs")):
    return {k: tables(experiment)[k] for k in kinds}


# Experiments summarised by the findings table (those enabled).
FINDINGS_EXPERIMENTS = [e for e in ("overestimation", "target_fixed_policy", "target_learned_policy") if enabled(e)]


def findings_experiments(wildcards):
    """Those of the job's task (a task may have some of them and not others)."""
    return [e for e in FINDINGS_EXPERIMENTS if enabled(e, env_of(wildcards))]


def value_error_inputs(wildcards):
    """returns_table's value tables, and policy_delay's where the task has it (its other delays,
    d = 4, join the value error table as td3-d4)."""
    env = env_of(wildcards)
    inputs = {k: tables("returns_table", env)[k] for k in ("values", "runs")}
    if enabled("policy_delay", env):
        inputs.update(
            delay_values=tables("policy_delay", env)["values"], delay_runs=tables("policy_delay", env)["runs"]
        )
    return inputs
