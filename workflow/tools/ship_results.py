"""Copy a finished scale's exhibits and tidy tables into the repository, with where they came from.

    python workflow/tools/ship_results.py --results results --dest docs/results/verify --wall-s 6000

Ships every figure as PNG (PDFs and Figure 1's GIF are left out: they only repeat the PNGs),
every table as Markdown and CSV, and the tidy per-experiment tables that rebuild them all
(snakemake --config tables_from=DEST/tables). Run folders, weights and checkpoints are never
copied. DEST/provenance.json records the commit, the machine (CPU kind and matrix engine) and the
cost: core-hours from the runs' own run.json (a group's K members share one process, so each
counts total_seconds / K), and, where the runs record it, `trained_on`: the machines that trained
them, with their runs, precision, td3core commits and core-hours (a scale trained in
several parts, or resumed on another machine or by another commit, says so there); `trained_commit` is
--trained-commit, else the commit(s) the runs record, else this one.

Some experiments retrained, the rest as shipped (--retrained EXP,...): RESULTS holds exhibits built
from DEST's tables with those experiments' tables replaced (snakemake --config tables_from=...);
DEST's files it does not hold (Figure 1's renders, tidy tables no exhibit reads) are kept, as by
--rebuilt and --extended.
provenance.json keeps the first training's commit, machine and wall time, and adds an entry under
`retrained` with the experiments, this commit and machine, the wall time and their runs' cost.
A fixed-policy experiment retrained with new source runs for its actors (its source's shipped
tables kept) records those runs under the entry's `actors` (--actors-runs): which, cost, machines.

A scale extended from DEST's own tables (--extended: snakemake --config tables_from=DEST/tables with
more runs than they hold) ships the union, and provenance.json lists its `parts`: the runs DEST
already shipped, with the commit, machine, command and cost they were shipped with, and the runs
trained now, with theirs and the UTC span their runs record (started_at to finished_at). --actors
(or, on a first ship, every run's) also ships each run trained now's actor.pt and run.json under
DEST/actors/<run folder below results/runs>/, so that a later evaluation (python -m td3core evaluate
--run DIR) needs no retraining. Runs trained in parts and shipped part by part to a staging folder
first (each part extending the last, tables_from=STAGE/tables) join DEST with --staged
STAGE/provenance.json: the extension's entry keeps the staging folder's parts (their commands,
commits, machines and spans) under `staged`, and the runs trained now must be the staged ones.
"""

import argparse
import json
import os
import platform
import shutil
import sys
from pathlib import Path

import pandas as pd

from td3workflow import study_paths
from td3workflow.cost import core_seconds


def this_machine() -> dict:
    """The machine shipping (and, for a scale run start to end here, training): CPU kind and matrix engine."""
    from td3core.runtime import cpu_kind  # torch: imported only when shipping

    kind = cpu_kind()
    return {
        "cpu": kind.model,
        "isa": kind.capability,
        "matrix_engine": kind.matrix_engine,
        "cores": os.cpu_count(),
        "system": platform.platform(),
    }


def trained_on(tables: Path | pd.DataFrame, experiments=None) -> list[dict] | None:
    """Per machine the runs record (run.json's trained_on: a CPU kind with its matrix engine, or a
    GPU): the runs it trained (`resumed_here`: of them, those that resumed there from a checkpoint,
    on the same machine or taking over from another), their precision, the td3core commits that
    trained them there and its share of their core-hours. None when the runs record no machine.
    `tables`: a folder of runs tables, or a runs table."""
    runs = _runs(tables, experiments)
    if "trained_on" not in runs and "cpu" not in runs:
        return None
    members = _members(runs)
    by_machine: dict[str, dict] = {}
    for (_, run), k in zip(runs.iterrows(), members):
        segments = _segments(run)
        ends = [seg["from_seconds"] for seg in segments[1:]] + [float(run["total_seconds"])]
        for i, (seg, end) in enumerate(zip(segments, ends)):
            entry = by_machine.setdefault(
                str(seg["machine"]),
                {"runs": set(), "resumed_here": set(), "core_hours": 0.0, "precision": set(), "commits": set()},
            )
            # A run counts once per machine, however often it resumed there (every resume is an entry).
            entry["runs"].add(run["run_dir"])
            if i > 0:
                entry["resumed_here"].add(run["run_dir"])
            entry["precision"].add(str(run["precision"]))
            entry["commits"].add(str(seg.get("commit")))  # "None": steps from before commits were recorded
            entry["core_hours"] += core_seconds(end - seg["from_seconds"], k) / 3600
    return [
        {
            "machine": m,
            **e,
            "runs": len(e["runs"]),
            "resumed_here": len(e["resumed_here"]),
            "core_hours": round(e["core_hours"], 2),
            "precision": sorted(e["precision"]),
            "commits": sorted(e["commits"]),
        }
        for m, e in sorted(by_machine.items())
    ]


