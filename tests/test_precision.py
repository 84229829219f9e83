"""--precision auto: the CPU kind picks the path, a run records it, and a run keeps the one it chose."""

import json
import os
import subprocess
from datetime import UTC, datetime
from pathlib import Path

import pandas as pd
import pytest
import torch
from test_train import _partial_checkpoint
from train_cli import train_cli as cli
from workflow_support import script, tool

from td3core import products, resume
from td3core import train as train_module
from td3core.agent import TD3Agent
from td3core.config import ConfigError, resolve
from td3core.options import RunOptions
from td3core.runtime import CpuKind, choose_precision, code_commit, cpu_kind, git_commit
from td3core.train import train

ROOT = Path(__file__).resolve().parents[1]

CPU = torch.device("cpu")
KINDS = {
    "amx": CpuKind("Intel Xeon (mocked)", "AVX512", amx=True, avx512_bf16=True),
    "avx512_bf16": CpuKind("AMD EPYC (mocked)", "AVX512", amx=False, avx512_bf16=True),
    "neither": CpuKind("Intel Xeon Skylake (mocked)", "AVX512", amx=False, avx512_bf16=False),
    "avx2 only": CpuKind("old CPU (mocked)", "AVX2", amx=False, avx512_bf16=False),
}


@pytest.mark.parametrize(
    "kind, precision", [("amx", "bf16"), ("avx512_bf16", "bf16"), ("neither", "fp32"), ("avx2 only", "fp32")]
)
def test_the_cpu_kind_chooses_the_precision(kind, precision):
    chosen, why = choose_precision(CPU, KINDS[kind])
    assert chosen == precision and KINDS[kind].model in why
    assert choose_precision(torch.device("cuda"), KINDS[kind])[0] == "bf16"


def test_this_machine_is_described_by_what_torch_sees():
    kind = cpu_kind()
    assert kind.capability == torch.backends.cpu.get_cpu_capability()
    assert kind.amx == torch.cpu._is_amx_tile_supported()
    assert str(kind).startswith(kind.model)


def test_an_unknown_precision_is_named_and_auto_must_be_resolved_before_an_agent():
    with pytest.raises(ConfigError, match="precision: must be one of fp32, bf16, auto"):
        resolve("td3", {"precision": "fp16"})
    with pytest.raises(ValueError, match="precision: 'auto' must be resolved"):
        TD3Agent(resolve("td3", {"precision": "auto"}), [0], 11, 2, 1.0)


def _mock_cpu(monkeypatch, kind):
    monkeypatch.setattr(resume, "choose_precision", lambda device: choose_precision(device, KINDS[kind]))


def test_auto_trains_the_chosen_path_and_records_it(tmp_path, monkeypatch):
    """auto on a (mocked) CPU with bf16 instructions is bf16: the numbers of an explicit bf16 run."""
    cfg = resolve("td3", {"hidden": "64,64", "batch_size": 32, "start_steps": 200, "total_steps": 500})
    cfg_auto, cfg_bf16 = (resolve("td3", {**cfg.to_dict(), "precision": p}) for p in ("auto", "bf16"))
    _mock_cpu(monkeypatch, "avx512_bf16")
    lines = []
    (info,) = train(cfg_auto, [0], RunOptions(out=tmp_path / "auto"), log=lines.append)
    assert info["precision"] == "bf16" and info["config"]["precision"] == "bf16"
    assert info["precision_choice"].startswith("auto: bf16 products on avx512_bf16")
    assert info["cpu"] == str(cpu_kind())
    assert "precision bf16 (auto: bf16 products on avx512_bf16" in lines[0]
    train(cfg_bf16, [0], RunOptions(out=tmp_path / "bf16"), log=lambda s: None)
    assert (tmp_path / "auto" / "evaluations.csv").read_bytes() == (tmp_path / "bf16" / "evaluations.csv").read_bytes()
    # On a CPU without bf16 instructions auto is fp32: other numbers.
    _mock_cpu(monkeypatch, "neither")
    (info,) = train(cfg_auto, [0], RunOptions(out=tmp_path / "fp32"), log=lambda s: None)
    assert info["precision"] == "fp32"
    assert (tmp_path / "fp32" / "evaluations.csv").read_bytes() != (tmp_path / "bf16" / "evaluations.csv").read_bytes()


