"""Cost of one value measurement (estimate vs true value, Figures 3-5) for a group, per member.

    python benchmarks/value_measurement.py [--members 1,10] [--rollouts 1000] [--horizon 500] [--reps 2]

Every run measures every `measure_every` steps (10k at the paper scale): the critic on 10,000
replay pairs, and 1000 Monte Carlo rollouts x 500 steps of the current policy from replay states.
A group runs all its members' rollouts as one lock-step batch (K x 1000 simulator copies, one
batched policy forward per step). Prints seconds per measurement and per member, K = 1 first
(one run's cost) and the group sizes alternating over repetitions, in one process.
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
        },
    )
    setups = {}
    for k in sizes:
        group = Group(cfg, list(range(k)), torch.device("cpu"), None)
        while group.step < 3000:  # a replay buffer of random-policy states to measure from
            group.env_step(group.explore_actions())
        setups[k] = (group, ValueMeter(group.envs[0], k, a.rollouts))
    times = {k: [] for k in sizes}
    for _ in range(a.reps):
        for k, (group, meter) in setups.items():
            rngs = [np.random.default_rng([s, 0, 0x7D3]) for s in group.seeds]
            t0 = time.perf_counter()
            meter.measure(group.agent, group.buffer, cfg, rngs)
            times[k].append(time.perf_counter() - t0)
    print(
        f"\nValue measurement: {a.states:,} replay pairs + {a.rollouts} rollouts x {a.horizon} steps per member, "
        f"one thread; median of {a.reps}\n"
    )
    print("| members K | s per measurement | s per member | vs K = 1 per member |\n|---:|---:|---:|---:|")
    base = statistics.median(times[sizes[0]]) / sizes[0]
    for k in sizes:
        t = statistics.median(times[k])
        print(f"| {k} | {t:.2f} | {t / k:.3f} | {base / (t / k):.2f}x |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
