# Figures and Table 3: one rule and one script per exhibit, each reading only the tidy tables of
# its own experiment. Shared code (plotting.py, studystats.py, ...) is an input, so changing it
# reruns these rules and nothing upstream.


rule fig7_learning_curve:
    input:
        **curve_figure_rule_input("learning_curve"),
    output:
        **figure("fig7_learning_curve", "Learning curves"),
    params:
        reference_dir=lambda wildcards, input: os.path.dirname(input.references[0]),
    conda:
        "../envs/td3.yaml"
    log:
        "results/logs/figures/fig7_learning_curve.log",
    script:
        "../scripts/fig7_learning_curve.py"


rule fig8_ablations:
    input:
        **curve_figure_rule_input("ablations"),
    output:
        **figure("fig8_ablations", "Learning curves"),
    params:
        reference_dir=lambda wildcards, input: os.path.dirname(input.references[0]),
    conda:
        "../envs/td3.yaml"
    log:
        "results/logs/figures/fig8_ablations.log",
    script:
        "../scripts/fig8_ablations.py"


rule fig9_ddpg:
    input:
        **curve_figure_rule_input("ddpg_baseline"),
    output:
        **figure("fig9_ddpg", "Learning curves"),
    params:
        reference_dir=lambda wildcards, input: os.path.dirname(input.references[0]),
    conda:
        "../envs/td3.yaml"
    log:
        "results/logs/figures/fig9_ddpg.log",
    script:
        "../scripts/fig9_ddpg.py"


rule fig6_policy_delay:
    input:
        **curve_figure_rule_input("policy_delay"),
    output:
        **figure("fig6_policy_delay", "Learning curves"),
    params:
        reference_dir=lambda wildcards, input: os.path.dirname(input.references[0]),
    conda:
        "../envs/td3.yaml"
    log:
        "results/logs/figures/fig6_policy_delay.log",
    script:
        "../scripts/fig6_policy_delay.py"


rule table3_returns:
    input:
        evaluations=tables("returns_table")["evaluations"],
        code=TABLE_CODE,
    output:
        csv=report(
            "results/tables/table3_returns.csv",
            caption="../report/table3_returns.rst",
            category="Tables",
        ),
        md="results/tables/table3_returns.md",
    params:
        extended=False,
    conda:
        "../envs/td3.yaml"
    log:
        "results/logs/tables/table3_returns.log",
    script:
        "../scripts/table3_returns.py"


rule table3_extended:
    input:
        evaluations=tables("returns_table")["evaluations"],
        code=TABLE_CODE,
    output:
        csv=report(
            "results/tables/table3_extended.csv",
            caption="../report/table3_extended.rst",
            category="Tables",
        ),
        md="results/tables/table3_extended.md",
    params:
        extended=True,
    conda:
        "../envs/td3.yaml"
    log:
        "results/logs/tables/table3_extended.log",
    script:
        "../scripts/table3_returns.py"


rule poi_pairwise:
    input:
        evaluations=tables("returns_table")["evaluations"],
        code=PLOT_CODE + TABLE_CODE,
    output:
        **figure("poi_pairwise", "Comparisons"),
        csv=report(
            "results/tables/poi_pairwise.csv",
            caption="../report/poi_pairwise_table.rst",
            category="Comparisons",
        ),
    conda:
        "../envs/td3.yaml"
    log:
        "results/logs/figures/poi_pairwise.log",
    script:
        "../scripts/fig_poi_pairwise.py"


rule reference_comparison:
    input:
        evaluations=tables("returns_table")["evaluations"],
        references=REFERENCE_CSVS,
        code=TABLE_CODE,
    output:
        csv=report(
            "results/tables/reference_comparison.csv",
            caption="../report/reference_comparison.rst",
            category="Comparisons",
        ),
        md="results/tables/reference_comparison.md",
    params:
        reference_dir=lambda wildcards, input: os.path.dirname(input.references[0]),
        steps=SETTINGS["reference_steps"],
    conda:
        "../envs/td3.yaml"
    log:
        "results/logs/tables/reference_comparison.log",
    script:
        "../scripts/table_reference_comparison.py"


# Figure -> experiment it shows; only enabled experiments are built by `rule all`.
FIGURES = {
    "fig7_learning_curve": "learning_curve",
    "fig8_ablations": "ablations",
    "fig9_ddpg": "ddpg_baseline",
    "fig6_policy_delay": "policy_delay",
    "poi_pairwise": "returns_table",
}
TABLES = {
    "table3_returns": "returns_table",
    "table3_extended": "returns_table",
    "reference_comparison": "returns_table",
}
ALL_TARGETS += [
    f"results/figures/{name}.{ext}"
    for name, exp in FIGURES.items()
    if enabled(exp)
    for ext in ("png", "pdf")
]
ALL_TARGETS += [
    f"results/tables/{name}.{ext}"
    for name, exp in TABLES.items()
    if enabled(exp)
    for ext in ("csv", "md")
]
ALL_TARGETS += ["results/tables/poi_pairwise.csv"] if enabled("returns_table") else []
