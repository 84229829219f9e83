"""A git worktree of a baseline commit for the benchmarks' --baseline, that does not outlive its run.

    with baseline_worktree(ROOT, "HEAD~1", "train_speed_baseline_") as tree:
        ...  # run the baseline's code from `tree`

It lives in a fresh temporary folder named PREFIX..., beside a file with the pid of the process that
owns it, and is removed on the way out: on an exception, Ctrl-C, SIGTERM or SIGHUP too (turned into
SystemExit so that the `finally` runs). A SIGKILL (a test's timeout, the OOM killer) cannot be caught:
before adding its own, each run removes the worktrees an earlier one left, those of its prefix whose
owner is no longer alive, and prunes the registrations of worktrees whose folder is gone (`git
worktree prune`). Worktrees of other names (a checkout beside this one) are never touched.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

OWNER = "owner.pid"  # in the temporary folder: the pid of the process whose worktree it is
TREE = "tree"  # the worktree itself, in the temporary folder


def registered(repo: Path) -> list[Path]:
    """The worktrees git has registered for `repo` (the main one first)."""
    out = subprocess.run(
        ["git", "worktree", "list", "--porcelain"], cwd=repo, capture_output=True, text=True, check=True
    ).stdout
    return [Path(line.split(" ", 1)[1]) for line in out.splitlines() if line.startswith("worktree ")]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def owner_alive(folder: Path) -> bool:
    """Whether the process that made this temporary folder still runs (no owner file: an older run's)."""
    try:
        return _alive(int((folder / OWNER).read_text().strip()))
    except (OSError, ValueError):
        return False


def remove(repo: Path, folder: Path, tree: Path) -> None:
    """Unregister and delete one worktree and its temporary folder, whatever state they are in."""
    subprocess.run(["git", "worktree", "remove", "--force", "--force", str(tree)], cwd=repo, capture_output=True)
    shutil.rmtree(folder, ignore_errors=True)
    subprocess.run(["git", "worktree", "prune"], cwd=repo, capture_output=True)


def prune_stale(repo: Path, prefix: str) -> list[Path]:
    """Remove what earlier runs left: registrations whose folder is gone, and worktrees of `prefix` whose
    owner is no longer alive. Returns the worktrees removed."""
    subprocess.run(["git", "worktree", "prune"], cwd=repo, capture_output=True)
    removed = []
    for tree in registered(repo)[1:]:
        folder = tree.parent if tree.name == TREE else tree  # an older run's worktree was its folder
        if folder.name.startswith(prefix) and not owner_alive(folder):
            remove(repo, folder, tree)
            removed.append(tree)
    return removed


@contextlib.contextmanager
def _signals_raise():
    """SIGTERM and SIGHUP raise SystemExit(128 + signal) while inside (the main thread only)."""

    def leave(signum, _frame):
        raise SystemExit(128 + signum)

    previous = {}
    with contextlib.suppress(ValueError):  # not the main thread: leave the handlers alone
        for sig in (signal.SIGTERM, signal.SIGHUP):
            previous[sig] = signal.signal(sig, leave)
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@contextlib.contextmanager
def baseline_worktree(repo: Path, rev: str, prefix: str, parent: Path | None = None):
    """A detached worktree of `rev` in a fresh folder PREFIX... (under `parent`, default the temporary
    directory), removed on the way out; stale ones of `prefix` removed first (module docstring)."""
    repo = Path(repo)
    for tree in prune_stale(repo, prefix):
        print(f"removed a stale worktree an earlier run left: {tree}", file=sys.stderr, flush=True)
    folder = Path(tempfile.mkdtemp(prefix=prefix, dir=parent))
    (folder / OWNER).write_text(f"{os.getpid()}\n")
    tree = folder / TREE
    with _signals_raise():
        try:
            subprocess.run(["git", "worktree", "add", "--detach", str(tree), rev], cwd=repo, check=True)
            yield tree
        finally:
            remove(repo, folder, tree)
