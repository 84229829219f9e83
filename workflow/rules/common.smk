# The Snakemake glue over the study's plan (td3workflow.plan): the checked config, the plan, the rules'
# input functions and params, the final targets, and the invocation's start-up line, progress and stop.
import difflib
import glob
import os
import re
import shlex
import sys

from snakemake.exceptions import WorkflowError
from snakemake.utils import min_version, update_config

# The workflow's library, the package td3workflow (workflow/td3workflow: the plan, the grid, the
# registry, statistics, plotting), installed in .venv by workflow/setup.sh, as its script jobs import it.
from td3workflow import cost, exhibits, parts, plan, references, study_config, study_grid, study_paths, train_jobs

min_version("9.0")

REPO = workflow.basedir

# Values given with --config mean what they mean in a config file (Snakemake hands nested ones over
# as text: study_config.typed_overrides).
_overrides = dict(getattr(getattr(workflow, "config_settings", None), "config", None) or {})  # --config's alone
update_config(config, study_config.typed_overrides(_overrides))
# A short message naming the bad key first; then budgets and defaults filled in (study_config.prepare).
try:
    study_config.prepare(config)
except study_config.ConfigError as e:
    raise WorkflowError(f"config.yaml (or --config/--configfile): {e}") from None

# Jobs run `python -m td3core` from wherever --directory points, with the interpreter that runs
# snakemake (.venv/bin after workflow/setup.sh, where td3core and td3workflow are installed), never
# whichever python3 is first on PATH: its directory goes first on PATH. A shell prefix, not a param,
# so that moving the repository or the environment does not count as a parameter change that
# retrains every run.
PYTHON_BIN = os.path.dirname(sys.executable)
shell.prefix(f"export PATH={shlex.quote(PYTHON_BIN)}:$PATH; ")


def check_device():
    """device=cuda needs a CUDA build of torch (workflow/setup.sh installs the CPU one): refused here, before
    any job is submitted, not in every job. Whether a GPU is visible where jobs run is checked at start-up
    (check_gpu_here: a cluster's login node may have none)."""
    if config["device"] != "cuda" or workflow.remote_exec or workflow.subprocess_exec:
        return
    import torch

    if torch.version.cuda is None:
        raise WorkflowError(
            f"device=cuda: this environment's torch {torch.__version__} is the CPU build; install a CUDA build"
            " of the same version into .venv first (workflow/slurm/README.md, GPUs), or use device=cpu"
        )


def check_gpu_here():
    """onstart, when the executor is known: device=cuda with jobs on this machine needs a GPU here."""
    if config["device"] == "cuda" and workflow.local_exec and not workflow.remote_exec:
        import torch

        if not torch.cuda.is_available():
            raise WorkflowError("device=cuda: torch sees no CUDA device on this machine, where the jobs run")


check_device()

SCALE = config["scale"]
# Build the exhibits from shipped tidy tables instead of run folders (aggregate.smk), training nothing.
TABLES_FROM = config["tables_from"]
SETTINGS = config["scales"][SCALE]
# The study's plan, built once (td3workflow.plan): every experiment's cells (MEMBERS), the runs the
# shipped tables of tables_from hold, which count as finished ({experiment: {run folder: the
# experiment whose tables hold it}}; a scale is extended by asking for more runs than they hold), and
# the training jobs: every enabled run (training and fixed-policy) not shipped, grouped by configuration.
try:
    PLAN = plan.build(config, tables_from=TABLES_FROM)
except plan.PlanError as e:
    # Refused, not read as "nothing shipped": that would train the whole scale again.
    where = (
        f" (seen from the working directory {os.getcwd()}; an absolute path with --directory)" if e.of_folder else ""
    )
    raise WorkflowError(f"{e}{where}") from None
