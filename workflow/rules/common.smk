# Shared helpers: config validation, the experiment grid and the list of final targets.
import glob
import os
import shlex
import sys

from snakemake.exceptions import WorkflowError
from snakemake.utils import min_version, validate

min_version("9.0")

REPO = workflow.basedir
# study_grid and the figure scripts' helpers live in workflow/scripts/.
sys.path.insert(0, os.path.join(REPO, "workflow", "scripts"))
import study_grid


# A short message naming the bad key first; then snakemake's validate fills in the defaults.
try:
    study_grid.check_config(config)
except study_grid.ConfigError as e:
    raise WorkflowError(f"config.yaml (or --config/--configfile): {e}") from None
validate(config, "../schemas/config.schema.yaml")

# Jobs run `python -m td3core` from wherever --directory points, with the interpreter that runs
# snakemake (.venv/bin after workflow/setup.sh), never whichever python3 is first on PATH: its
# directory goes first on PATH. A shell prefix, not a param, so that moving the repository or the
# environment does not count as a parameter change that retrains every run.
PYTHON_BIN = os.path.dirname(sys.executable)
shell.prefix(
    f"export PATH={shlex.quote(PYTHON_BIN)}:$PATH"
    f" PYTHONPATH={shlex.quote(REPO)}${{{{PYTHONPATH:+:$PYTHONPATH}}}}; "
)

SCALE = config["scale"]
SETTINGS = config["scales"][SCALE]
# One call to `python -m td3core presets` per parse; runs are de-duplicated against it.
PRESETS = study_grid.load_presets()
MEMBERS = {
    name: study_grid.experiment_members(config, name, PRESETS)
    for name in study_grid.experiment_names(config, enabled_only=False)
}
TRAIN_EXPERIMENTS = study_grid.experiment_names(config, kind="train")
RUNS = study_grid.study_runs(config, PRESETS)

# Shared code that figure/table rules list as input, so that changing it reruns only them.
SCRIPTS = os.path.join(REPO, "workflow", "scripts")
PLOT_CODE = [os.path.join(SCRIPTS, f) for f in ("plotting.py", "studystats.py", "references.py")]
TABLE_CODE = [os.path.join(SCRIPTS, f) for f in ("studystats.py", "comparison_tables.py")]
REFERENCE_DIR = os.path.join(REPO, "workflow", "resources", "reference")
REFERENCE_CSVS = sorted(glob.glob(os.path.join(REFERENCE_DIR, "*.csv")))


def enabled(experiment):
    return experiment in TRAIN_EXPERIMENTS


def member_files(experiment, files=("evaluations.csv", "values.csv", "run.json")):
    """The run files an experiment's aggregation reads (only its own runs: targeted rebuilds)."""
    runs = dict.fromkeys(m.run for m in MEMBERS[experiment])
    return [f"{run.dir}/{f}" for run in runs for f in files]


def tables(experiment):
    return {
        kind: f"results/tables/{experiment}_{kind}.csv"
        for kind in ("evaluations", "values", "runs")
    }


def train_runtime_min(steps):
    """Scheduler hint: 1.5x the planning throughput, plus evaluation/measurement slack."""
    return int(1.5 * steps / study_grid.DEFAULT_STEPS_PER_SECOND / 60) + 10


# Final targets; figures.smk/exhibits.smk (and values.smk) append theirs. The run files are
# targets too: snakemake does not rebuild a deleted intermediate file while everything
# downstream is up to date, so a deleted run would otherwise never be retrained.
ALL_TARGETS = [f for run in RUNS for f in run.files()]
ALL_TARGETS += [tables(e)[k] for e in TRAIN_EXPERIMENTS for k in ("evaluations", "values", "runs")]


def train_extra_args(wildcards):
    """Scale settings other than eval/measure period, as CLI options (None = preset default)."""
    m = SETTINGS["measurement"]
    opts = {
        "--eval-episodes": SETTINGS["eval_episodes"],
        "--start-steps": SETTINGS["start_steps"],
        "--checkpoint-every": SETTINGS["checkpoint_every"],
        "--value-states": m["value_states"],
        "--true-value-rollouts": m["true_value_rollouts"],
        "--true-value-horizon": m["true_value_horizon"],
    }
    return " ".join(f"{k} {v}" for k, v in opts.items() if v is not None)


def curve_figure_rule_input(experiment):
    return {
        "evaluations": tables(experiment)["evaluations"],
        "references": REFERENCE_CSVS,
        "code": PLOT_CODE,
    }


def figure(name, category, subcategory=None):
    """PNG (in the report, caption workflow/report/<name>.rst) and PDF of one figure."""
    return {
        "png": report(
            f"results/figures/{name}.png",
            caption=f"../report/{name}.rst",
            category=category,
            subcategory=subcategory,
        ),
        "pdf": f"results/figures/{name}.pdf",
    }


def render_run():
    """The run whose final actor is filmed: the learning curve's first TD3 seed."""
    return next(m.run for m in MEMBERS["learning_curve"] if m.method == "td3")
