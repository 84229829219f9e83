"""Cost of one value measurement (estimate vs true value, Figures 3-5) for a group, per member.

    python benchmarks/value_measurement.py [--members 1,10] [--rollouts 1000] [--horizon 500] [--reps 2]
    python benchmarks/value_measurement.py --env-id Hopper-v5 --members 1 --rollouts 200 [--final]

Every run measures every `measure_every` steps (10k at the paper scale): the critic on 10,000
replay pairs, and 1000 Monte Carlo rollouts x 500 steps of the current policy from replay states.
A group runs all its members' rollouts as one lock-step batch (K x 1000 simulator copies, one
batched policy forward per step). Other tasks step their gymnasium environment copy by copy and
stop a rollout where the task terminates, so their cost depends on how long the policy survives:
the table gives the simulated copy-steps and the time per copy-step, from which the cost of a
policy that never falls (rollouts x horizon copy-steps) follows. Prints seconds per measurement
and per member, K = 1 first (one run's cost) and the group sizes alternating over repetitions, in
one process. --final adds the final measurement's smoothed-policy rollouts (twice the rollouts).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--members", default="1,10", help="comma-separated group sizes")
    p.add_argument("--states", type=int, default=10_000, help="replay pairs of the estimate")
    p.add_argument("--rollouts", type=int, default=1000, help="rollouts of the true value, per member")
    p.add_argument("--horizon", type=int, default=500)
    p.add_argument("--reps", type=int, default=2)
    p.add_argument("--env-id", default="Reacher-v5")
    p.add_argument("--final", action="store_true", help="the final measurement (adds smoothed-policy rollouts)")
    a = p.parse_args()

    import numpy as np
    import torch

    from td3core.config import resolve
    from td3core.runtime import configure_process
    from td3core.train import Group
    from td3core.values import ValueMeter

    configure_process(1)
    sizes = [int(k) for k in a.members.split(",")]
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
    setups = {}
    for k in sizes:
        group = Group(cfg, list(range(k)), torch.device("cpu"), None)
        while group.step < 3000:  # a replay buffer of random-policy states to measure from
            group.env_step(group.explore_actions())
        setups[k] = (group, ValueMeter(group.envs[0], k, a.rollouts))
    times, sim_steps = {k: [] for k in sizes}, {k: [] for k in sizes}
    for _ in range(a.reps):
        for k, (group, meter) in setups.items():
            rngs = [np.random.default_rng([s, 0, 0x7D3]) for s in group.seeds]
            before = meter.sim.steps_taken
            t0 = time.perf_counter()
            meter.measure(group.agent, group.buffer, cfg, rngs, final=a.final)
            times[k].append(time.perf_counter() - t0)
            sim_steps[k].append(meter.sim.steps_taken - before)
    print(
        f"\nValue measurement on {a.env_id}{' (final)' if a.final else ''}: {a.states:,} replay pairs + "
        f"{a.rollouts} rollouts x up to {a.horizon} steps per member, one thread; median of {a.reps}\n"
    )
    print(
        "| members K | s per measurement | s per member | vs K = 1 per member | copy-steps per member"
        " | us per copy-step |\n|---:|---:|---:|---:|---:|---:|"
    )
    base = statistics.median(times[sizes[0]]) / sizes[0]
    for k in sizes:
        t, n = statistics.median(times[k]), statistics.median(sim_steps[k])
        print(f"| {k} | {t:.2f} | {t / k:.3f} | {base / (t / k):.2f}x | {n / k:,.0f} | {1e6 * t / n:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