def test_a_finished_auto_run_keeps_its_precision_on_another_cpu(tmp_path, monkeypatch):
    """Finished in bf16, asked again with auto where fp32 would be chosen: not retrained, not an error;
    asked again with an explicit fp32: an error naming precision, and the run is kept."""
    cfg = resolve("td3", {"hidden": "32,32", "batch_size": 32, "start_steps": 200, "total_steps": 400})
    auto = resolve("td3", {**cfg.to_dict(), "precision": "auto"})
    _mock_cpu(monkeypatch, "amx")
    train(auto, [0, 1], RunOptions(out=tmp_path / "seed{seed}"), log=lambda s: None)
    before = (tmp_path / "seed0" / "evaluations.csv").read_bytes()
    _mock_cpu(monkeypatch, "neither")
    lines = []
    assert train(auto, [0, 1], RunOptions(out=tmp_path / "seed{seed}"), log=lines.append) == []
    assert any("not retrained" in line for line in lines)
    with pytest.raises(ValueError, match=r"precision \(saved 'bf16', now 'fp32'\)"):
        train(cfg, [0, 1], RunOptions(out=tmp_path / "seed{seed}"), log=lambda s: None)
    assert (tmp_path / "seed0" / "evaluations.csv").read_bytes() == before


@pytest.mark.slow  # trains
def test_a_resumed_auto_run_keeps_its_checkpoints_precision(tmp_path):
    """A checkpoint made in bf16 resumes in bf16 under auto whatever this CPU would choose, so that it
    computes what it would have uninterrupted; an explicit fp32 refuses it by name."""
    out = _partial_checkpoint(tmp_path, "--precision", "bf16")
    p = cli(out, "--total-steps", "100000", "--checkpoint-every", "300", "--precision", "fp32", check=False)
    assert p.returncode != 0 and "precision" in p.stderr and "checkpoint.pt" in p.stderr
    p = cli(out, "--total-steps", "600", "--checkpoint-every", "300", "--precision", "auto")
    assert "resumed from" in p.stdout and "precision bf16 (auto: the checkpoint's)" in p.stdout
    assert json.loads((out / "run.json").read_text())["precision"] == "bf16"


def test_a_run_resumed_on_another_machine_says_so_and_records_both(tmp_path, monkeypatch):
    """Numbers are reproducible per machine: a checkpoint resumed on another CPU kind warns, and
    run.json's trained_on (and the shipped provenance, machine by machine) holds both machines."""
    aggregate_runs = script("aggregate_runs")
    ship_results = tool("ship_results")

    out = _partial_checkpoint(tmp_path)  # written on this machine, stopped at step 300
    here, there = str(cpu_kind()), str(KINDS["avx2 only"])
    monkeypatch.setattr(train_module, "machine", lambda device: there)
    cfg = resolve("td3", {"hidden": "32,32", "batch_size": 32, "start_steps": 200, "eval_every": 500})
    cfg = resolve("td3", {**cfg.to_dict(), "eval_episodes": 2, "total_steps": 600, "checkpoint_every": 300})
    lines = []
    (info,) = train(cfg, [0], RunOptions(out=out), log=lines.append)
    (warning,) = [line for line in lines if line.startswith("WARNING")]
    assert f"resuming at step 300 on {there}" in warning and f"written on {here}" in warning
    first, second = info["trained_on"]
    started = first.pop("started_at")
    # products: the product path each process multiplied on (td3core.products), which a resume keeps.
    path = products.active()
    assert first == {"machine": here, "products": path, "commit": code_commit(), "from_step": 0, "from_seconds": 0.0}
    assert second["machine"] == there and second["from_step"] == 300 and second["commit"] == code_commit()
    assert second["products"] == path
    assert 0 < second["from_seconds"] < info["total_seconds"]
    # UTC times, in order: the run started with its first process and finished after its second began.
    times = [datetime.strptime(t, "%Y-%m-%dT%H:%M:%SZ") for t in (started, second["started_at"], info["finished_at"])]
    assert info["started_at"] == started and times == sorted(times)
    assert abs((datetime.now(UTC).replace(tzinfo=None) - times[-1]).total_seconds()) < 600

    tables = tmp_path / "tables"
    tables.mkdir()
    row = {**aggregate_runs.flatten_run_json(info), "run_dir": str(out)}
    pd.DataFrame([row]).to_csv(tables / "ablations_runs.csv", index=False)
    machines = {m["machine"]: m for m in ship_results.trained_on(tables)}
    assert machines.keys() == {here, there}
    assert (machines[here]["resumed_here"], machines[there]["resumed_here"]) == (0, 1)
    assert machines[here]["runs"] == machines[there]["runs"] == 1
    hours = machines[here]["core_hours"] + machines[there]["core_hours"]
    assert hours == pytest.approx(ship_results.cost(tables)["core_hours"], abs=0.011)
    assert machines[there]["precision"] == [info["precision"]]
    assert machines[here]["commits"] == machines[there]["commits"] == [str(code_commit())]
    assert ship_results.trained_commit(tables) == code_commit()


