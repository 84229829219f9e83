"""A training group's job (workflow/rules/train.smk): the values of its command, the actors it
fixes, and its scheduler hints. Plain Python over the study's plan (plan.StudyPlan), so that the rule
holds only the command's shape."""

from __future__ import annotations

import os
from pathlib import Path

from . import cost, shipped_runs, study_grid, study_paths


class TrainJobError(ValueError):
    """A group's job cannot be built: the message names the runs and what they lack."""


def runtime_min(group: study_grid.RunGroup) -> int:
    """Scheduler hint for a group's job: its member-steps at the slowest rate met on one core, 1.25x,
    plus measurement slack (a job past it is killed, and its rerun resumes from the checkpoint)."""
    member_steps = len(group.runs) * group.runs[0].steps
    return int(1.25 * member_steps / cost.SLOWEST_STEPS_PER_SECOND / 60) + 10


def mem_mb(group: study_grid.RunGroup) -> int:
    """Scheduler hint: torch and the simulators, plus per member its replay buffer (164 bytes a
    transition, capacity min(steps, 1e6)) and networks (benchmarks/memory.py measures it)."""
    steps = min(group.runs[0].steps, 1_000_000)
    return 1500 + len(group.runs) * (100 + steps * 164 // 2**20)


def source_actors(plan, group: study_grid.RunGroup) -> list[str]:
    """The folders of the final actors (actor.pt, run.json) that a fixed-policy group fixes: its source
    runs' own, or, where the shipped tables hold the sources (study_groups keeps those apart), the
    actors shipped beside those tables (shipped_runs.actor_dir), which no job here writes."""
    if not group.actors or group.actors[0].dir not in plan.shipped_runs:
        return [a.dir for a in group.actors or ()]
    dirs = [shipped_runs.actor_dir(plan.tables_from, a.dir) for a in group.actors]
    missing = [str(Path(d) / "actor.pt") for d in dirs if not (Path(d) / "actor.pt").is_file()]
    if missing:
        raise TrainJobError(
            f"tables_from={plan.tables_from}: the fixed-policy runs {group.id} fix the final actors of runs the"
            f" shipped tables hold, and {', '.join(missing)} is not there: ship those runs with"
            " ship_results --actors, or build without tables_from"
        )
    return [str(d) for d in dirs]


def params(plan, group: study_grid.RunGroup) -> dict:
    """Every value of one group's command (train.smk's shell), in one place. Each is a param, so that
    Snakemake reruns a job whose command changed; simple values, so that it can track them."""
    settings = plan.config["scales"][plan.scale]
    run = group.runs[0]
    m = settings["measurement"]
    # Options where the study's commands have none unless set (None: left out): a scale's settings,
    # the task unless it is the study's, a grid's hyper-parameters where they differ from the preset.
    extra = {
        "--env-id": None if group.env == study_paths.DEFAULT_ENV else group.env,
        **{f"--{field.replace('_', '-')}": study_paths.cli_text(v) for field, v in run.params},
        "--precision": settings["precision"],
        "--eval-episodes": settings["eval_episodes"],
        "--start-steps": settings["start_steps"],
        "--checkpoint-every": settings["checkpoint_every"],
        "--value-states": m["value_states"],
        "--true-value-rollouts": m["true_value_rollouts"],
        "--true-value-horizon": m["true_value_horizon"],
    }
    actors = source_actors(plan, group)
    fixed = f" --fixed-actor {os.path.dirname(actors[0])}/seed{{seed}}/actor.pt" if actors else ""
    return {
        "method": group.method,
        "seeds": study_grid.td3core.config.seed_spec(group.seeds),
        # Functions, so that snakemake does not read the {seed} of these paths as a wildcard.
        "out": lambda wildcards, out=group.out: out,
        "fixed_actor": lambda wildcards, fixed=fixed: fixed,
        "steps": run.steps,
        "tau": study_paths.fmt_float(run.tau),
        "d": run.d,
        # The steps its experiments read measurements at (study_grid.run_periods); 0 = the last only.
        "measure_every": ",".join(map(str, group.measure_every)) or "0",
        "eval_every": settings["eval_every"],
        "extra": " ".join(f"{k} {v}" for k, v in extra.items() if v is not None),
        "device": plan.config["device"],
    }
