"""The product floor of this machine: what each way of multiplying the update's matrices reaches per
core, and how much of the fastest fp32 one a training step reaches on each product path.

    python benchmarks/product_floor.py                       # the table (about 2 minutes)
    python benchmarks/product_floor.py --reps 1 --steps 300  # a quick look

The floor is the fastest fp32 rate any library here reaches on the update's hidden product (a
256x256 by 256x256 product, batched K = 1 and K = 10 as a paper-scale group batches it): the rate
a 2-core machine can be asked for. Measured, each in a fresh one-thread process, alternating
within every repetition (the table gives the median, GFLOP/s per core):

- fp32 bmm, default   torch's MKL as torch calls it (td3core.products: default)
- fp32 bmm, mkl-isa   torch's MKL on its kernels for the CPU's instruction set (products: mkl-isa)
- fp32 oneDNN linear  the same product through torch's oneDNN (a reference: training does not use it)
- fp32 numpy matmul   numpy's OpenBLAS (a reference)
- bf16 bmm            torch's bf16 product (oneDNN), as --precision bf16 multiplies

Then `python -m td3core train` itself on each product path: its learning steps per second, times
the products' FLOPs of one learning step (counted by torch.utils.flop_counter on the update),
gives the rate its products run at in training; its share of the floor is what training reaches
(the rest of a step, the simulator, sampling and the optimizer, is not products).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
N = 256  # the update's hidden width (TD3's 256-256 networks, batch 256)
GROUPS = (1, 10)
KERNELS = ("fp32 bmm", "fp32 oneDNN linear", "fp32 numpy matmul", "bf16 bmm")
START = 1000


def _rate(call, flops: float, seconds: float) -> float:
    for _ in range(3):
        call()
    n, t0 = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - t0) < seconds:
        call()
        n += 1
    return flops * n / elapsed / 1e9


def worker_kernel(kernel: str, k: int, seconds: float) -> float:
    """GFLOP/s of one kernel on K batched N x N products, in this process (one thread)."""
    import numpy as np
    import torch

    torch.set_num_threads(1)
    torch.manual_seed(0)
    flops = 2.0 * k * N**3
    if kernel == "fp32 numpy matmul":
        a, b = np.random.default_rng(0).standard_normal((2, k, N, N), dtype=np.float32)
        return _rate(lambda: np.matmul(a, b), flops, seconds)
    if kernel == "fp32 oneDNN linear":  # K products as one (K*N) x N by N x N: the same FLOPs
        x, w = torch.randn(k * N, N).to_mkldnn(), torch.randn(N, N).to_mkldnn()
        return _rate(lambda: torch._C._nn.mkldnn_linear(x, w), flops, seconds)
    dtype = torch.bfloat16 if kernel.startswith("bf16") else torch.float32
    a, b = torch.randn(k, N, N, dtype=dtype), torch.randn(k, N, N, dtype=dtype)
    out = torch.empty(k, N, N, dtype=dtype)
    return _rate(lambda: torch.bmm(a, b, out=out), flops, seconds)


def update_flops() -> float:
    """The products' FLOPs of one learning step of one TD3 run (fp32; policy delay 2: the mean of two)."""
    import torch
    from torch.utils.flop_counter import FlopCounterMode

    from td3core.config import resolve
    from td3core.group import Group

    torch.set_num_threads(1)
    cfg = resolve("td3", {"start_steps": 300, "total_steps": 1000})
    group = Group(cfg, [0], torch.device("cpu"), None)
    while group.step < cfg.start_steps + 2:
        group.env_step(group.explore_actions())
        if group.step > cfg.start_steps:
            group.update()
    with FlopCounterMode(display=False) as count:
        group.update()
        group.update()
    return count.get_total_flops() / 2


def worker_train(steps: int) -> dict:
    """`python -m td3core train` on this process's product path (its environment): learning steps/s."""
    with tempfile.TemporaryDirectory() as d:
        cmd = [sys.executable, "-m", "td3core", "train", "--seed", "0", "--out", d, "--precision", "fp32"]
        cmd += ["--total-steps", str(START + steps), "--eval-every", str(10**9), "--eval-episodes", "1"]
        cmd += ["--checkpoint-every", "0", "--threads", "1", "--log-every", str(10**9), "--no-live-view"]
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        if done.returncode:
            raise RuntimeError(done.stderr[-2000:])
        info = json.loads((Path(d) / "run.json").read_text())
    return {"learning_steps_per_second": info["learning_steps_per_second"], "mkl_branch": info["mkl_branch"]}


