# TD3 on Reacher-v5: every figure and table of the study (docs/workflow.md).
#
#   snakemake --cores 2 --config scale=quick          # the whole study at reduced scale
#   snakemake --cores 2 results/figures/fig7_learning_curve.png   # one figure and what it needs
#   snakemake -n                                        # the plan;  --report report.html
#
# config.yaml -> common.smk (experiments -> de-duplicated runs) -> train -> final evaluation -> aggregate
# -> exhibits (one rule per entry of workflow/td3workflow/exhibits.py). The rules import the workflow's library,
# td3workflow (its folder workflow/td3workflow), installed in .venv beside td3core by workflow/setup.sh.


configfile: os.path.join(workflow.basedir, "config.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/train.smk"
include: "workflow/rules/final_evaluation.smk"
include: "workflow/rules/aggregate.smk"
include: "workflow/rules/exhibits.smk"
include: "workflow/rules/report.smk"


# Before the first job, never for dry runs, --lint or "Nothing to be done": what this invocation
# costs, so that a bare `snakemake --cores 2` (the paper scale: days) can be stopped at once.
onstart:
    start_invocation()  # the cost line; a progress line a minute while it trains; Ctrl-C stops it cleanly


onsuccess:
    end_invocation()


onerror:
    end_invocation()


localrules:
    all,


rule all:
    default_target: True
    input:
        # every enabled experiment's runs, tables and exhibits (td3workflow.targets)
        lambda wildcards: targets.final_targets(PLAN, report=REPORT),
