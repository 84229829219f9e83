"""Peak resident memory of a training group (K runs in one process) with full replay buffers.

    python benchmarks/memory.py [--members 10] [--capacity 500000]   # the paper scale's group
    python benchmarks/memory.py --members 1 --capacity 1000000          # one run, a 1e6 buffer

Builds the group's real objects (environments, agent, replay buffer), fills the buffer to capacity
(random transitions written in bulk: filling by stepping would take an hour and allocates the
same memory), runs updates and an evaluation, then saves one checkpoint (which copies the
buffer's filled part) and prints a table of resident memory after each phase. Compare the
"buffer" row with the arithmetic: 164 bytes per transition per member.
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
    p.add_argument("--members", type=int, default=10, help="runs in the group")
    p.add_argument("--capacity", type=int, default=500_000, help="transitions per member")
    a = p.parse_args()

    import numpy as np
    import torch

    from td3core import checkpoint as ckpt
    from td3core.buffer import ReplayBuffer
    from td3core.config import resolve
    from td3core.group import Group
    from td3core.runtime import configure_process

    configure_process(1)  # as the training command does: freed heap memory is kept, so it counts here too
    rows = [("python + torch + mujoco imported", rss_mb(), peak_mb())]
    cfg = resolve("td3", {"buffer_size": a.capacity, "total_steps": a.capacity})
    group = Group(cfg, list(range(a.members)), torch.device("cpu"), None)
    buffer = group.buffer
    rows.append((f"{a.members} members: agent, environments, empty buffer", rss_mb(), peak_mb()))
    rng = np.random.default_rng(0)
    chunk = 100_000
    for start in range(0, a.capacity, chunk):
        n = min(chunk, a.capacity - start)
        sl = slice(start, start + n)
        for name in ReplayBuffer.FIELDS:
            arr = getattr(buffer, name)
            arr[:, sl] = rng.standard_normal(arr[:, sl].shape).astype(arr.dtype) if arr.dtype.kind == "f" else 1
    buffer.size, buffer.ptr = a.capacity, 0
    rows.append((f"buffer full ({a.members} x {a.capacity:,} transitions)", rss_mb(), peak_mb()))
    for _ in range(200):
        group.update()
    group.evaluate()
    rows.append(("after 200 updates and an evaluation", rss_mb(), peak_mb()))
    with tempfile.TemporaryDirectory() as d:
        ckpt.save_torch(Path(d) / "checkpoint.pt", {"format": 2, "group": group.state_dict()})
        size = (Path(d) / "checkpoint.pt").stat().st_size / 2**20
    rows.append((f"after saving a checkpoint ({size:.0f} MiB file)", rss_mb(), peak_mb()))

    print("| phase | resident MiB | peak so far MiB |\n|---|---:|---:|")
    for name, now, peak in rows:
        print(f"| {name} | {now:.0f} | {peak:.0f} |")
    print(f"\nbuffer arithmetic: {a.members * a.capacity * 164 / 2**20:.0f} MiB (164 bytes per transition per member)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