def trained_commit(tables: Path) -> str | list | None:
    """The td3core commit the runs record having trained at: the one, or all of them sorted (None for
    steps from before commits were recorded, last) when there are several; None when no run records one."""
    runs = _runs(tables)
    commits = {seg.get("commit") for _, run in runs.iterrows() for seg in _segments(run)}
    if commits <= {None}:
        return None
    return commits.pop() if len(commits) == 1 else sorted(commits, key=lambda c: (c is None, str(c)))


def _segments(run: pd.Series) -> list[dict]:
    """A run's machines (and commits) with the elapsed seconds each took over at (run.json's trained_on)."""
    if isinstance(run.get("trained_on"), str):
        return json.loads(run["trained_on"])
    # A run from before the record: its CPU kind where one process trained it all, else unknown.
    cpu = run.get("cpu") if pd.isna(run.get("resumed_from")) else None
    return [{"machine": cpu if isinstance(cpu, str) else None, "from_seconds": 0.0}]


def actors_entry(runs: pd.DataFrame) -> dict:
    """The source runs trained again for their final actors (a fixed-policy experiment's): which, what
    they cost and where they trained. Their own tables are not shipped, so this is their only record."""
    runs = _runs(runs)
    return {"run_dirs": sorted(runs["run_dir"]), **cost(runs), "trained_on": trained_on(runs)}


def git_commit(repo: Path) -> str:
    from td3core.runtime import git_commit as commit_at  # torch: imported only when shipping

    return commit_at(repo) or "unknown"


def _runs(tables: Path | pd.DataFrame, experiments=None) -> pd.DataFrame:
    """Every distinct run in the experiments' runs tables (all experiments', on every task, by default)."""
    if isinstance(tables, pd.DataFrame):
        return tables.drop_duplicates("run_dir")
    paths = sorted(tables.glob("**/*_runs.csv"))
    if experiments is not None:
        paths = [p for p in paths if p.name.removesuffix("_runs.csv") in experiments]
    runs = pd.concat([pd.read_csv(p) for p in paths], ignore_index=True)
    return runs.drop_duplicates("run_dir")


def _members(runs: pd.DataFrame) -> pd.Series:
    """K of each run's group (1 for runs from before groups): its K members shared one core."""
    return runs.get("group.members", pd.Series(1, index=runs.index)).fillna(1).astype(float)


def cost(tables: Path | pd.DataFrame, experiments=None) -> dict:
    """Distinct runs, member-steps and core-hours over every experiment's runs table (or those of
    `experiments`, on every task; or one runs table). Its rate is all-in: every step (the random
    warm-up too) over every core-second (measurements too); the planner's learning rate is
    cost.measured_throughput's."""
    runs = _runs(tables, experiments)
    core_s = core_seconds(runs["total_seconds"].astype(float), _members(runs)).sum()
    return {
        "runs": int(len(runs)),
        "member_steps": int(runs["completed_steps"].sum()),
        "core_hours": round(core_s / 3600, 2),
        "member_steps_per_core_second": round(runs["completed_steps"].sum() / core_s, 1),
        "diverged_runs": int(runs["diverged"].astype(str).str.lower().eq("true").sum()),
    }


def run_dirs(tables: Path) -> set[str]:
    """The run folders a shipped scale's runs tables hold (every experiment's, on every task)."""
    return set(_runs(tables)["run_dir"]) if list(tables.glob("**/*_runs.csv")) else set()


def time_span(runs: pd.DataFrame) -> dict:
    """The UTC span of runs: the earliest started_at and the latest finished_at their run.json record."""
    span = {}
    for col, pick in (("started_at", min), ("finished_at", max)):
        times = [t for t in runs.get(col, pd.Series(dtype=object)).dropna() if isinstance(t, str) and t]
        span[f"first_{col}" if pick is min else f"last_{col}"] = pick(times) if times else None
    return span


