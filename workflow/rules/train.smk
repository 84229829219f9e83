# Training: one job per group, the runs of one configuration that differ only in seed
# (study_grid.RunGroup; at most scales.<scale>.group_seeds of them), trained in one process by
# `python -m td3core train --seeds ...`. A run stays the unit of results: each member writes its
# own folder (study_grid.Run.dir), and the outputs of a group's job are its members' files.
#
# One rule per group, generated below: a group's outputs are a list of concrete files, which a
# wildcard pattern cannot express. Fixed-policy groups (critic-only runs towards the final actors
# of a source experiment, Figure 4) are groups too, with their members' actors as input.
#
# Outputs are marked update(): snakemake does not delete them before the job runs. So when one
# run's files are deleted, the group's job reruns and the command skips every member whose
# folder already holds this configuration's finished run: only the deleted run trains, and no
# other file is touched. (A finished run of other hyper-parameters is an error naming them, and
# a run whose fixed actor has changed since is trained again.) Declared outputs are never the
# group's checkpoint: when a job is killed, the rerun (--rerun-incomplete, in the default
# profile) resumes from it.


for _group in GROUPS:

    rule:
        name:
            _group.rule_name
        input:
            [f"{a}/{f}" for a in group_values(train_jobs.source_actors, _group) for f in ("actor.pt", "run.json")],
        output:
            [update(f) for f in _group.files()],
        log:
            f"results/logs/train/{_group.id}.log",
        benchmark:
            f"results/benchmarks/train/{_group.id}.tsv"
        priority: PART_PRIORITY.get(_group.rule_name, 0)
        conda:
            "../envs/td3.yaml"
        threads: 1
        resources:
            runtime=train_jobs.runtime_min(_group),
            mem_mb=train_jobs.mem_mb(_group),
        params:
            **group_values(train_jobs.params, _group),
        shell:
            "python -m td3core train --method {params.method} --seeds {params.seeds}"
            " --out {params.out} --total-steps {params.steps}"
            " --tau {params.tau} --policy-delay {params.d}{params.fixed_actor}"
            " --eval-every {params.eval_every} --measure-every {params.measure_every} --measure-final true"
            " {params.extra} --threads {threads} --device {params.device} > {log} 2>&1"
