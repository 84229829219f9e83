# Value-estimation exhibits (issue 4): the study's Figures 3-5, the d x tau grid and the value
# findings table. Every training run measures its value estimate and true value
# (scales.*.measurement in config.yaml), so these rules only read the aggregated tables; the
# one exception is the fixed-policy experiment, whose critic-only runs are trained as groups of
# their own in train.smk (with the source runs' actors as input).
#
#   fig3_overestimation         overestimation        TD3 and OurDDPG, estimate vs true value
#   fig4_target_fixed_policy    target_fixed_policy   critic-only, fixed TD3 actor, per tau
#   fig5_target_learned_policy  target_learned_policy OurDDPG per tau, divergence marked
#   fig_delay_tau_grid          delay_tau_grid        heat maps + results/tables/table_delay_tau_grid
#   value_findings              the three above       results/tables/value_findings.{csv,md}
#   value_error_methods         returns_table         every Table 3 method's value error, and what
#                                                     target smoothing's noise explains of it
#   smoothing_noise             smoothing_noise       the same decomposition against the noise sigma


include: "values_common.smk"


# Seconds each: on a cluster they run on the submitting host, not as jobs of their own.
localrules:
    fig_delay_tau_grid,
    value_findings,
    value_error_methods,
    smoothing_noise,


# Figures 3-5 read one experiment's value tables each, drawn by the script named after the figure.
VALUE_FIGURES = {
    "fig3_overestimation": "overestimation",
    "fig4_target_fixed_policy": "target_fixed_policy",
    "fig5_target_learned_policy": "target_learned_policy",
}

for _figure, _experiment in VALUE_FIGURES.items():

    rule:
        name:
            _figure
        input:
            **value_tables(_experiment),
            code=VALUE_CODE,
        output:
            **figure(_figure, "Value estimates"),
        log:
            f"results/logs/figures/{{envdir}}{_figure}.log",
        localrule: True
        conda:
            "../envs/td3.yaml"
        params:
            # The script path is read when the job runs (the loop has moved on): from params.
            figure=_figure,
        script:
            "../scripts/{params.figure}.py"


rule fig_delay_tau_grid:
    input:
        **value_tables("delay_tau_grid", ("evaluations", "values", "runs")),
        code=VALUE_CODE + VALUE_TABLE_CODE,
    output:
        **figure("fig_delay_tau_grid", "Value estimates"),
        csv=report(
            "results/tables/{envdir}table_delay_tau_grid.csv",
            caption="../report/table_delay_tau_grid.rst",
            category="Value estimates",
        ),
        md="results/tables/{envdir}table_delay_tau_grid.md",
    log:
        "results/logs/figures/{envdir}fig_delay_tau_grid.log",
    conda:
        "../envs/td3.yaml"
    script:
        "../scripts/fig_delay_tau_grid.py"


rule value_findings:
    input:
        values=lambda wildcards: [tables(e, env_of(wildcards))["values"] for e in findings_experiments(wildcards)],
        runs=lambda wildcards: [tables(e, env_of(wildcards))["runs"] for e in findings_experiments(wildcards)],
        code=VALUE_TABLE_CODE,
    output:
        csv=report(
            "results/tables/{envdir}value_findings.csv",
            caption="../report/value_findings.rst",
            category="Value estimates",
        ),
        md="results/tables/{envdir}value_findings.md",
    log:
        "results/logs/tables/{envdir}value_findings.log",
    conda:
        "../envs/td3.yaml"
    script:
        "../scripts/table_value_findings.py"


rule value_error_methods:
    input:
        unpack(value_error_inputs),
        code=DECOMPOSITION_CODE,
    output:
        **figure("fig_value_error_methods", "Value estimates"),
        csv=report(
            "results/tables/{envdir}table_value_error_methods.csv",
            caption="../report/table_value_error_methods.rst",
            category="Value estimates",
        ),
        md="results/tables/{envdir}table_value_error_methods.md",
    log:
        "results/logs/figures/{envdir}fig_value_error_methods.log",
    conda:
        "../envs/td3.yaml"
    script:
        "../scripts/fig_value_error_methods.py"


rule smoothing_noise:
    input:
        **value_tables("smoothing_noise"),
        code=DECOMPOSITION_CODE,
    output:
        **figure("fig_smoothing_noise", "Value estimates"),
        csv=report(
            "results/tables/{envdir}table_smoothing_noise.csv",
            caption="../report/table_smoothing_noise.rst",
            category="Value estimates",
        ),
        md="results/tables/{envdir}table_smoothing_noise.md",
    log:
        "results/logs/figures/{envdir}fig_smoothing_noise.log",
    conda:
        "../envs/td3.yaml"
    script:
        "../scripts/fig_smoothing_noise.py"