def extended_parts(old_info: dict, old_dirs: set[str], tables: Path, new_part: dict) -> list[dict]:
    """provenance.json's parts of an extended scale: what was shipped before (its own provenance, less
    what the whole scale now says), and what was trained now (new_part: command, commit, machine, wall)."""
    runs = _runs(tables)
    before, now = runs[runs["run_dir"].isin(old_dirs)], runs[~runs["run_dir"].isin(old_dirs)]
    earlier = old_info.get("parts") or [
        {k: v for k, v in old_info.items() if k not in ("scale", "trained_on")}
        | {"trained_on": old_info.get("trained_on")}
    ]
    parts = [dict(p) for p in earlier]
    if len(parts) == 1:
        parts[0] = {"part": "shipped", "seeds": _seeds(before), "methods": _methods(before), **parts[0], **cost(before)}
        parts[0].setdefault("trained_commit", _commit_of(before) or parts[0].get("commit"))
    latest = {"part": "extension", "seeds": _seeds(now), "methods": _methods(now), **new_part, **cost(now)}
    latest["trained_commit"] = new_part.get("trained_commit") or _commit_of(now) or new_part["commit"]
    latest |= time_span(now)
    latest["trained_on"] = trained_on(now)
    return [*parts, latest]


def staged_parts(provenance: Path, trained_now: set[str]) -> list[dict]:
    """The parts of a staging folder (its provenance.json's, or the whole ship as one part), once its
    tables hold exactly the runs trained now: anything else would credit one part with another's runs."""
    staged = run_dirs(provenance.parent / "tables")
    if staged != trained_now:
        extra, missing = sorted(staged - trained_now), sorted(trained_now - staged)
        sys.exit(
            f"--staged {provenance}: its tables hold other runs than the ones trained now"
            f" (only staged: {extra[:3]}; only trained now: {missing[:3]})"
        )
    info = json.loads(provenance.read_text())
    return info.get("parts") or [{k: v for k, v in info.items() if k != "scale"}]


def _seeds(runs: pd.DataFrame) -> str:
    return study_paths.seed_spec(sorted({int(s) for s in runs["seed"]})) if "seed" in runs and len(runs) else ""


def _methods(runs: pd.DataFrame) -> list[str]:
    return sorted(set(runs["method"])) if "method" in runs else []


def _commit_of(runs: pd.DataFrame):
    commits = {seg.get("commit") for _, run in runs.iterrows() for seg in _segments(run)}
    commits.discard(None)
    return commits.pop() if len(commits) == 1 else sorted(commits) or None


def ship_actors(results: Path, dest: Path, dirs: list[str]) -> list[Path]:
    """Each run's actor.pt and run.json, from RESULTS/runs/<id>/ to DEST/actors/<id>/."""
    written = []
    for d in sorted(dirs):
        rel = Path(d).relative_to("results/runs") if d.startswith("results/runs/") else Path(d)
        for name in ("actor.pt", "run.json"):
            src = results / "runs" / rel / name
            if not src.is_file():
                sys.exit(f"--actors: {src} is missing (ship from the results/ that trained the runs)")
            target = dest / "actors" / rel / name
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, target)
            written.append(target)
    return written


def _keepable(dest: Path) -> list[Path]:
    """DEST's files that a rebuild from its tables cannot write: Figure 1's renders, and tidy tables."""
    from td3workflow import exhibits

    renders = {f for ex in exhibits.EXHIBITS if ex.from_actors for _, f, _ in ex.files()}
    figures = [f for f in (dest / "figures").glob("**/*") if f.is_file() and f.name in renders]
    tidy = tuple(f"_{kind}.csv" for kind in study_paths.TIDY_KINDS)
    return figures + [f for f in (dest / "tables").glob("**/*") if f.is_file() and f.name.endswith(tidy)]


