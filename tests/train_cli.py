"""`python -m td3core train` as the tests call it: tiny networks, short evaluations."""

import subprocess
import sys

TINY = ["--hidden", "32,32", "--batch-size", "32", "--start-steps", "200", "--eval-every", "500"]
TINY += ["--eval-episodes", "2", "--log-every", "500"]


def train_cli(out, *extra, check=True):
    """Run the training command with TINY settings (later flags win); raise with its output on failure."""
    cmd = [sys.executable, "-m", "td3core", "train", "--out", str(out), *TINY, *extra]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if check and p.returncode:
        raise AssertionError(p.stdout + p.stderr)
    return p
