"""The benchmarks run and print their tables (a reduced form; never a speed assertion), and leave no
baseline worktree behind, even when an earlier run was killed."""

import importlib.util
import json
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from td3core import products

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow  # trains
def test_train_speed_prints_a_side_by_side_table(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            "benchmarks/train_speed.py",
            "--steps",
            "40",
            "--reps",
            "2",
            "--threads",
            "1",
            "--impls",
            "ours,authors",
            "--members",
            "1,3",
            "--json",
            str(tmp_path / "m.json"),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    rows = {
        tuple(c[:5]): c
        for line in out.stdout.splitlines()
        if line.startswith(("| ours", "| authors"))
        for c in [[x.strip() for x in line.split("|")[1:-1]]]
    }
    # Every implementation on the default path, and on the path auto chooses here when it is another.
    paths = list(dict.fromkeys(["default", products.choose("auto", "cpu")[0]]))
    ours = [("ours", path, p, k, "1") for path in paths for p in ("fp32", "bf16") for k in ("1", "3")]
    assert set(rows) == {*ours, *(("authors", path, "fp32", "1", "1") for path in paths)}
    for key in ours:
        cells = rows[key]
        assert float(cells[5]) > 0 and 0 < float(cells[6].rstrip("%")) <= 100
        assert re.fullmatch(r"\d+\.\d\dx \(\d+\.\d\d-\d+\.\d\d\)", cells[7]), cells[7]  # ratio (min-max)
    assert len(json.loads((tmp_path / "m.json").read_text())["ours/fp32/3/1/default"]) == 2


@pytest.mark.slow  # trains
def test_train_speed_compares_each_product_path_with_the_default_one():
    try:
        products.environment("mkl-isa")
    except products.Unavailable as e:
        pytest.skip(f"mkl-isa cannot be built here: {e}")
    args = ["--steps", "30", "--reps", "2", "--impls", "ours", "--members", "1", "--precisions", "fp32"]
    cmd = [sys.executable, "benchmarks/train_speed.py", *args, "--products", "default,mkl-isa"]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-2000:]
    header = next(line for line in out.stdout.splitlines() if line.startswith("| implementation"))
    assert header.rstrip(" |").endswith("vs default path")
    rows = {
        c[1]: c
        for line in out.stdout.splitlines()
        if line.startswith("| ours")
        for c in [[x.strip() for x in line.split("|")[1:-1]]]
    }
    assert set(rows) == {"default", "mkl-isa"}
    assert re.fullmatch(r"\d+\.\d\dx \(\d+\.\d\d-\d+\.\d\d\)", rows["mkl-isa"][-1]), rows["mkl-isa"]
    assert rows["default"][-1] == ""  # the default path is not compared with itself
    bad = subprocess.run([*cmd[:-1], "fastest"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert bad.returncode and "--products: fastest not among default, mkl-isa" in bad.stderr


@pytest.mark.slow  # trains
def test_product_floor_prints_each_paths_rate_and_the_floor(tmp_path):
    cmd = [sys.executable, "benchmarks/product_floor.py", "--reps", "1", "--seconds", "0.2", "--steps", "30"]
    out = subprocess.run(
        [*cmd, "--json", str(tmp_path / "f.json")], cwd=ROOT, capture_output=True, text=True, timeout=900
    )
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads((tmp_path / "f.json").read_text())
    kernels = got["kernels"]
    # The floor is the fastest fp32 rate measured, for each batch of products.
    for k in ("1", "10"):
        fp32 = [v[0] for key, v in kernels.items() if key.startswith("fp32") and key.endswith(f"/K{k}")]
        assert got["floor"][k] == max(fp32) > 0
    assert "fp32 bmm, default/K1" in kernels and got["update_flops"] > 1e7  # TD3's update: tens of MFLOP
    assert "**fp32 floor**" in out.stdout and "| default |" in out.stdout


@pytest.mark.slow  # trains
def test_train_speed_measures_a_baseline_commit_beside_this_checkout():
    """--baseline REV: the same command from a worktree of REV, alternating with this checkout's,
    a paired ratio per row, and no worktree left behind."""
    args = ["--steps", "30", "--reps", "1", "--impls", "ours", "--members", "1", "--precisions", "fp32"]
    cmd = [sys.executable, "benchmarks/train_speed.py", *args, "--products", "default", "--baseline", "HEAD"]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "CPU: " in out.stdout and "--precision auto chooses" in out.stdout
    rows = {
        c[0]: c
        for line in out.stdout.splitlines()
        if line.startswith("| ours")
        for c in [[x.strip() for x in line.split("|")[1:-1]]]
    }
    assert set(rows) == {"ours", "ours@HEAD"}
    assert re.fullmatch(r"\d+\.\d\dx \(\d+\.\d\d-\d+\.\d\d\)", rows["ours"][-1]), rows["ours"]
    assert rows["ours@HEAD"][-1] == ""
    worktrees = subprocess.run(["git", "worktree", "list"], cwd=ROOT, capture_output=True, text=True).stdout
    assert "train_speed_baseline" not in worktrees


@pytest.mark.slow  # trains
def test_value_measurement_and_memory_print_their_tables():
    out = subprocess.run(
        [
            sys.executable,
            "benchmarks/value_measurement.py",
            "--members",
            "1,2",
            "--states",
            "200",
            "--rollouts",
            "10",
            "--horizon",
            "20",
            "--reps",
            "1",
            "--baseline",
            "HEAD",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    # --baseline: the same measurement from a worktree of HEAD, a paired ratio on this checkout's rows.
    base = [line.split("|")[1:-1] for line in out.stdout.splitlines() if re.match(r"\| \d+ \| ours@HEAD \|", line)]
    assert len(base) == 2 and all(r[-1].strip() == "" for r in base)
    worktrees = subprocess.run(["git", "worktree", "list"], cwd=ROOT, capture_output=True, text=True).stdout
    assert "value_measurement_baseline" not in worktrees
    rows = [line.split("|")[1:-1] for line in out.stdout.splitlines() if re.match(r"\| \d+ \| ours \|", line)]
    assert all(re.fullmatch(r" \d+\.\d\dx ", r[-1]) for r in rows), rows
    assert [int(r[0]) for r in rows] == [1, 2] and all(float(r[2]) > 0 for r in rows)
    # Where the time goes: physics, the policy's forward passes and the rest add up to the whole.
    shares = [[float(x.strip(" %")) for x in r[7:10]] for r in rows]
    assert all(95 <= sum(s) <= 102 and s[0] > 0 and s[1] > 0 for s in shares), shares
    out = subprocess.run(
        [sys.executable, "benchmarks/memory.py", "--members", "2", "--capacity", "5000"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "| buffer full (2 x 5,000 transitions) |" in out.stdout and "after saving a checkpoint" in out.stdout


def test_value_measurement_on_a_terminating_task_counts_its_copy_steps():
    cmd = [sys.executable, "benchmarks/value_measurement.py", "--env-id", "Hopper-v5", "--members", "1"]
    cmd += ["--states", "100", "--rollouts", "5", "--horizon", "50", "--reps", "1", "--final"]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "on Hopper-v5 (final)" in out.stdout
    row = next(line.split("|")[1:-1] for line in out.stdout.splitlines() if re.match(r"\| 1 \| ours \|", line))
    # Two rollout sets (plain and smoothed) of 5 rollouts, each ended by a fall or the horizon.
    assert 10 <= int(row[5].replace(",", "")) <= 2 * 5 * 50 and float(row[6]) > 0


# --- --baseline's worktree: removed on the way out, and what a killed run left removed by the next ---------


def baseline_worktree_module():
    spec = importlib.util.spec_from_file_location("baseline_worktree", ROOT / "benchmarks/baseline_worktree.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def git(*args, cwd) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True, text=True).stdout


def a_repository(tmp_path: Path) -> Path:
    """A repository of one commit, so that no worktree of this checkout is ever added or removed here."""
    repo = tmp_path / "repo"
    repo.mkdir()
    git("init", "-q", cwd=repo)
    (repo / "f.txt").write_text("one commit\n")
    git("add", "f.txt", cwd=repo)
    git("-c", "user.name=t", "-c", "user.email=t@example.org", "commit", "-qm", "one", cwd=repo)
    return repo


def worktrees(repo: Path) -> set[Path]:
    out = git("worktree", "list", "--porcelain", cwd=repo)
    return {Path(line.split(" ", 1)[1]).resolve() for line in out.splitlines() if line.startswith("worktree ")}


def test_a_killed_runs_baseline_worktree_is_removed_by_the_next_run(tmp_path):
    """What a SIGKILLed run leaves (its worktree, its owner gone; an older run's, at its folder itself; one
    whose folder was deleted, still registered) is removed before the next run adds its own; a live
    run's worktree and a checkout of another name are kept. No training: the worktree alone."""
    bw = baseline_worktree_module()
    repo = a_repository(tmp_path)
    prefix = "train_speed_baseline_"
    dead = subprocess.Popen(["true"])
    dead.wait()
    killed = tmp_path / f"{prefix}killed"
    killed.mkdir()
    (killed / "owner.pid").write_text(f"{dead.pid}\n")
    git("worktree", "add", "--detach", str(killed / "tree"), "HEAD", cwd=repo)
    older = tmp_path / f"{prefix}older"
    git("worktree", "add", "--detach", str(older), "HEAD", cwd=repo)
    gone = tmp_path / f"{prefix}gone"
    git("worktree", "add", "--detach", str(gone / "tree"), "HEAD", cwd=repo)
    shutil.rmtree(gone)
    live = tmp_path / f"{prefix}live"
    live.mkdir()
    (live / "owner.pid").write_text(f"{os.getpid()}\n")
    git("worktree", "add", "--detach", str(live / "tree"), "HEAD", cwd=repo)
    beside = tmp_path / "part11"
    git("worktree", "add", "--detach", str(beside), "HEAD", cwd=repo)
    assert len(worktrees(repo)) == 6

    kept = {repo.resolve(), (live / "tree").resolve(), beside.resolve()}
    with bw.baseline_worktree(repo, "HEAD", prefix, parent=tmp_path) as tree:
        assert (tree / "f.txt").read_text() == "one commit\n"
        assert tree.parent.name.startswith(prefix)
        assert worktrees(repo) == kept | {tree.resolve()}
    assert worktrees(repo) == kept
    assert not tree.parent.exists() and not killed.exists() and not older.exists()


def test_a_terminated_run_removes_its_baseline_worktree(tmp_path):
    repo = a_repository(tmp_path)
    script = (
        "import importlib.util, time\n"
        f"path = {str(ROOT / 'benchmarks/baseline_worktree.py')!r}\n"
        "spec = importlib.util.spec_from_file_location('baseline_worktree', path)\n"
        "bw = importlib.util.module_from_spec(spec)\n"
        "spec.loader.exec_module(bw)\n"
        "baseline_worktree = bw.baseline_worktree\n"
        f"with baseline_worktree({str(repo)!r}, 'HEAD', 'train_speed_baseline_', parent={str(tmp_path)!r}) as t:\n"
        "    print('TREE', t, flush=True)\n"
        "    time.sleep(120)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        line = next(ln for ln in proc.stdout if ln.startswith("TREE "))
        tree = Path(line.split(" ", 1)[1].strip())
        assert (tree / "f.txt").is_file()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=120) == 128 + signal.SIGTERM
    finally:
        proc.kill()
    assert worktrees(repo) == {repo.resolve()}
    assert not tree.parent.exists()


@pytest.mark.slow
def test_group_quality_compares_the_mkl_isa_group_with_the_default_one(tmp_path):
    try:
        products.environment("mkl-isa")
    except products.Unavailable as e:
        pytest.skip(f"mkl-isa cannot be built here: {e}")
    args = ["--seeds", "0-1", "--steps", "1200", "--single-seeds", "none", "--no-bf16", "--mkl-isa"]
    cmd = [sys.executable, "benchmarks/group_quality.py", "--out", str(tmp_path), *args]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=1800)
    assert out.returncode == 0, out.stderr[-2000:]
    arms = {line.split("|")[1].strip() for line in out.stdout.splitlines() if line.startswith("| group")}
    assert arms == {"group fp32", "group fp32 mkl-isa"}  # no bf16 group, as asked
    assert "group fp32 mkl-isa - group fp32: " in out.stdout
    info = json.loads((tmp_path / "group_fp32_mkl-isa" / "seed1" / "run.json").read_text())
    assert info["products"] == "mkl-isa" and info["completed_steps"] == 1200