def ship(results: Path, dest: Path) -> list[Path]:
    """Copy exhibits and tidy tables, each task's in its own folder as under results/ (Hopper-v5/...);
    return the files written. DEST's old figures/tables go first."""
    written = []
    for sub, patterns in (("figures", ["*.png"]), ("tables", ["*.csv", "*.md"])):
        out = dest / sub
        if out.exists():
            shutil.rmtree(out)
        out.mkdir(parents=True)
        for pattern in patterns:
            for f in sorted((results / sub).glob(f"**/{pattern}")):
                target = out / f.relative_to(results / sub)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(f, target)
                written.append(target)
    return written


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--results", type=Path, default=Path("results"), help="the finished scale's results/ folder")
    p.add_argument("--dest", type=Path, required=True, help="e.g. docs/results/verify")
    p.add_argument("--scale", default="verify")
    p.add_argument("--command", default="bash workflow/setup.sh && .venv/bin/snakemake --cores 2 --config scale=verify")
    p.add_argument("--wall-s", type=float, required=True, help="wall-clock seconds of the command")
    p.add_argument(
        "--trained-commit",
        help="the commit the runs trained at, if the exhibits were built at a later one (default: the td3core"
        " commits the runs record in run.json's trained_on, else this commit)",
    )
    p.add_argument(
        "--retrained",
        help="comma-separated experiments retrained (the rest as DEST shipped them): adds a `retrained` entry",
    )
    p.add_argument(
        "--extended",
        action="store_true",
        help="RESULTS extends DEST's own tables (tables_from=DEST/tables): provenance lists both parts",
    )
    p.add_argument(
        "--rebuilt",
        action="store_true",
        help="RESULTS rebuilt DEST's exhibits from its own tables (tables_from=DEST/tables), training nothing:"
        " the runs' provenance stays, `commit` becomes this one (the exhibits') and `rebuilt` records it",
    )
    p.add_argument(
        "--actors",
        action="store_true",
        help="also ship the actor.pt and run.json of every run trained now (DEST/actors/): all of RESULTS' runs,"
        " or with --extended those DEST's tables lacked",
    )
    p.add_argument(
        "--staged",
        type=Path,
        help="with --extended: the provenance.json of the staging folder the runs trained now were shipped to"
        " in parts; its parts go under the extension's `staged`",
    )
    p.add_argument(
        "--actors-runs",
        type=Path,
        help="with --retrained: the runs table (RESULTS/tables/<task>/<experiment>_runs.csv of the run folders)"
        " of the source runs retrained for the actors a fixed-policy experiment fixes; those runs are not"
        " shipped (DEST keeps its own), their cost and machines go in the entry's `actors`",
    )
    return p


def refuse_nonsense(a) -> None:
    """Exit naming the option where the arguments cannot ship: before anything is read or written."""
    for sub in ("figures", "tables"):
        if not (a.results / sub).is_dir():
            sys.exit(f"--results {a.results}: no {sub}/ folder; run the scale first")
    base = a.dest / "provenance.json"
    if a.retrained and not base.exists():
        sys.exit(f"--retrained: {base} does not exist (nothing shipped to add to)")
    if a.actors_runs and not (a.retrained and a.actors_runs.is_file()):
        sys.exit(f"--actors-runs {a.actors_runs}: " + ("no such file" if a.retrained else "needs --retrained"))
    if (a.extended or a.rebuilt) and not base.exists():
        sys.exit(f"--extended/--rebuilt: {base} does not exist (nothing shipped to extend or rebuild)")
    if sum(map(bool, (a.extended, a.rebuilt, a.retrained))) > 1:
        sys.exit("--extended, --rebuilt and --retrained exclude each other")
    if a.staged and not (a.extended and a.staged.is_file()):
        sys.exit(f"--staged {a.staged}: " + ("no such file" if a.extended else "needs --extended"))
    if a.actors and (a.rebuilt or a.retrained):
        sys.exit("--actors: with --rebuilt or --retrained (it ships runs trained now: a first ship, or --extended)")


def extended_info(a, old_info: dict, old_dirs: set, commit: str, machine: str, staged) -> dict:
    """An extension's provenance: DEST's parts and this one (extended_parts), the cost of all of them."""
    new_part = {"command": a.command, "commit": commit, "machine": machine, "wall_seconds": round(a.wall_s)}
    if a.trained_commit:
        new_part["trained_commit"] = a.trained_commit
    parts = extended_parts(old_info, old_dirs, a.dest / "tables", new_part)
    if staged is not None:
        parts[-1]["staged"] = staged
    info = {
        "scale": a.scale,
        "command": a.command,
        "commit": commit,
        "trained_commit": [p["trained_commit"] for p in parts],
        "machine": machine,
        "wall_seconds": sum(p["wall_seconds"] for p in parts),
        **cost(a.dest / "tables"),
        "parts": parts,
    }
    if (where := trained_on(a.dest / "tables")) is not None:
        info["trained_on"] = where
    return info


