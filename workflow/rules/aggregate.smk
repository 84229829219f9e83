# Aggregation: run folders become tidy tables (a run's final evaluation is its own job, beside it).
# One set of tables per experiment, so that a figure depends only on the runs it shows (targeted
# rebuilds stay small).


wildcard_constraints:
    experiment="|".join(CELLS),


# Seconds per experiment: on a cluster it runs on the submitting host, not as a job of its own.
localrules:
    aggregate,


# With tables_from (e.g. the shipped docs/results/verify/tables), the runs those tables hold are read
# from them and only the others from their run folders (shipped_runs.py): with every run shipped,
# the tables are copied and every exhibit rebuilds from them, training nothing. A run that another
# experiment's shipped tables hold is read from those.
rule aggregate:
    input:
        runs=lambda wildcards: PLAN.run_files(wildcards.experiment, env_of(wildcards)),
        shipped=lambda wildcards: PLAN.aggregation_tables(wildcards.experiment, env_of(wildcards)),
    output:
        evaluations="results/tables/{envdir}{experiment}_evaluations.csv",
        values="results/tables/{envdir}{experiment}_values.csv",
        runs="results/tables/{envdir}{experiment}_runs.csv",
        final="results/tables/{envdir}{experiment}_final.csv",
    log:
        "results/logs/aggregate/{envdir}{experiment}.log",
    conda:
        "../envs/td3.yaml"
    params:
        # The experiment's cells: method as the figure names it, the run serving it, shipped or not.
        cells=lambda wildcards: PLAN.cell_rows(wildcards.experiment, env_of(wildcards)),
        shipped=lambda wildcards: PLAN.shipped_tables(wildcards.experiment, env_of(wildcards)),
    script:
        "../scripts/aggregate_runs.py"