PRESETS, MEMBERS, SHIPPED, GROUPS = PLAN.presets, PLAN.members, PLAN.shipped, PLAN.groups
SHIPPED_RUNS = PLAN.shipped_runs
# Train rules named as targets start in the order named (parts.priorities): a part's command
# (study_cost.py --next-part) names them in the order its plan placed them on the cores.
PART_PRIORITY = parts.priorities(sys.argv[1:], [g.rule_name for g in GROUPS])

REFERENCE_DIR = os.path.join(REPO, "workflow", "resources", "reference")
REFERENCE_CSVS = sorted(glob.glob(os.path.join(REFERENCE_DIR, "*.csv")))

# Tasks: every table and exhibit rule has an {envdir} wildcard, '' for the study's task (whose files
# sit in results/{runs,tables,figures}/ themselves) and 'Hopper-v5/' for another (study_paths.envdir);
# TASKS are those of any experiment.
TASKS = sorted({m.env for members in MEMBERS.values() for m in members})


wildcard_constraints:
    envdir="(" + "|".join(re.escape(study_paths.envdir(env)) for env in TASKS) + ")",


def env_of(wildcards):
    """The task of a job whose outputs carry {envdir}."""
    return study_paths.env_of_dir(wildcards.envdir)


def enabled(experiment, env=None):
    """Whether `rule all` builds this experiment (of any kind) and its exhibits (on task env)."""
    return bool(study_grid.exhibit_experiments(config, [experiment], env))


def shown(ex, env):
    """The experiments exhibit ex shows on task env; one that does not read all reads the first."""
    return PLAN.exhibit_experiments(ex, env)


# An experiment's tidy tables (aggregate_runs.py): per evaluation, value measurement, run, final episode.
TIDY_KINDS = study_paths.TIDY_KINDS


def tables(experiment, env=None):
    """An experiment's tidy tables on task env (default: the job's {envdir} wildcard)."""
    folder = "{envdir}" if env is None else study_paths.envdir(env)
    return {kind: f"results/tables/{folder}{experiment}_{kind}.csv" for kind in TIDY_KINDS}


def references_for(env):
    """The published curves of one task (any version of it: Reacher-v1 and -v2 for Reacher-v5)."""
    return references.files_for_task(env, REFERENCE_CSVS)


def has_comparison(ex, env):
    """Whether the experiment a comparing exhibit reads on task env (its first enabled one) has a method
    besides TD3 to compare: a scale in parts may hold TD3's runs alone so far."""
    experiments = shown(ex, env)
    return bool(experiments) and len(config["experiments"][experiments[0]]["methods"]) > 1


def exhibit_targets():
    """{(exhibit, task): its files [(path, caption stem or None)]} of every exhibit `rule all` builds."""
    return {
        (ex.name, env): [
            (path.format(envdir=study_paths.envdir(env)), caption) for path, caption in ex.outputs().values()
        ]
        for ex in exhibits.EXHIBITS
        if not (TABLES_FROM and ex.from_actors)  # no runs: no actors to film
        for env in TASKS
        if shown(ex, env) and (not ex.compares or has_comparison(ex, env))
    }


def built_exhibits():
    """The exhibits of exhibit_targets whose files the report shows (those with a caption) are all there."""
    return {
        key: files
        for key, files in exhibit_targets().items()
        if all(os.path.exists(path) for path, caption in files if caption)
    }


def final_targets():
    """The final targets (of `all`), every enabled experiment's runs, tidy tables and exhibits; for
    --report (REPORT), the exhibits that are built, which the report shows (check_report).

    The run files are targets too: snakemake does not rebuild a deleted intermediate file while
    everything downstream is up to date, so a deleted run would otherwise never be retrained.
    """
    shown = built_exhibits() if REPORT else exhibit_targets()
    exhibit_files = [path for files in shown.values() for path, _ in files]
    if REPORT or (TABLES_FROM and not GROUPS):  # nothing to train: the exhibits alone
        return exhibit_files
    targets = [f for group in GROUPS for f in group.files()]
    targets += [
        f
        for e in study_grid.experiment_names(config)
        for env in study_grid.experiment_envs(config, e)
        for f in tables(e, env).values()
    ]
    return targets + exhibit_files


