# Value-estimation exhibits (issue 4): the study's Figures 3-5, the d x tau grid and the value
# findings table. Every training run measures its value estimate and true value
# (scales.*.measurement in config.yaml), so these rules only read the aggregated tables; the
# one exception is the fixed-policy experiment, whose critic-only runs are trained here.
#
#   fig3_overestimation         overestimation        TD3 and OurDDPG, estimate vs true value
#   fig4_target_fixed_policy    target_fixed_policy   critic-only, fixed TD3 actor, per tau
#   fig5_target_learned_policy  target_learned_policy OurDDPG per tau, divergence marked
#   fig_delay_tau_grid          delay_tau_grid        heat maps + results/tables/table_delay_tau_grid
#   value_findings              the three above       results/tables/value_findings.{csv,md}

include: "values_common.smk"


rule train_fixed_policy:
    # As rule train (same scale settings and measurement), with --fixed-actor: the actor (and its
    # target) is the source run's final actor and never updates; only the critics learn.
    input:
        actor=lambda wildcards: f"{fixed_actor_run(wildcards)}/actor.pt",
        source_run_json=lambda wildcards: f"{fixed_actor_run(wildcards)}/run.json",
    output:
        evaluations=f"results/runs/{FIXED_RUN}/evaluations.csv",
        values=f"results/runs/{FIXED_RUN}/values.csv",
        run_json=f"results/runs/{FIXED_RUN}/run.json",
        actor=f"results/runs/{FIXED_RUN}/actor.pt",
        critic=f"results/runs/{FIXED_RUN}/critic.pt",
    log:
        f"results/logs/train/{FIXED_RUN}.log",
    benchmark:
        f"results/benchmarks/train/{FIXED_RUN}.tsv"
    params:
        out=lambda wildcards, output: os.path.dirname(output.run_json),
        eval_every=SETTINGS["eval_every"],
        measure_every=SETTINGS["measurement"]["measure_every"],
        extra=train_extra_args,
        device=config["device"],
    threads: 1
    conda:
        "../envs/td3.yaml"
    resources:
        runtime=lambda wildcards: train_runtime_min(int(wildcards.steps)),
        mem_mb=lambda wildcards: 1500 + int(wildcards.steps) // 500,
    shell:
        "python -m td3core train --method {wildcards.method} --seed {wildcards.seed}"
        " --out {params.out} --total-steps {wildcards.steps}"
        " --tau {wildcards.tau} --policy-delay {wildcards.d} --fixed-actor {input.actor}"
        " --eval-every {params.eval_every} --measure-every {params.measure_every}"
        " {params.extra} --threads {threads} --device {params.device} >> {log} 2>&1"


rule fig3_overestimation:
    input:
        **value_tables("overestimation"),
        code=VALUE_CODE,
    output:
        **figure("fig3_overestimation", "Value estimates"),
    conda:
        "../envs/td3.yaml"
    log:
        "results/logs/figures/fig3_overestimation.log",
    script:
        "../scripts/fig3_overestimation.py"


rule fig4_target_fixed_policy:
    input:
        **value_tables("target_fixed_policy"),
        code=VALUE_CODE,
    output:
        **figure("fig4_target_fixed_policy", "Value estimates"),
    conda:
        "../envs/td3.yaml"
    log:
        "results/logs/figures/fig4_target_fixed_policy.log",
    script:
        "../scripts/fig4_target_fixed_policy.py"


rule fig5_target_learned_policy:
    input:
        **value_tables("target_learned_policy"),
        code=VALUE_CODE,
    output:
        **figure("fig5_target_learned_policy", "Value estimates"),
    conda:
        "../envs/td3.yaml"
    log:
        "results/logs/figures/fig5_target_learned_policy.log",
    script:
        "../scripts/fig5_target_learned_policy.py"


rule fig_delay_tau_grid:
    input:
        **value_tables("delay_tau_grid", ("evaluations", "values", "runs")),
        code=VALUE_CODE + VALUE_TABLE_CODE,
    output:
        **figure("fig_delay_tau_grid", "Value estimates"),
        csv=report(
            "results/tables/table_delay_tau_grid.csv",
            caption="../report/table_delay_tau_grid.rst",
            category="Value estimates",
        ),
        md="results/tables/table_delay_tau_grid.md",
    conda:
        "../envs/td3.yaml"
    log:
        "results/logs/figures/fig_delay_tau_grid.log",
    script:
        "../scripts/fig_delay_tau_grid.py"


# Experiments summarised by the findings table (those enabled).
FINDINGS_EXPERIMENTS = [
    e
    for e in ("overestimation", "target_fixed_policy", "target_learned_policy")
    if value_enabled(e)
]


rule value_findings:
    input:
        values=[tables(e)["values"] for e in FINDINGS_EXPERIMENTS],
        runs=[tables(e)["runs"] for e in FINDINGS_EXPERIMENTS],
        code=VALUE_TABLE_CODE,
    output:
        csv=report(
            "results/tables/value_findings.csv",
            caption="../report/value_findings.rst",
            category="Value estimates",
        ),
        md="results/tables/value_findings.md",
    conda:
        "../envs/td3.yaml"
    log:
        "results/logs/tables/value_findings.log",
    script:
        "../scripts/table_value_findings.py"


VALUE_FIGURES = {
    "fig3_overestimation": "overestimation",
    "fig4_target_fixed_policy": "target_fixed_policy",
    "fig5_target_learned_policy": "target_learned_policy",
    "fig_delay_tau_grid": "delay_tau_grid",
}
ALL_TARGETS += [
    f"results/figures/{name}.{ext}"
    for name, exp in VALUE_FIGURES.items()
    if value_enabled(exp)
    for ext in ("png", "pdf")
]
ALL_TARGETS += (
    [f"results/tables/table_delay_tau_grid.{ext}" for ext in ("csv", "md")]
    if value_enabled("delay_tau_grid")
    else []
)
ALL_TARGETS += (
    [f"results/tables/value_findings.{ext}" for ext in ("csv", "md")]
    if FINDINGS_EXPERIMENTS
    else []
)
# The fixed-policy experiment's own tidy tables (common.smk lists kind: train only).
ALL_TARGETS += [
    tables(e)[k]
    for e in study_grid.experiment_names(config, kind="fixed_policy")
    for k in ("evaluations", "values", "runs")
]
