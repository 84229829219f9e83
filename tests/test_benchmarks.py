"""The benchmarks run and print their tables (a reduced form; never a speed assertion)."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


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
            "--json",
            str(tmp_path / "m.json"),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    rows = {
        (c[0].split()[0], c[1], c[2]): line
        for line in out.stdout.splitlines()
        if line.startswith(("| ours", "| authors"))
        for c in [[x.strip() for x in line.split("|")[1:4]]]
    }
    assert set(rows) == {("ours", "fp32", "1"), ("ours", "bf16", "1"), ("authors", "fp32", "1")}
    for key in [("ours", "fp32", "1"), ("ours", "bf16", "1")]:
        cells = [c.strip() for c in rows[key].split("|")[1:-1]]
        assert float(cells[3]) > 0 and 0 < float(cells[4].rstrip("%")) <= 100
        assert re.fullmatch(r"\d+\.\d\dx \(\d+\.\d\d-\d+\.\d\d\)", cells[5]), cells[5]  # ratio (min-max)
    assert len(__import__("json").loads((tmp_path / "m.json").read_text())["ours/fp32/1"]) == 2