def test_every_resume_has_its_own_entry_and_another_commit_or_machine_is_logged():
    a = {"machine": "A", "commit": "c1"}
    state = {"trained_on": [{**a, "from_step": 0, "from_seconds": 0.0}], "elapsed_s": 5.0}
    lines = []
    # Its own machine and commit: an entry of the same shape from the checkpoint's step, and nothing logged.
    again = {**a, "started_at": "2026-01-02T00:00:00Z"}
    (first, new) = resume.trained_on_so_far(state, again, 300, lines.append)
    assert first == state["trained_on"][0] and not lines
    assert list(new.items()) == [*again.items(), ("from_step", 300), ("from_seconds", 5.0)]
    # Another commit on the same machine: a new entry and a note, not a warning.
    (_, new) = resume.trained_on_so_far(state, {"machine": "A", "commit": "c2"}, 300, lines.append)
    assert new == {"machine": "A", "commit": "c2", "from_step": 300, "from_seconds": 5.0}
    assert "with td3core at c2" in lines[0] and "written at c1" in lines[0] and "WARNING" not in lines[0]
    # A checkpoint from before the record: the earlier steps' machine is unknown, and the log says so.
    (old, new) = resume.trained_on_so_far({"elapsed_s": 5.0}, a, 300, lines.append)
    assert old["machine"] is None and new == {**a, "from_step": 300, "from_seconds": 5.0}
    assert "does not record" in lines[1] and lines[1].startswith("WARNING")


def test_the_td3core_commit_is_the_last_to_change_it_and_says_when_td3core_is_edited(tmp_path, monkeypatch):
    """git_commit: the last commit that changed the path asked about, "-dirty" only for its own edits."""
    for var in [v for v in os.environ if v.startswith("GIT_")]:
        monkeypatch.delenv(var)  # e.g. GIT_DIR from a hook running the tests
    monkeypatch.setenv("GIT_CEILING_DIRECTORIES", str(tmp_path.parent))  # tmp_path inside a checkout
    git = lambda *args: subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)  # noqa: E731
    commit = lambda message: git(  # noqa: E731
        "-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false", "-c", "core.hooksPath=/dev/null",
        "commit", "-q", "-am", message,
    )  # fmt: skip
    assert git_commit(tmp_path) is None  # not a checkout
    git("init", "-q")
    (tmp_path / "td3core").mkdir()
    (tmp_path / "td3core" / "agent.py").write_text("x = 1\n")
    (tmp_path / "README.md").write_text("a\n")
    git("add", ".")
    commit("code")
    code = git("rev-parse", "HEAD").stdout.decode().strip()
    (tmp_path / "README.md").write_text("b\n")  # outside td3core: cannot change a run
    assert git_commit(tmp_path / "td3core", only=".") == code and git_commit(tmp_path) == f"{code}-dirty"
    commit("docs")
    docs = git("rev-parse", "HEAD").stdout.decode().strip()
    assert git_commit(tmp_path / "td3core", only=".") == code and git_commit(tmp_path) == docs != code
    (tmp_path / "td3core" / "agent.py").write_text("x = 2\n")
    assert git_commit(tmp_path / "td3core", only=".") == f"{code}-dirty"


def test_this_checkout_records_its_td3core_commit():
    """The runs of a git checkout record a commit, not None (which would pass every test above as None == None)."""
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: runs record no commit")
    last = subprocess.run(["git", "-C", str(ROOT), "log", "-1", "--format=%H", "--", "td3core"], capture_output=True)
    assert code_commit() is not None, f"git failed here: {last.stderr.decode().strip()}"
    assert code_commit().removesuffix("-dirty") == last.stdout.decode().strip()


def test_trained_commit_is_the_one_the_runs_record_or_all_of_them(tmp_path):
    ship_results = tool("ship_results")

    def runs(*trained_on):
        rows = [{"run_dir": f"r{i}", "trained_on": json.dumps(t) if t else None} for i, t in enumerate(trained_on)]
        pd.DataFrame(rows).to_csv(tmp_path / "ablations_runs.csv", index=False)
        return ship_results.trained_commit(tmp_path)

    one = [{"machine": "A", "commit": "c1", "from_step": 0, "from_seconds": 0.0}]
    resumed = [*one, {"machine": "A", "commit": "c2", "from_step": 300, "from_seconds": 5.0}]
    assert runs(one, one) == "c1"
    assert runs(one, resumed) == ["c1", "c2"]
    assert runs(None, one) == ["c1", None]  # a run from before the record: its commit is unknown
    assert runs(None, None) is None  # nothing recorded: the ship falls back to --trained-commit or its own
