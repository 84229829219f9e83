# Figures and Table 3: one rule per exhibit, each reading only the tidy tables of
# its own experiment. Shared code (plotting.py, studystats.py, ...) is an input, so changing it
# reruns these rules and nothing upstream. `rule all`'s list of them: EXHIBITS in common.smk.


# Seconds each: on a cluster they run on the submitting host, not as jobs of their own.
localrules:
    fig6_policy_delay,
    table3_returns,
    table3_extended,
    poi_pairwise,
    reference_comparison,


# The curve figures that differ only in their experiment, title and published references: one
# script, workflow/scripts/fig_curves.py, one generated rule each (named after the figure).
CURVE_FIGURES = {  # figure: (experiment, title before " on <task>", published algorithms overlaid)
    "fig7_learning_curve": ("learning_curve", "Learning curve of TD3", ["td3"]),
    "fig8_ablations": ("ablations", "TD3 and its ablations", ["td3"]),
    "fig9_ddpg": ("ddpg_baseline", "TD3 against DDPG", ["td3", "ddpg"]),
}

for _figure, (_experiment, _title, _algorithms) in CURVE_FIGURES.items():

    rule:
        name:
            _figure
        input:
            **curve_figure_rule_input(_experiment),
        output:
            **figure(_figure, "Learning curves"),
        log:
            f"results/logs/figures/{{envdir}}{_figure}.log",
        localrule: True
        conda:
            "../envs/td3.yaml"
        params:
            title=_title,
            reference_algorithms=_algorithms,
        script:
            "../scripts/fig_curves.py"


rule fig6_policy_delay:
    input:
        **curve_figure_rule_input("policy_delay"),
    output:
        **figure("fig6_policy_delay", "Learning curves"),
    log:
        "results/logs/figures/{envdir}fig6_policy_delay.log",
    conda:
        "../envs/td3.yaml"
    script:
        "../scripts/fig6_policy_delay.py"


rule table3_returns:
    input:
        evaluations=tables("returns_table")["evaluations"],
        code=TABLE_CODE,
    output:
        csv=report(
            "results/tables/{envdir}table3_returns.csv",
            caption="../report/table3_returns.rst",
            category="Tables",
        ),
        md="results/tables/{envdir}table3_returns.md",
    log:
        "results/logs/tables/{envdir}table3_returns.log",
    conda:
        "../envs/td3.yaml"
    params:
        extended=False,
    script:
        "../scripts/table3_returns.py"


rule table3_extended:
    input:
        evaluations=tables("returns_table")["evaluations"],
        code=TABLE_CODE,
    output:
        csv=report(
            "results/tables/{envdir}table3_extended.csv",
            caption="../report/table3_extended.rst",
            category="Tables",
        ),
        md="results/tables/{envdir}table3_extended.md",
    log:
        "results/logs/tables/{envdir}table3_extended.log",
    conda:
        "../envs/td3.yaml"
    params:
        extended=True,
    script:
        "../scripts/table3_returns.py"


rule poi_pairwise:
    input:
        evaluations=tables("returns_table")["evaluations"],
        code=PLOT_CODE + TABLE_CODE,
    output:
        **figure("poi_pairwise", "Comparisons"),
        csv=report(
            "results/tables/{envdir}poi_pairwise.csv",
            caption="../report/poi_pairwise_table.rst",
            category="Comparisons",
        ),
    log:
        "results/logs/figures/{envdir}poi_pairwise.log",
    conda:
        "../envs/td3.yaml"
    script:
        "../scripts/fig_poi_pairwise.py"


rule reference_comparison:
    input:
        evaluations=reference_curves,
        references=lambda wildcards: references_for(env_of(wildcards)),
        code=TABLE_CODE,
    output:
        csv=report(
            "results/tables/{envdir}reference_comparison.csv",
            caption="../report/reference_comparison.rst",
            category="Comparisons",
        ),
        md="results/tables/{envdir}reference_comparison.md",
    log:
        "results/logs/tables/{envdir}reference_comparison.log",
    conda:
        "../envs/td3.yaml"
    params:
        steps=SETTINGS["reference_steps"],
    script:
        "../scripts/table_reference_comparison.py"
