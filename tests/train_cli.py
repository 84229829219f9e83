"""`python -m td3core train` as the tests call it: tiny networks, short evaluations."""

import signal
import subprocess
import sys
import time

TINY = ["--hidden", "32,32", "--batch-size", "32", "--start-steps", "200", "--eval-every", "500"]
TINY += ["--eval-episodes", "2", "--log-every", "500"]


def train_cli(out, *extra, check=True):
    """Run the training command with TINY settings (later flags win); raise with its output on failure."""
    cmd = [sys.executable, "-m", "td3core", "train", "--out", str(out), *TINY, *extra]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if check and p.returncode:
        raise AssertionError(p.stdout + p.stderr)
    return p


def kill_at_first_checkpoint(out, *extra, checkpoint="checkpoint.pt"):
    """Start the training command with TINY settings and SIGKILL it once `out/checkpoint` exists (or it
    ended, or 300 s passed): a run killed mid-way, as a lost machine leaves it."""
    cmd = [sys.executable, "-m", "td3core", "train", "--out", str(out), *TINY, *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while not (out / checkpoint).exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
