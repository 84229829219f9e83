# Training: one job per run, named by its parameters (study_grid.Run.dir).
#
# Declared outputs are the run's final files, never its directory and never checkpoint.pt:
# when a job is killed, snakemake deletes only these (incomplete) files, the checkpoint stays,
# and the rerun (--rerun-incomplete, set in the default profile) resumes from it.

RUN = "{method}/tau{tau}_d{d}/steps{steps}/seed{seed}"


wildcard_constraints:
    method="|".join(study_grid.METHOD_ORDER),
    tau=r"[0-9.]+",
    d=r"\d+",
    steps=r"\d+",
    seed=r"\d+",


rule train:
    output:
        evaluations=f"results/runs/{RUN}/evaluations.csv",
        values=f"results/runs/{RUN}/values.csv",
        run_json=f"results/runs/{RUN}/run.json",
        actor=f"results/runs/{RUN}/actor.pt",
        critic=f"results/runs/{RUN}/critic.pt",
    log:
        f"results/logs/train/{RUN}.log",
    benchmark:
        f"results/benchmarks/train/{RUN}.tsv"
    conda:
        "../envs/td3.yaml"
    threads: 1
    resources:
        runtime=lambda wildcards: train_runtime_min(int(wildcards.steps)),
        # torch + replay buffer (capacity min(steps, 1e6)) with physics states.
        mem_mb=lambda wildcards: 1500 + int(wildcards.steps) // 500,
    params:
        out=lambda wildcards, output: os.path.dirname(output.run_json),
        eval_every=SETTINGS["eval_every"],
        measure_every=SETTINGS["measurement"]["measure_every"],
        extra=train_extra_args,
        device=config["device"],
    shell:
        # >> keeps the log of an interrupted attempt above the resumed one.
        "python -m td3core train --method {wildcards.method} --seed {wildcards.seed}"
        " --out {params.out} --total-steps {wildcards.steps}"
        " --tau {wildcards.tau} --policy-delay {wildcards.d}"
        " --eval-every {params.eval_every} --measure-every {params.measure_every}"
        " {params.extra} --threads {threads} --device {params.device} >> {log} 2>&1"
