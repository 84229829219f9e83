"""The product path (td3core.products): how it is chosen, recorded and kept, and that the invariants of
the default path hold on mkl-isa too.

mkl-isa is usable on every CPU kind with a C compiler (MKL then takes its kernels for the CPU's
instruction set: AVX2 on the AVX2-only kinds), so its invariants are tested everywhere it builds,
not only where `auto` chooses it; where it cannot be built they are skipped, saying why.
"""

import json
import os
import subprocess
import sys

import pytest
import torch
from train_cli import TINY, kill_at_first_checkpoint
from train_cli import train_cli as cli
from workflow_support import REPO

from td3core import products
from td3core.products import CpuId

ZEN5 = CpuId("AuthenticAMD", 26, avx512=True)
KINDS = {
    "Zen 5": (ZEN5, "mkl-isa"),
    "Zen 4 (half-width AVX-512)": (CpuId("AuthenticAMD", 25, avx512=True), "default"),
    "Zen 1-3 (AVX2)": (CpuId("AuthenticAMD", 23, avx512=False), "default"),
    "Intel with AVX-512": (CpuId("GenuineIntel", 6, avx512=True), "default"),
    "unknown": (CpuId("unknown", -1, avx512=False), "default"),
}


def mkl_isa_env() -> dict:
    """The environment of a process on mkl-isa (the tests' children inherit it), or a skip saying why not."""
    try:
        env = products.environment("mkl-isa")
    except products.Unavailable as e:
        pytest.skip(f"mkl-isa cannot be built here: {e}")
    return {**env, products.ENV: "mkl-isa"}


@pytest.mark.parametrize("kind", KINDS)
def test_auto_takes_mkl_isa_only_on_full_width_avx512_amd(kind):
    cpu, expected = KINDS[kind]
    path, why = products.auto_path(cpu)
    assert path == expected and why.startswith("auto: ")


def test_an_explicit_path_is_taken_and_cuda_keeps_the_default(monkeypatch):
    monkeypatch.setattr(products, "cpu_id", lambda: ZEN5)
    monkeypatch.setattr(products, "library", lambda: "lib.so")
    assert products.choose("auto", "cpu") == ("mkl-isa", products.auto_path(ZEN5)[1])
    assert products.choose("default", "cpu") == ("default", "asked for")
    assert products.choose("auto", "cuda")[0] == "default"
    with pytest.raises(ValueError, match="products: 'fast'"):
        products.choose("fast", "cpu")


def test_where_the_library_cannot_be_built_the_default_path_says_why(monkeypatch):
    def unavailable():
        raise products.Unavailable("no C compiler ('cc') to build mkl_isa.c")

    monkeypatch.setattr(products, "library", unavailable)
    path, why = products.choose("mkl-isa", "cpu")
    assert path == "default" and "no C compiler" in why and "default path instead" in why


def test_the_library_is_built_where_it_is_missing_and_named_by_its_source(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "prefix", str(tmp_path / "venv"))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    if not products.shutil.which(os.environ.get("CC", "cc")):
        with pytest.raises(products.Unavailable, match="no C compiler"):
            products.library()
        return
    lib = products.library()
    assert lib.parent == tmp_path / "venv" / "lib" / "td3core" and lib.is_file()
    assert products.hashlib.sha256(products.SOURCE.read_bytes()).hexdigest()[:12] in lib.name
    assert products.library() == lib  # built once
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    lib.unlink()
    with pytest.raises(products.Unavailable, match="no-such-compiler"):
        products.library()


def test_a_checkpoint_keeps_its_path_under_auto(tmp_path, monkeypatch):
    monkeypatch.setattr(products, "library", lambda: "lib.so")
    ckpt = tmp_path / "checkpoint.pt"
    torch.save({"format": 0, "trained_on": [{"machine": "x", "products": "mkl-isa"}]}, ckpt)
    assert products.choose("auto", "cpu", ckpt) == ("mkl-isa", "auto: the checkpoint's")
    assert products.choose("default", "cpu", ckpt) == ("default", "asked for")  # asked for wins
    torch.save({"format": 0, "trained_on": [{"machine": "x"}]}, ckpt)  # from before product paths
    assert (
        products.choose("auto", "cpu", ckpt)[1].startswith("auto: ")
        and "checkpoint" not in products.choose("auto", "cpu", ckpt)[1]
    )


def test_a_bad_path_is_named_with_where_it_came_from(tmp_path):
    p = cli(tmp_path / "a", "--products", "fastest", check=False)
    assert p.returncode == 2 and "products: --products is 'fastest'" in p.stderr and not (tmp_path / "a").exists()
    env = {**os.environ, products.ENV: "fastest"}
    cmd = [sys.executable, "-m", "td3core", "train", "--out", str(tmp_path / "b"), *TINY]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 2 and f"${products.ENV} is 'fastest'" in p.stderr


