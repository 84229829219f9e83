"""The files of the study's plan: each experiment's tidy tables, each exhibit's inputs and outputs,
`rule all`'s targets, and the targets a command line may name.

What runs is the plan's (plan.StudyPlan); which files that makes is this module's, so that the
workflow (common.smk) only hands these lists to its rules. Plain Python (no Snakemake), like plan.
"""

from __future__ import annotations

import difflib
import os

from . import exhibits, references, study_paths


def tables(experiment: str, env: str | None = None) -> dict[str, str]:
    """An experiment's tidy tables on task env (default: the job's {envdir} wildcard), by kind."""
    folder = "{envdir}" if env is None else study_paths.envdir(env)
    return {kind: f"results/tables/{folder}{experiment}_{kind}.csv" for kind in study_paths.TIDY_KINDS}


def has_comparison(plan, ex, env: str) -> bool:
    """Whether the experiment a comparing exhibit reads on task env (its first shown) has a method
    besides TD3 to compare: a scale in parts may hold TD3's runs alone so far."""
    shown = plan.exhibit_experiments(ex, env)
    return bool(shown) and len(plan.config["experiments"][shown[0]]["methods"]) > 1


def exhibit_targets(plan) -> dict[tuple[str, str], list[tuple[str, str | None]]]:
    """{(exhibit, task): its files [(path, caption stem or None)]} of every exhibit `rule all` builds."""
    return {
        (ex.name, env): [
            (path.format(envdir=study_paths.envdir(env)), caption) for path, caption in ex.outputs().values()
        ]
        for ex in exhibits.EXHIBITS
        if not (plan.tables_from and ex.from_actors)  # no runs: no actors to film
        for env in plan.tasks
        if plan.exhibit_experiments(ex, env) and (not ex.compares or has_comparison(plan, ex, env))
    }


def built(targets: dict) -> dict:
    """The exhibits of `targets` (exhibit_targets) whose files the report shows (those with a caption)
    are all there."""
    return {
        key: files for key, files in targets.items() if all(os.path.exists(path) for path, caption in files if caption)
    }


def final_targets(plan, report: bool = False) -> list[str]:
    """`rule all`'s targets: every enabled experiment's runs, tidy tables and exhibits; for --report, the
    exhibits that are built, which the report shows.

    The run files are targets too: snakemake does not rebuild a deleted intermediate file while
    everything downstream is up to date, so a deleted run would otherwise never be retrained.
    """
    shown = built(exhibit_targets(plan)) if report else exhibit_targets(plan)
    exhibit_files = [path for files in shown.values() for path, _ in files]
    if report or (plan.tables_from and not plan.groups):  # nothing to train: the exhibits alone
        return exhibit_files
    targets = [f for group in plan.groups for f in group.files()]
    targets += [f for e, env in plan.enabled_tasks() for f in tables(e, env).values()]
    return targets + exhibit_files


def exhibit_inputs(plan, ex, env: str, reference_csvs: list[str]) -> dict:
    """An exhibit's tidy tables on task env (exhibits.Exhibit: reads, read_all, also) and the task's
    published curves among `reference_csvs` (any version of it: Reacher-v1 and -v2 for Reacher-v5)."""
    shown = plan.exhibit_experiments(ex, env)
    if ex.read_all:
        inputs = {kind: [tables(e, env)[kind] for e in shown] for kind in ex.reads}
    else:  # the first of its experiments that the task has
        inputs = {kind: tables(shown[0], env)[kind] for kind in ex.reads}
    for prefix, other in ex.also:
        if plan.enabled(other, env):
            inputs.update({f"{prefix}_{kind}": tables(other, env)[kind] for kind in ex.reads})
    if ex.references:
        inputs["references"] = references.files_for_task(env, reference_csvs)
    return inputs


def render_run(plan, env: str):
    """The run whose final actor Figure 1 films: the first TD3 seed on the task of the experiment it shows."""
    experiment = plan.exhibit_experiments(exhibits.BY_NAME["fig1"], env)[0]
    return next(m.run for m in plan.cells[experiment] if m.method == "td3" and m.env == env)


def unknown_target(plan, words: list[str]) -> str | None:
    """Why the first of the command line's targets under results/figures or results/tables that no exhibit
    or tidy table writes is refused (with the names it could have meant; Snakemake's own error names no
    exhibit), or None. The files known are listed once, and only where such a target is named."""
    ours = [w for w in words if w.startswith(("results/figures/", "results/tables/"))]
    if not ours:
        return None
    known = {
        path.format(envdir=study_paths.envdir(env))
        for ex in exhibits.EXHIBITS
        for env in plan.tasks
        for path, _ in ex.outputs().values()
    }
    known |= {f for e in plan.cells for env in plan.tasks for f in tables(e, env).values()}
    target = next((t for t in ours if t not in known), None)
    if target is None:
        return None
    close = difflib.get_close_matches(target, sorted(known), n=3, cutoff=0.6)
    hint = f"did you mean {' or '.join(close)}? " if close else ""
    return (
        f"target {target}: no exhibit or tidy table writes it; {hint}"
        f"the exhibits: {', '.join(ex.name for ex in exhibits.EXHIBITS)} (workflow/td3workflow/exhibits.py)"
    )