def report_requested(argv):
    """Whether the command line asks for `--report` of what is built: Snakemake tells the Snakefile nothing
    of it, so the words are read (as check_targets reads the targets). Not with --report-after-run,
    which builds everything first, nor with targets of its own (results/...): those are the user's."""
    words = argv[1:]
    if any(w.startswith("--report-after-run") for w in words) or any(w.startswith("results/") for w in words):
        return False
    return any(w == "--report" or w.startswith("--report=") for w in words)


def build_command(argv):
    """The command line without its --report [FILE]: what builds the exhibits the report shows."""
    words, k = [], 1
    while k < len(argv):
        if argv[k] == "--report":
            k += 1 if k + 1 < len(argv) and argv[k + 1].startswith("-") else 2
            continue
        if not argv[k].startswith("--report="):
            words.append(argv[k])
        k += 1
    return shlex.join([".venv/bin/snakemake", *words])


# `snakemake --report report.html` reports the exhibits that are built (final_targets), or, where none
# is, stops at once naming the command that builds them (check_report), not after a line per missing
# file at the first one marked for the report.
REPORT = not (workflow.remote_exec or workflow.subprocess_exec) and report_requested(sys.argv)


def check_report():
    if not REPORT:
        return
    wanted, built = exhibit_targets(), built_exhibits()
    if not built:
        raise WorkflowError(
            f"--report: none of the {len(wanted)} exhibits of this build is there yet (results/figures,"
            f" results/tables); build them first with `{build_command(sys.argv)}`, then ask for the report again."
        )
    if len(built) < len(wanted):
        missing = sorted({name for name, _ in wanted} - {name for name, _ in built})
        print(
            f"td3-reacher: --report: the report shows the {len(built)} of {len(wanted)} exhibits that are built;"
            f" not yet built: {', '.join(missing)} (`{build_command(sys.argv)}` builds them).",
            file=sys.stderr,
            flush=True,
        )


def announce_cost():
    """Print the scale, the runs and their estimated wall time (cost.announcement)."""
    if workflow.remote_exec or workflow.subprocess_exec or not GROUPS:
        return  # a job of a cluster run, not the invocation the user started; or nothing trains
    parallel = workflow.cores if workflow.local_exec else workflow.nodes
    try:  # the jobs this invocation runs (onstart: the DAG is built), so one figure costs what it trains
        planned = {job.rule.name for job in workflow.dag.needrun_jobs()}
    except AttributeError:  # another Snakemake's internals: cost the whole scale, and say so
        planned = None
    text = cost.announcement(config, PRESETS, parallel, planned=planned, tables_from=TABLES_FROM, plan=PLAN)
    print(text, file=sys.stderr, flush=True)


def train_actors(group):
    """The final actors a fixed-policy group fixes (train_jobs.source_actors), refused by name where missing."""
    try:
        return train_jobs.source_actors(PLAN, group)
    except train_jobs.TrainJobError as e:
        raise WorkflowError(str(e)) from None


def train_job_params(group):
    """Every value of a group's command (train_jobs.params)."""
    try:
        return train_jobs.params(PLAN, group)
    except train_jobs.TrainJobError as e:
        raise WorkflowError(str(e)) from None


def exhibit_inputs(ex, env):
    """An exhibit's tidy tables on task env (exhibits.Exhibit: reads, read_all, also) and published curves."""
    experiments = shown(ex, env)
    if ex.read_all:
        inputs = {kind: [tables(e, env)[kind] for e in experiments] for kind in ex.reads}
    else:  # the first of its experiments that the task has
        inputs = {kind: tables(experiments[0], env)[kind] for kind in ex.reads}
    for prefix, other in ex.also:
        if enabled(other, env):
            inputs.update({f"{prefix}_{kind}": tables(other, env)[kind] for kind in ex.reads})
    if ex.references:
        inputs["references"] = references_for(env)
    return inputs


