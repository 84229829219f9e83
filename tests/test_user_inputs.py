"""Inputs a new user gets wrong mean one thing or are refused by name, before any job runs: a scale's
folder given as tables_from, values given with --config, a misspelt target, device=cuda without a
CUDA build of torch. Each is a dry run in a temporary folder (the repository's results/ is not touched).
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest
from workflow_support import snakemake_command

REPO = Path(__file__).resolve().parents[1]


def dry_run(tmp_path: Path, *args: str) -> tuple[int, str]:
    """A dry run (it parses the workflow, seconds; not slow: nothing trains or runs)."""
    p = subprocess.run(snakemake_command(tmp_path, "-n", *args), cwd=REPO, capture_output=True, text=True, timeout=600)
    return p.returncode, p.stdout + p.stderr


def test_a_scales_folder_as_tables_from_is_refused_with_the_folder_that_works(tmp_path):
    """Its tables are one level down: read as "nothing shipped", it would plan every training group."""
    folder = REPO / "docs/results/verify"
    code, out = dry_run(tmp_path, "--config", "scale=verify", f"tables_from={folder}")
    assert code != 0 and "td3core train" not in out
    assert "no tidy tables at its own level" in out and f"give tables_from={folder / 'tables'}" in out


def test_seeds_given_with_config_mean_what_they_mean_in_a_config_file(tmp_path):
    code, out = dry_run(tmp_path, "--config", "scale=quick", 'experiments={"ablations": {"seeds": {"quick": 5}}}', "-p")
    assert code == 0, out[-3000:]
    seeds = {int(s) for s in re.findall(r"td3core train --method td3-cdq --seeds (\S+)", out) for s in s.split("-")}
    assert seeds == {0, 4}  # one group, seeds 0-4: five seeds, not seed 5

    code, out = dry_run(tmp_path, "--config", "scale=quick", 'experiments={"ablations": {"seeds": {"quick": 0}}}')
    assert code != 0 and "experiments.ablations.seeds.quick" in out  # as in a config file: no seeds is no run


def test_a_misspelt_target_lists_the_exhibits_it_could_have_meant(tmp_path):
    code, out = dry_run(tmp_path, "results/figures/fig8_ablation.png", "--config", "scale=smoke")
    assert code != 0
    assert "did you mean results/figures/fig8_ablations.png" in out and "fig7_learning_curve" in out


def test_device_cuda_without_a_cuda_build_is_refused_before_any_job(tmp_path):
    import torch

    if torch.version.cuda is not None and torch.cuda.is_available():
        pytest.skip("torch sees a CUDA device here")
    code, out = dry_run(tmp_path, "--config", "scale=smoke", "device=cuda")
    assert code != 0 and "device=cuda" in out and "td3core train" not in out


def test_one_scales_tables_at_another_scale_say_so_in_a_few_lines(tmp_path):
    """Every shipped run differs from the config's (other steps): the first few are named, then a count."""
    tables = REPO / "docs/results/verify/tables"
    code, out = dry_run(tmp_path, "--config", "scale=horizon", f"tables_from={tables}")
    assert code != 0 and "more like these (tables of another scale?)" in out
    assert out.count("is not the config's") <= 8