def retrained_info(a, commit: str, machine: str) -> dict:
    """DEST's provenance with a `retrained` entry for the experiments retrained now."""
    experiments = a.retrained.split(",")
    info = json.loads((a.dest / "provenance.json").read_text())
    entry = {"experiments": experiments, "commit": commit, "machine": machine, "wall_seconds": round(a.wall_s)}
    entry.update(cost(a.dest / "tables", experiments))
    if (where := trained_on(a.dest / "tables", experiments)) is not None:
        entry["trained_on"] = where
    if a.actors_runs:
        entry["actors"] = actors_entry(pd.read_csv(a.actors_runs))
    info["retrained"] = [*info.get("retrained", []), entry]
    info.update(cost(a.dest / "tables"))
    return info


def first_info(a, commit: str, machine: str) -> dict:
    """A first ship's provenance: the command, the commits, the machine, the cost and the runs' span."""
    info = {
        "scale": a.scale,
        "command": a.command,
        "commit": commit,  # the exhibits' (and, unless trained_commit says otherwise, the runs')
        "trained_commit": a.trained_commit or trained_commit(a.dest / "tables") or commit,
        "machine": machine,
        "wall_seconds": round(a.wall_s),
        **cost(a.dest / "tables"),
    }
    info |= time_span(_runs(a.dest / "tables"))
    if (where := trained_on(a.dest / "tables")) is not None:
        info["trained_on"] = where  # what the runs themselves record, machine by machine
    return info


def main(argv=None) -> int:
    a = parser().parse_args(argv)
    refuse_nonsense(a)
    base = a.dest / "provenance.json"
    old_info = json.loads(base.read_text()) if a.extended or a.rebuilt else None
    old_dirs = run_dirs(a.dest / "tables") if a.extended or a.rebuilt else set()
    if a.rebuilt and old_dirs != run_dirs(a.results / "tables"):
        sys.exit(f"--rebuilt: {a.results}/tables holds other runs than {a.dest}/tables (an extension: --extended)")
    # The runs an extension adds (their actors ship with --actors); --staged is checked against them
    # before anything is written to DEST.
    trained_now = run_dirs(a.results / "tables") - old_dirs if a.extended else set()
    staged = staged_parts(a.staged, trained_now) if a.staged else None
    # A rebuild from tables (tables_from) writes neither the tidy tables no exhibit reads nor Figure 1's
    # renders (they film the runs' actors): a retrain, a rebuild or an extension keeps those of DEST's
    # (renamed or retired exhibits are not kept: the rebuild is every exhibit there is).
    kept = {}
    if a.retrained or a.rebuilt or a.extended:
        kept = {f: f.read_bytes() for f in _keepable(a.dest)}
    repo = Path(__file__).resolve().parents[2]
    commit = git_commit(repo)  # before shipping: its own writes would make every checkout "-dirty"
    written = ship(a.results, a.dest)
    for f, data in kept.items():
        if f not in written:
            f.parent.mkdir(parents=True, exist_ok=True)
            f.write_bytes(data)
            written.append(f)
    machine = this_machine()
    if a.extended:
        info = extended_info(a, old_info, old_dirs, commit, machine, staged)
        if a.actors:
            written += ship_actors(a.results, a.dest, sorted(trained_now))
    elif a.rebuilt:
        info = old_info | {"commit": commit}
        info["rebuilt"] = [*old_info.get("rebuilt", []), {"commit": commit, "machine": machine}]
    elif a.retrained:
        info = retrained_info(a, commit, machine)
    else:
        info = first_info(a, commit, machine)
        if a.actors:
            written += ship_actors(a.results, a.dest, sorted(run_dirs(a.dest / "tables")))
    base.write_text(json.dumps(info, indent=2) + "\n")
    size = sum(f.stat().st_size for f in written)
    print(f"shipped {len(written)} files ({size / 2**20:.1f} MiB) to {a.dest}; provenance: {json.dumps(info)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