@pytest.mark.slow  # trains
def test_run_json_records_the_path_the_process_ran_on(tmp_path):
    mkl_isa_env()  # skips where it cannot be built
    cli(tmp_path / "isa", "--total-steps", "600", "--products", "mkl-isa")
    cli(tmp_path / "default", "--total-steps", "600", "--products", "default")
    isa, default = (json.loads((tmp_path / p / "run.json").read_text()) for p in ("isa", "default"))
    assert (isa["products"], isa["products_choice"]) == ("mkl-isa", "asked for")
    assert (default["products"], default["products_choice"]) == ("default", "asked for")
    # The machine that computed the numbers names the path, so runs on different paths are noted.
    assert isa["trained_on"][-1]["machine"].endswith(products.DESCRIPTION["mkl-isa"])
    assert default["trained_on"][-1]["machine"] == default["cpu"]
    assert isa["trained_on"][-1]["products"] == "mkl-isa"
    assert isinstance(isa["mkl_branch"], int) and isinstance(default["mkl_branch"], int)


PRODUCT_CHECK = """
import json, sys, torch
from td3core import products
torch.manual_seed(0)
out = {"active": products.active()}
for k in (1, 10):
    for m, n, p in ((256, 12, 256), (256, 256, 256), (256, 256, 1), (256, 256, 256)):
        a, b = torch.randn(k, m, n), torch.randn(k, n, p)
        out[f"{k}x{m}x{n}x{p}"] = torch.bmm(a, b).flatten().tolist()[:4096]
print(json.dumps(out))
"""


def test_fp32_products_agree_with_the_default_path_within_fp32_tolerance():
    env = mkl_isa_env()
    got = {}
    for path, e in (("default", products.environment("default")), ("mkl-isa", env)):
        p = subprocess.run([sys.executable, "-c", PRODUCT_CHECK], capture_output=True, text=True, env=e, timeout=300)
        assert p.returncode == 0, p.stderr
        got[path] = json.loads(p.stdout)
    assert got["default"].pop("active") == "default" and got["mkl-isa"].pop("active") == "mkl-isa"
    for shape, x in got["default"].items():
        x, y = torch.tensor(x), torch.tensor(got["mkl-isa"][shape])
        # Inner products of up to 256 unit normals: fp32 rounding of sums of ~16-sized terms.
        torch.testing.assert_close(y, x, rtol=1e-5, atol=1e-4, msg=shape)


# The default path's invariants, run again with the tests' whole process tree on mkl-isa: a member
# is bit-identical to its single run (in-process and through the command), the same seed gives the
# same numbers, and a killed run or group resumes to the files of an uninterrupted one.
INVARIANTS = [
    "tests/test_group.py::test_a_member_computes_what_it_computes_alone_and_in_any_group",
    "tests/test_group.py::test_group_writes_a_run_folder_per_member_and_is_deterministic",
    "tests/test_group.py::test_killed_group_resumes_to_the_same_files",
    "tests/test_train.py::test_same_arguments_give_identical_evaluations",
    "tests/test_train.py::test_killed_run_resumes_to_the_same_evaluations",
]


@pytest.mark.slow
def test_the_default_paths_invariants_hold_on_mkl_isa(tmp_path):
    env = mkl_isa_env()
    cmd = [sys.executable, "-m", "pytest", "-q", "-n", "0", "-p", "no:cacheprovider", *INVARIANTS]
    cmd += ["--basetemp", str(tmp_path / "t"), "-k", "not bf16"]  # bf16's products are oneDNN's, not MKL's
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=REPO, timeout=1800)
    assert p.returncode == 0, p.stdout[-4000:] + p.stderr[-2000:]
    assert " passed" in p.stdout and "failed" not in p.stdout, p.stdout[-2000:]


@pytest.mark.slow  # trains
def test_a_resumed_run_keeps_its_checkpoints_path_under_auto(tmp_path):
    mkl_isa_env()
    args = ["--total-steps", "1500", "--checkpoint-every", "500", "--seed", "2"]
    cli(tmp_path / "whole", *args, "--products", "mkl-isa")
    out = tmp_path / "killed"
    kill_at_first_checkpoint(out, *args, "--products", "mkl-isa")
    if (out / "run.json").exists():
        pytest.skip("the run finished before it was killed (machine too fast for this test)")
    # auto, which on most kinds would choose default, resumes on the checkpoint's mkl-isa.
    p = cli(out, *args, "--products", "auto")
    assert "resumed from" in p.stdout and "products mkl-isa (auto: the checkpoint's)" in p.stdout
    info = json.loads((out / "run.json").read_text())
    assert info["products"] == "mkl-isa" and {t["products"] for t in info["trained_on"]} == {"mkl-isa"}
    assert (out / "evaluations.csv").read_bytes() == (tmp_path / "whole" / "evaluations.csv").read_bytes()
