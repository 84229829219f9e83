"""Cost of one value measurement (estimate vs true value, Figures 3-5) for a group, per member, and where it goes.

    python benchmarks/value_measurement.py [--members 1,10] [--rollouts 1000] [--horizon 500] [--reps 2]
    python benchmarks/value_measurement.py --members 1 --baseline HEAD~1     # before and after a change
    python benchmarks/value_measurement.py --env-id Hopper-v5 --members 1 --rollouts 200 [--final]

A run measures at the steps its experiments read (config.yaml's measure_every) and at its last
step: the critic on 10,000 replay pairs, and 1000 Monte Carlo rollouts x 500 steps of the current
policy from replay states (twice at the last step: the smoothed policy's rollouts too). A group runs
all its members' rollouts as one lock-step batch (K x 1000 simulator copies, one batched policy
forward per step). Other tasks step their gymnasium environment copy by copy and stop a rollout
where the task terminates, so their cost depends on how long the policy survives: the table gives
the simulated copy-steps and the time per copy-step, from which the cost of a policy that never
falls (rollouts x horizon copy-steps) follows.

Prints seconds per measurement and per member, and how a measurement splits into the simulator's
steps (physics, observations and rewards), the policy's forward passes and the rest (estimate,
sampling, Python), K = 1 first (one run's cost). Each code (this checkout, and with --baseline REV
the same measurement from a git worktree of REV) runs in its own process, alternating over the
repetitions; the table shows medians.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from baseline_worktree import baseline_worktree  # beside this file: a script's folder is on its path

ROOT = Path(__file__).resolve().parents[1]


def worker(a) -> dict:
    """Time one measurement per group size with the td3core run_worker put first on PYTHONPATH; {K: seconds
    and their split}."""
    import numpy as np
    import torch

    from td3core import values
    from td3core.config import resolve
    from td3core.runtime import configure_process

    try:
        from td3core.group import Group
    except ImportError:  # a --baseline from before td3core.group
        from td3core.train import Group

    configure_process(1)
    cfg = resolve(
        "td3",
        {
            "value_states": a.states,
            "true_value_rollouts": a.rollouts,
            "true_value_horizon": a.horizon,
            "total_steps": 3000,
            "start_steps": 3000,
            "env_id": a.env_id,
        },
    )
    split = {"physics": 0.0, "policy": 0.0}

    def timed(fn, key):
        def wrapper(*args, **kwargs):
            t0 = time.perf_counter()
            out = fn(*args, **kwargs)
            split[key] += time.perf_counter() - t0
            return out

        return wrapper

    stacked = values.stacked_policy
    values.stacked_policy = lambda agent: timed(stacked(agent), "policy")
    out = {}
    for k in [int(k) for k in a.members.split(",")]:
        group = Group(cfg, list(range(k)), torch.device("cpu"), None)
        while group.step < 3000:  # a replay buffer of random-policy states to measure from
            group.env_step(group.explore_actions())
        member_actor = group.agent.member_actor
        group.agent.member_actor = lambda m, f=member_actor: timed(f(m), "policy")
        meter = values.ValueMeter(group.envs[0], k, a.rollouts)
        meter.sim.step = timed(meter.sim.step, "physics")
        rngs = [np.random.default_rng([s, 0, 0x7D3]) for s in group.seeds]
        split.update(physics=0.0, policy=0.0)
        before, t0 = meter.sim.steps_taken, time.perf_counter()
        meter.measure(group.agent, group.buffer, cfg, rngs, final=a.final)
        out[k] = {"t": time.perf_counter() - t0, "copy_steps": meter.sim.steps_taken - before, **split}
    return out


def run_worker(a, root: Path) -> dict:
    cmd = [sys.executable, __file__, "--worker", "--members", a.members]
    cmd += ["--states", str(a.states), "--rollouts", str(a.rollouts), "--horizon", str(a.horizon)]
    cmd += ["--env-id", a.env_id] + (["--final"] if a.final else [])
    # root's td3core before the installed one (the checkout's editable install comes after PYTHONPATH).
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), *filter(None, [os.environ.get("PYTHONPATH")])])}
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=root, env=env)
    if out.returncode:
        raise RuntimeError(f"measurement worker in {root} failed:\n{out.stderr[-2000:]}")
    return {int(k): v for k, v in json.loads(out.stdout.strip().splitlines()[-1]).items()}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--members", default="1,10", help="comma-separated group sizes")
    p.add_argument("--states", type=int, default=10_000, help="replay pairs of the estimate")
    p.add_argument("--rollouts", type=int, default=1000, help="rollouts of the true value, per member")
    p.add_argument("--horizon", type=int, default=500)
    p.add_argument("--reps", type=int, default=2)
    p.add_argument("--env-id", default="Reacher-v5")
    p.add_argument("--final", action="store_true", help="the final measurement (adds smoothed-policy rollouts)")
    p.add_argument("--baseline", help="a git revision measured beside this checkout, as ours@REV")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.worker:
        print(json.dumps(worker(a)))
        return 0

    codes = {"ours": ROOT}
    # Removed on the way out, killed too where a signal can be caught; a later run removes one a
    # SIGKILL left (baseline_worktree.py).
    with contextlib.ExitStack() as stack:
        if a.baseline:
            codes[f"ours@{a.baseline}"] = stack.enter_context(
                baseline_worktree(ROOT, a.baseline, "value_measurement_baseline_")
            )
        runs = {code: [] for code in codes}
        for _ in range(a.reps):
            for code, root in codes.items():
                runs[code].append(run_worker(a, root))
    _table(a, runs)
    return 0


def _table(a, runs: dict[str, list[dict]]) -> None:
    sizes = [int(k) for k in a.members.split(",")]
    med = {
        (code, k): {key: statistics.median(r[k][key] for r in reps) for key in reps[0][k]}
        for code, reps in runs.items()
        for k in sizes
    }
    print(
        f"\nValue measurement on {a.env_id}{' (final)' if a.final else ''}: {a.states:,} replay pairs + "
        f"{a.rollouts} rollouts x up to {a.horizon} steps per member, one thread; median of {a.reps}\n"
    )
    base = next((c for c in runs if c != "ours"), None)
    print(
        "| members K | code | s per measurement | s per member | vs K = 1 per member | copy-steps per member"
        " | us per copy-step | physics | policy forward | other |" + (f" vs {base} |" if base else "")
    )
    print("|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|" + ("---:|" if base else ""))
    for k in sizes:
        for code in runs:
            m, one = med[(code, k)], med[(code, sizes[0])]
            t, n = m["t"], m["copy_steps"]
            other = max(t - m["physics"] - m["policy"], 0.0)
            row = (
                f"| {k} | {code} | {t:.2f} | {t / k:.3f} | {one['t'] / sizes[0] / (t / k):.2f}x | {n / k:,.0f}"
                f" | {1e6 * t / n:.1f} | {m['physics'] / t:.0%} | {m['policy'] / t:.0%} | {other / t:.0%} |"
            )
            if base:
                row += f" {med[(base, k)]['t'] / t:.2f}x |" if code == "ours" else " |"
            print(row)


if __name__ == "__main__":
    raise SystemExit(main())
