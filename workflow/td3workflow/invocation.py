"""What the command line of a `snakemake` invocation asks for, read from its words where Snakemake
tells the Snakefile nothing (--report, the targets: attached to the workflow only after parsing), the
checks of the device it asks for, each refused before any job with a message that names it, and the
rules its DAG runs.
"""

from __future__ import annotations

import shlex

from . import targets


def report_requested(argv: list[str]) -> bool:
    """Whether the command line asks for `--report` of what is built. Not with --report-after-run,
    which builds everything first, nor with targets of its own (results/...): those are the user's."""
    words = argv[1:]
    if any(w.startswith("--report-after-run") for w in words) or any(w.startswith("results/") for w in words):
        return False
    return any(w == "--report" or w.startswith("--report=") for w in words)


def build_command(argv: list[str]) -> str:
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


def report_check(wanted: dict, built: dict, argv: list[str]) -> tuple[str | None, str | None]:
    """(error, note) of `--report` over the exhibits `wanted` of which `built` are there: refused where
    none is (at once, naming the command that builds them, not after a line per missing file), a note
    naming those not built yet where some are."""
    if not built:
        return (
            f"--report: none of the {len(wanted)} exhibits of this build is there yet (results/figures,"
            f" results/tables); build them first with `{build_command(argv)}`, then ask for the report again.",
            None,
        )
    if len(built) < len(wanted):
        missing = sorted({name for name, _ in wanted} - {name for name, _ in built})
        return None, (
            f"td3-reacher: --report: the report shows the {len(built)} of {len(wanted)} exhibits that are built;"
            f" not yet built: {', '.join(missing)} (`{build_command(argv)}` builds them)."
        )
    return None, None


def command_line_check(plan, argv: list[str], report: bool) -> tuple[str | None, str | None]:
    """(error, note) of the command line, before any job: where it asks for the `report`
    (report_requested), over the exhibits of `plan` that are built (report_check); then a target that no
    exhibit or tidy table writes (targets.unknown_target)."""
    note = None
    if report:
        wanted = targets.exhibit_targets(plan)
        error, note = report_check(wanted, targets.built(wanted), argv)
        if error:
            return error, None
    return targets.unknown_target(plan, argv[1:]), note


def planned_rules(workflow) -> set[str] | None:
    """The rules of the jobs `workflow` runs (at onstart, its DAG built); None on another Snakemake's
    internals (then the whole scale counts)."""
    try:
        return {job.rule.name for job in workflow.dag.needrun_jobs()}
    except AttributeError:
        return None


def device_problem(device: str) -> str | None:
    """device=cuda needs a CUDA build of torch (workflow/setup.sh installs the CPU one): refused before any
    job is submitted, not in every job."""
    if device != "cuda":
        return None
    import torch

    if torch.version.cuda is None:
        return (
            f"device=cuda: this environment's torch {torch.__version__} is the CPU build; install a CUDA build"
            " of the same version into .venv first (workflow/slurm/README.md, GPUs), or use device=cpu"
        )
    return None


def gpu_problem(device: str) -> str | None:
    """device=cuda with jobs on this machine needs a GPU here (checked at start-up, when the executor is
    known: a cluster's login node may have none)."""
    if device != "cuda":
        return None
    import torch

    if torch.cuda.is_available():
        return None
    return "device=cuda: torch sees no CUDA device on this machine, where the jobs run"