def run_worker(args: list[str], path: str) -> dict | float:
    """A worker in a fresh one-thread process on product path `path`."""
    from td3core import products

    env = products.environment(path, {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"})
    env[products.ENV] = path
    done = subprocess.run([sys.executable, __file__, "--worker", *args], capture_output=True, text=True, env=env)
    if done.returncode:
        raise RuntimeError(f"worker {args} on {path} failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--reps", type=int, default=3, help="repetitions (paths and kernels alternate in each)")
    p.add_argument("--seconds", type=float, default=1.5, help="timed seconds per kernel measurement")
    p.add_argument("--steps", type=int, default=1500, help="timed learning steps per training measurement")
    p.add_argument("--json", type=Path, help="also write every measurement here")
    p.add_argument("--worker", nargs="+", help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.worker:
        kind, *rest = a.worker
        if kind == "kernel":
            out = worker_kernel(rest[0], int(rest[1]), float(rest[2]))
        elif kind == "flops":
            out = update_flops()
        else:
            out = worker_train(int(rest[0]))
        print(json.dumps(out))
        return 0

    from td3core import products
    from td3core.runtime import cpu_kind

    try:
        products.library()
        paths = list(products.PATHS)
    except products.Unavailable as e:
        print(f"mkl-isa cannot be built here ({e}): the default path alone", file=sys.stderr)
        paths = ["default"]
    # (row label, path, kernel): the bmm on each path, the references and bf16 on the default path.
    rows = [(f"fp32 bmm, {path}", path, "fp32 bmm") for path in paths]
    rows += [(kernel, "default", kernel) for kernel in KERNELS[1:]]
    rate: dict[tuple, list[float]] = {}
    train: dict[str, list[dict]] = {}
    for rep in range(a.reps):
        for label, path, kernel in rows:
            for k in GROUPS:
                try:
                    r = run_worker(["kernel", kernel, str(k), str(a.seconds)], path)
                except RuntimeError as e:  # a kernel this torch lacks is reported, not fatal
                    print(f"{label} K={k}: not measured ({str(e).splitlines()[-1]})", file=sys.stderr)
                    continue
                rate.setdefault((label, k), []).append(r)
                print(f"rep {rep + 1}/{a.reps}  {label} K={k}: {r:.1f} GFLOP/s", file=sys.stderr, flush=True)
        for path in paths:
            t = run_worker(["train", str(a.steps)], path)
            train.setdefault(path, []).append(t)
            sps = t["learning_steps_per_second"]
            print(f"rep {rep + 1}/{a.reps}  train on {path}: {sps:.1f} steps/s", file=sys.stderr, flush=True)
    flops = run_worker(["flops"], "default")

    med = {key: statistics.median(v) for key, v in rate.items()}
    floor = {k: max(v for (label, kk), v in med.items() if kk == k and label.startswith("fp32")) for k in GROUPS}
    chosen, why = products.choose("auto", "cpu")
    print(f"\nCPU: {cpu_kind()}; {os.uname().machine}; one thread per process, median of {a.reps}")
    print(f"products auto chooses {chosen} ({why})\n")
    print(
        "| kernel (256x256 by 256x256, batched K) | "
        + " | ".join(f"K = {k}: GFLOP/s | of floor" for k in GROUPS)
        + " |"
    )
    print("|---|" + "---:|---:|" * len(GROUPS))
    for label, _, _ in rows:
        got = {k: med.get((label, k)) for k in GROUPS}
        cells = [f"{got[k]:.1f} | {got[k] / floor[k]:.0%}" if got[k] else "- | -" for k in GROUPS]
        print(f"| {label} | " + " | ".join(cells) + " |")
    print("| **fp32 floor** | " + " | ".join(f"**{floor[k]:.1f}** | 100%" for k in GROUPS) + " |")
    print(f"\ntraining (python -m td3core train, fp32, one run; {flops / 1e6:.1f} MFLOP of products per step):\n")
    print("| product path | MKL branch | learning steps/s | products' GFLOP/s in training | of the K = 1 floor |")
    print("|---|---:|---:|---:|---:|")
    for path in paths:
        sps = statistics.median(t["learning_steps_per_second"] for t in train[path])
        gf = flops * sps / 1e9
        print(f"| {path} | {train[path][0]['mkl_branch']} | {sps:.1f} | {gf:.1f} | {gf / floor[1]:.0%} |")
    if a.json:
        a.json.write_text(
            json.dumps(
                {
                    "cpu": str(cpu_kind()),
                    "auto": chosen,
                    "kernels": {f"{label}/K{k}": v for (label, k), v in rate.items()},
                    "floor": floor,
                    "train": train,
                    "update_flops": flops,
                },
                indent=1,
            )
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