def exhibit_outputs(ex):
    """An exhibit's outputs by key, those with a caption in the report (workflow/report/<stem>.rst)."""
    return {
        key: report(path, caption=f"../report/{caption}.rst", category=ex.category) if caption else path
        for key, (path, caption) in ex.outputs().items()
    }


def render_run(env):
    """The run whose final actor is filmed: the first TD3 seed on the task of the experiment Figure 1 shows."""
    experiment = shown(exhibits.BY_NAME["fig1"], env)[0]
    return next(m.run for m in MEMBERS[experiment] if m.method == "td3" and m.env == env)


def check_targets():
    """A target under results/figures or results/tables that no exhibit or tidy table writes is refused with
    the names it could have meant (Snakemake's own error names no exhibit). The targets are read from the
    command line: Snakemake attaches them to the workflow only after parsing the Snakefile."""
    if workflow.remote_exec or workflow.subprocess_exec:
        return
    known = {
        path.format(envdir=study_paths.envdir(env))
        for ex in exhibits.EXHIBITS
        for env in TASKS
        for path, _ in ex.outputs().values()
    }
    known |= {f for e in MEMBERS for env in TASKS for f in tables(e, env).values()}
    for target in sys.argv[1:]:
        if target.startswith(("results/figures/", "results/tables/")) and target not in known:
            close = difflib.get_close_matches(target, sorted(known), n=3, cutoff=0.6)
            hint = f"did you mean {' or '.join(close)}? " if close else ""
            raise WorkflowError(
                f"target {target}: no exhibit or tidy table writes it; {hint}"
                f"the exhibits: {', '.join(ex.name for ex in exhibits.EXHIBITS)} (workflow/td3workflow/exhibits.py)"
            )


check_targets()
check_report()


# The progress line and the clean stop of the invocation a user started here: at onstart,
# a line a minute while it trains (td3workflow.progress_report) and, for local execution, Ctrl-C or
# SIGTERM ending it with a short message (td3workflow.clean_stop); onsuccess and onerror end both.
_WATCH = {}


def watch_invocation():
    """onstart (the DAG is built; never for dry runs): start the progress line and the clean stop."""
    if workflow.remote_exec or workflow.subprocess_exec:
        return  # a job of a cluster run, not the invocation the user started
    from snakemake.logging import logger
    from snakemake.settings.enums import Quietness
    from td3core.options import RunOptions
    from td3workflow import clean_stop, progress_report

    try:  # the training jobs this invocation runs
        planned = {job.rule.name for job in workflow.dag.needrun_jobs()}
    except AttributeError:  # another Snakemake's internals: every group
        planned = {g.rule_name for g in GROUPS}
    groups = [g for g in GROUPS if g.rule_name in planned]
    runs = {r.dir: r.steps for g in groups for r in g.runs if not os.path.exists(f"{r.dir}/run.json")}
    on_stop = []
    if runs:
        emit = lambda text: logger.info(text, extra={"quietness": Quietness.PROGRESS})
        _WATCH["progress"] = progress_report.Reporter(progress_report.Progress(runs), emit).start()
        on_stop.append(_WATCH["progress"].stop)
    if workflow.local_exec:
        training = {
            g.rule_name: clean_stop.TrainingJob(
                [r.dir for r in g.runs], str(RunOptions(out=g.out).checkpoint_path(g.seeds)), g.runs[0].steps
            )
            for g in groups
        }
        _WATCH["stop"] = clean_stop.CleanStop(logger, training, on_stop).install()


def end_invocation():
    """onsuccess and onerror: the progress line ends; after a clean stop, its message."""
    if "progress" in _WATCH:
        _WATCH["progress"].stop()
    if "stop" in _WATCH:
        _WATCH["stop"].finish()
