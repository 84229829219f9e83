# Aggregation: the only reader of run folders. One set of tidy tables per experiment, so that a
# figure depends only on the runs it shows (targeted rebuilds stay small).


wildcard_constraints:
    experiment="|".join(MEMBERS),


# Seconds per experiment: on a cluster it runs on the submitting host, not as a job of its own.
if TABLES_FROM:

    localrules:
        shipped_tables,

    # The tidy tables come from a folder (config tables_from), e.g. the shipped
    # docs/results/verify/tables: every exhibit rebuilds from them and nothing trains.
    rule shipped_tables:
        input:
            os.path.join(TABLES_FROM, "{envdir}{experiment}_{kind}.csv"),
        output:
            "results/tables/{envdir}{experiment}_{kind}.csv",
        log:
            "results/logs/aggregate/{envdir}{experiment}_{kind}.log",
        wildcard_constraints:
            kind="evaluations|values|runs",
        shell:
            "cp {input} {output} 2> {log}"

else:

    localrules:
        aggregate,

    rule aggregate:
        input:
            lambda wildcards: member_files(wildcards.experiment, env_of(wildcards)),
        output:
            evaluations="results/tables/{envdir}{experiment}_evaluations.csv",
            values="results/tables/{envdir}{experiment}_values.csv",
            runs="results/tables/{envdir}{experiment}_runs.csv",
        log:
            "results/logs/aggregate/{envdir}{experiment}.log",
        conda:
            "../envs/td3.yaml"
        params:
            # The experiment's cells: method as the figure names it, and the run serving it.
            members=lambda wildcards: [m.row() for m in MEMBERS[wildcards.experiment] if m.env == env_of(wildcards)],
        script:
            "../scripts/aggregate_runs.py"
