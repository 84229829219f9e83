"""The training rate of this machine, measured in under a minute, for planning a part of a scale.

Each method to plan is trained for a few hundred learning steps, in as many processes side by side
as the part will run (one per core: the cores then share the memory bus and caches as the part's
jobs will), by the same command the workflow runs (`python -m td3core train`), and ends with one
small value measurement. Each run's own run.json gives its rate: learning member-steps per second
(its evaluations included, its measurement counted apart) and seconds per simulator copy-step.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

# Learning steps each probe trains after its start steps: long enough that start-up and the first
# evaluation are a small share, short enough that six methods measure in under a minute.
PROBE_LEARNING_STEPS = 400
PROBE_ROLLOUTS = 20  # one measurement of 20 rollouts x 500 steps, twice at the last step: 20,000 copy-steps
# Random-action steps before the probe learns: enough to fill a batch; a run's own start steps only
# delay its learning steps, which are what the rate counts.
PROBE_START_STEPS = 300


@dataclass(frozen=True)
class Rate:
    """What one method's probes measured on this machine."""

    method: str
    learning_steps_per_second: float
    """Learning member-steps per second of one run, with `parallel` runs side by side."""
    seconds_per_copy_step: float
    """Value measurement: seconds per simulator copy-step."""
    parallel: int
    """Runs that trained side by side (one per core)."""
    precision: str
    env_id: str = "Reacher-v5"
    """The task the probes trained on (their value measurement's cost is that task kind's)."""
    products: str = "default"
    """The product path the probes multiplied on (td3core.products): the one the part's runs will take,
    since the probes run the same command on the same machine."""


def probe_command(method: str, seed: int, out: Path, precision: str, env_id: str) -> list[str]:
    start_steps = PROBE_START_STEPS
    total = start_steps + PROBE_LEARNING_STEPS
    return [
        sys.executable,
        "-m",
        "td3core",
        "train",
        "--method",
        method,
        "--seeds",
        str(seed),
        "--out",
        str(out / "seed{seed}"),
        "--env-id",
        env_id,
        "--total-steps",
        str(total),
        "--start-steps",
        str(start_steps),
        "--eval-every",
        str(total),
        "--eval-episodes",
        "1",  # one episode before and after: a run's own evaluations are about 1% of its time
        "--measure-every",
        "0",
        "--measure-final",
        "true",
        "--true-value-rollouts",
        str(PROBE_ROLLOUTS),
        "--value-states",
        "500",
        "--checkpoint-every",
        "0",
        "--precision",
        precision,
        "--threads",
        "1",
        "--device",
        "cpu",
        "--no-live-view",
    ]


def rate_of(info: dict) -> tuple[float, float]:
    """(learning steps per second, seconds per copy-step) of one finished probe's run.json, the cost
    model's reading of a finished run (cost.measured_throughput)."""
    measured = info.get("measurements") or {}
    seconds = float(measured.get("seconds", 0.0))
    learning = float(info["completed_steps"]) - float(info["config"]["start_steps"])
    train_seconds = float(info["total_seconds"]) - seconds
    per_copy = seconds / float(measured["copy_steps"]) if measured.get("copy_steps") else float("nan")
    return learning / train_seconds, per_copy


def measure(methods: dict[str, str], parallel: int, precision: str) -> dict[str, Rate]:
    """{method: Rate}: each method's probes on its task ({method: gymnasium id}), `parallel` of them at
    once, one method after another."""
    rates = {}
    with tempfile.TemporaryDirectory(prefix="td3-rate-") as tmp:
        for method, env_id in methods.items():
            outs = [Path(tmp, method, str(i)) for i in range(parallel)]
            env = {**os.environ, "OMP_NUM_THREADS": "1"}
            procs = [
                subprocess.Popen(
                    probe_command(method, i, out, precision, env_id),
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.PIPE,
                    text=True,
                    env=env,
                )
                for i, out in enumerate(outs)
            ]
            measured, paths = [], set()
            for proc, out, i in zip(procs, outs, range(parallel)):
                _, err = proc.communicate()
                if proc.returncode != 0:
                    raise RuntimeError(f"rate probe of {method} failed ({proc.returncode}): {err.strip()[-500:]}")
                info = json.loads(Path(out, f"seed{i}", "run.json").read_text())
                measured.append(rate_of(info))
                paths.add(info.get("products", "default"))
            rates[method] = Rate(
                method,
                sum(r[0] for r in measured) / parallel,
                sum(r[1] for r in measured) / parallel,
                parallel,
                precision,
                env_id,
                "+".join(sorted(paths)),
            )
    return rates
