# The Snakemake glue over the study's plan (td3workflow.plan) and its files (td3workflow.targets):
# the checked config, the plan, the rules' input functions and params, the final targets, and the
# invocation's start-up checks, cost line, progress and clean stop.
import glob
import os
import re
import shlex
import sys

from snakemake.exceptions import WorkflowError
from snakemake.utils import min_version, update_config

# The workflow's library, the package td3workflow (workflow/td3workflow), installed in .venv by
# workflow/setup.sh, as its script jobs import it.
from td3workflow import cost, exhibits, invocation, parts, plan, study_config, study_paths, targets, train_jobs

min_version("9.0")

# Values given with --config mean what they mean in a config file (Snakemake hands nested ones over
# as text: study_config.typed_overrides).
_overrides = dict(getattr(getattr(workflow, "config_settings", None), "config", None) or {})  # --config's alone
update_config(config, study_config.typed_overrides(_overrides))
# A short message naming the bad key first; then budgets and defaults filled in (study_config.prepare).
try:
    study_config.prepare(config)
except study_config.ConfigError as e:
    raise WorkflowError(f"config.yaml (or --config/--configfile): {e}") from None

# Jobs run `python -m td3core` with the interpreter that runs snakemake (.venv/bin after
# workflow/setup.sh), never whichever python3 is first on PATH. A shell prefix, not a param, so that
# moving the repository or the environment does not count as a parameter change that retrains every run.
shell.prefix(f"export PATH={shlex.quote(os.path.dirname(sys.executable))}:$PATH; ")
# The invocation the user started here, not a job of a cluster run (which checks and announces nothing).
USER_INVOCATION = not (workflow.remote_exec or workflow.subprocess_exec)


def refuse(problem):
    if problem:
        raise WorkflowError(problem)


if USER_INVOCATION:
    refuse(invocation.device_problem(config["device"]))

SETTINGS = config["scales"][config["scale"]]
# The study's plan, built once: every experiment's cells, the runs the shipped tables of tables_from
# hold (which count as finished), and the training jobs of every enabled run not shipped.
try:
    PLAN = plan.build(config, tables_from=config["tables_from"])
except plan.PlanError as e:  # refused, not read as "nothing shipped": that would train the whole scale again
    where = f" (seen from the working directory {os.getcwd()}; an absolute path with --directory)"
    raise WorkflowError(f"{e}{where if e.of_folder else ''}") from None
CELLS, GROUPS = PLAN.cells, PLAN.groups
# Train rules named as targets start in the order named (parts.priorities): a part's command
# (study_cost.py --next-part) names them in the order its plan placed them on the cores.
PART_PRIORITY = parts.priorities(sys.argv[1:], [g.rule_name for g in GROUPS])
REFERENCE_CSVS = sorted(glob.glob(os.path.join(workflow.basedir, "workflow", "resources", "reference", "*.csv")))


# The table and exhibit rules each have an {envdir} wildcard, '' for the study's task, whose files sit in
# results/{runs,tables,figures}/ themselves, and 'Hopper-v5/' for another (study_paths.envdir).
wildcard_constraints:
    envdir="(" + "|".join(re.escape(study_paths.envdir(env)) for env in PLAN.tasks) + ")",


def env_of(wildcards):
    """The task of a job whose outputs carry {envdir}."""
    return study_paths.env_of_dir(wildcards.envdir)


def exhibit_outputs(ex):
    """An exhibit's outputs by key, those with a caption in the report (workflow/report/<stem>.rst)."""
    return {
        key: report(path, caption=f"../report/{caption}.rst", category=ex.category) if caption else path
        for key, (path, caption) in ex.outputs().items()
    }


def group_values(of, group):
    """A training group's values from train_jobs (its fixed actors: source_actors; its command: params),
    a missing actor or a bad value refused by name."""
    try:
        return of(PLAN, group)
    except train_jobs.TrainJobError as e:
        raise WorkflowError(str(e)) from None


# `snakemake --report report.html` reports the exhibits that are built, or, where none is, stops at once
# naming the command that builds them. A target no exhibit or tidy table writes is refused by name.
REPORT = USER_INVOCATION and invocation.report_requested(sys.argv)
if USER_INVOCATION:
    _error, _note = invocation.command_line_check(PLAN, sys.argv, REPORT)
    if _note:
        print(_note, file=sys.stderr, flush=True)
    refuse(_error)


def start_invocation():
    """onstart: a GPU where device=cuda runs jobs here; the cost line (what this invocation trains and its
    estimated wall time, cost.announcement); the progress line and the clean stop (td3workflow.watch)."""
    if not USER_INVOCATION:
        return
    if workflow.local_exec:
        refuse(invocation.gpu_problem(config["device"]))
    from snakemake.logging import logger
    from td3workflow import watch

    planned = invocation.planned_rules(workflow)
    if GROUPS:
        parallel = workflow.cores if workflow.local_exec else workflow.nodes
        print(cost.announcement(PLAN, parallel, planned=planned), file=sys.stderr, flush=True)
    WATCH.append(watch.start(GROUPS, planned, logger, local=workflow.local_exec))


WATCH = []  # the watch of this invocation, ended at onsuccess and onerror


def end_invocation():
    for w in WATCH:
        w.end()
