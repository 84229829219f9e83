"""What the workflow's tests share: snakemake run on a folder of its own, what its dry runs plan, the
smoke scale's config, and the workflow's scripts and tools loaded from their files.

Workflow runs use `--directory` into a temporary folder, so the repository's results/ is never touched.
The library is a package (td3workflow, installed by workflow/setup.sh); the exhibit scripts
(workflow/scripts, run by Snakemake's `script:`) and the command-line tools (workflow/tools, run as
`python workflow/tools/NAME.py`) are files, not packages: `script(NAME)` and `tool(NAME)` load one as
a module, once, for the tests that call its functions.
"""

from __future__ import annotations

import functools
import importlib.util
import os
import re
import subprocess
import sys
from datetime import datetime
from pathlib import Path
from types import ModuleType

from td3workflow import exhibits, study_config

REPO = Path(__file__).resolve().parents[1]

# Every exhibit's files (folder, file, caption stem), from the registry the workflow builds them from.
EXHIBIT_FILES = [f for ex in exhibits.EXHIBITS for f in ex.files()]
# The horizon scale's configurations (under results/runs/, each at 45k steps): TD3 and its ablations.
HORIZON = ["td3/tau0.005_d2", "td3/tau0.005_d1", "td3-cdq/tau0.005_d2", "td3-tps/tau0.005_d2"]


def repo_git(*args) -> str:
    """git in this repository: the tests that date a plan or a tool against its runs' times."""
    return subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True, check=True).stdout.strip()


def is_shallow() -> bool:
    """A shallow clone has no history to date a committed file by."""
    return repo_git("rev-parse", "--is-shallow-repository") == "true"


def utc(stamp: str) -> datetime:
    """A time as run.json and git's %cI write it ('2026-12-25T07:28:28Z', '...+00:00'), comparable."""
    return datetime.fromisoformat(stamp.replace("Z", "+00:00"))


@functools.cache
def _load(folder: str, name: str) -> ModuleType:
    path = REPO / "workflow" / folder / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # as an import would: dataclasses and pickle look a module up by name
    spec.loader.exec_module(module)  # not as __main__: a script's job body does not run
    return module


def script(name: str) -> ModuleType:
    """workflow/scripts/NAME.py as a module (its functions; a job's body runs under `__main__` only)."""
    return _load("scripts", name)


def tool(name: str) -> ModuleType:
    """workflow/tools/NAME.py as a module (its functions; its command line runs under `__main__` only)."""
    return _load("tools", name)


def wrong_python_first(workdir: Path) -> dict:
    """An environment whose PATH starts with a `python`/`python3` that fails loudly: every job
    of the workflow must use the interpreter running snakemake, never the first one on PATH."""
    fake = workdir.parent / f"{workdir.name}-wrong-python"
    fake.mkdir(parents=True, exist_ok=True)
    for name in ("python", "python3"):
        (fake / name).write_text("#!/bin/sh\necho 'a job ran the python3 first on PATH' >&2\nexit 97\n")
        (fake / name).chmod(0o755)
    return {**os.environ, "PATH": f"{fake}{os.pathsep}{os.environ.get('PATH', '')}"}


def snakemake_command(workdir: Path, *args) -> list[str]:
    """This interpreter's snakemake on the repository's Snakefile, run in `workdir`, with `args`."""
    return [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--directory", str(workdir), *args]


def snakemake(*args, workdir: Path, check=True, timeout=3600):
    cmd = snakemake_command(workdir, *args)
    proc = subprocess.run(
        cmd, cwd=REPO, capture_output=True, text=True, timeout=timeout, env=wrong_python_first(workdir)
    )
    out = proc.stdout + proc.stderr
    if check and proc.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{out[-6000:]}")
    return proc.returncode, out


def planned_train_dirs(dry_run_output: str) -> list[str]:
    """The run folders of every `python -m td3core train --seeds S --out DIR/seed{seed}` a dry run
    would execute (printshellcmds): one group job trains several runs."""
    from td3core.config import parse_seeds

    jobs = re.findall(r"python -m td3core train .*?--seeds (\S+) --out (\S+)", dry_run_output)
    return [out.replace("{seed}", str(s)) for seeds, out in jobs for s in parse_seeds(seeds)]


def train_jobs(rules: dict) -> dict:
    """The training rules (one per group, train_<group>) among a dry run's planned rules."""
    return {r: n for r, n in rules.items() if r.startswith("train_")}


def planned_rules(dry_run_output: str) -> dict:
    """{rule: count} from the dry run's job-stats table."""
    table = dry_run_output.split("Job stats:")[-1]
    rows = re.findall(r"^(\w+)\s+(\d+)$", table, flags=re.M)
    return {r: int(n) for r, n in rows if r != "total"}


def dry_run_jobs(out: str) -> dict:
    """{output file of a job: its shell command or rule} from a dry run with printshellcmds."""
    jobs = {}
    for block in out.split("\n\n"):
        outputs = re.search(r"^\s+output: (.+)$", block, flags=re.M)
        command = re.search(r"^Shell command: (python -m td3core .+)$", block, flags=re.M)
        rule = re.search(r"^(?:local)?rule (\w+):", block, flags=re.M)
        if outputs and rule:
            for f in outputs.group(1).split(", "):
                jobs[f.removesuffix(" (update)")] = command.group(1) if command else rule.group(1)
    return jobs


def smoke_config(workdir: Path) -> list[str]:
    """--configfile with config.yaml as it was when the smoke run started (then scale=smoke), so
    that an edit of config.yaml while the tests run does not look like a parameter change."""
    return ["--configfile", str(workdir / "config.snapshot.yaml"), "--config", "scale=smoke"]


def smoke_study(workdir: Path) -> dict:
    return study_config.load_config(workdir / "config.snapshot.yaml", scale="smoke")
