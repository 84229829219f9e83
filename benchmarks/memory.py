"""Peak resident memory of one training run with a full 1e6-transition replay buffer.

    python benchmarks/memory.py [--capacity 1000000]

Builds the run's real objects (environment, agent, replay buffer), fills the buffer to capacity
(random transitions written in bulk: filling by stepping would take an hour and allocates the
same memory), runs updates and an evaluation, then saves one checkpoint (which copies the
buffer's filled part) and prints a table of resident memory after each phase. Compare the
"buffer" row with the arithmetic: 164 bytes per transition.
"""

from __future__ import annotations

import argparse
import resource
import tempfile
from pathlib import Path


def rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--capacity", type=int, default=1_000_000)
    a = p.parse_args()

    import numpy as np
    import torch

    from td3core import checkpoint as ckpt
    from td3core.agent import TD3Agent
    from td3core.buffer import ReplayBuffer
    from td3core.config import resolve
    from td3core.envs import Env
    from td3core.allocator import keep_freed_memory
    from td3core.train import evaluate

    torch.set_num_threads(1)
    keep_freed_memory()  # as train() does: freed heap memory is kept, so it counts here too
    rows = [("python + torch + mujoco imported", rss_mb(), peak_mb())]
    cfg = resolve("td3", {"buffer_size": a.capacity})
    env, eval_env = Env(), Env()
    agent = TD3Agent(cfg, env.obs_dim, env.act_dim, env.max_action)
    buffer = ReplayBuffer(env.obs_dim, env.act_dim, env.model.nq, env.model.nv, a.capacity)
    rows.append(("agent, environments, empty buffer", rss_mb(), peak_mb()))
    rng = np.random.default_rng(0)
    chunk = 100_000
    for start in range(0, a.capacity, chunk):
        n = min(chunk, a.capacity - start)
        sl = slice(start, start + n)
        for name in ReplayBuffer.FIELDS:
            arr = getattr(buffer, name)
            arr[sl] = rng.standard_normal(arr[sl].shape).astype(arr.dtype) if arr.dtype.kind == "f" else 1
    buffer.size, buffer.ptr = a.capacity, 0
    rows.append((f"buffer full ({a.capacity:,} transitions)", rss_mb(), peak_mb()))
    for _ in range(200):
        agent.update(buffer.sample(rng, cfg.batch_size, agent.device))
    evaluate(agent, eval_env, 100, 2)
    rows.append(("after 200 updates and an evaluation", rss_mb(), peak_mb()))
    with tempfile.TemporaryDirectory() as d:
        ckpt.save_torch(Path(d) / "checkpoint.pt", {"format": 1, "agent": agent.state_dict(),
                                                     "buffer": buffer.state_dict()})
        size = (Path(d) / "checkpoint.pt").stat().st_size / 2**20
    rows.append((f"after saving a checkpoint ({size:.0f} MiB file)", rss_mb(), peak_mb()))

    print("| phase | resident MiB | peak so far MiB |\n|---|---:|---:|")
    for name, now, peak in rows:
        print(f"| {name} | {now:.0f} | {peak:.0f} |")
    print(f"\nbuffer arithmetic: {a.capacity * 164 / 2**20:.0f} MiB (164 bytes per transition)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
