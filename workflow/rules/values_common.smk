# Helpers of workflow/rules/values.smk (kept apart from the rules, as snakemake --lint asks).

VALUE_CODE = PLOT_CODE + [os.path.join(SCRIPTS, f) for f in ("valuestats.py", "valueplots.py")]
VALUE_TABLE_CODE = TABLE_CODE + [os.path.join(SCRIPTS, "valuestats.py")]


# Critic-only run folder -> folder of the run whose final actor it is trained towards.
FIXED_ACTORS = {
    m.run.dir: m.actor_from.dir
    for name in study_grid.experiment_names(config, kind="fixed_policy", enabled_only=False)
    for m in MEMBERS[name]
}
FIXED_RUN = "fixed-{method}/tau{tau}_d{d}/steps{steps}/seed{seed}"


def fixed_actor_run(wildcards):
    run_dir = f"results/runs/{FIXED_RUN}".format(**wildcards)
    if run_dir not in FIXED_ACTORS:
        raise WorkflowError(f"{run_dir} is not a run of a fixed_policy experiment at this scale")
    return FIXED_ACTORS[run_dir]


def fixed_policy_extra_args(wildcards, input):
    """train_extra_args, plus the fixed actor (train_fixed_policy's input)."""
    return f"{train_extra_args(wildcards)} --fixed-actor {input.actor}"


def value_tables(experiment, kinds=("values", "runs")):
    return {k: tables(experiment)[k] for k in kinds}
