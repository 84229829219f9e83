"""Training speed side by side: this project's TD3 (one run, and groups of K runs in one process)
against the authors'-style update and SB3's TD3.

    python benchmarks/train_speed.py                 # full table (needs benchmarks/requirements.txt for SB3)
    python benchmarks/train_speed.py --steps 300 --reps 1 --threads 1 --impls ours,authors   # a smoke run
    python benchmarks/train_speed.py --members 1,10,20 --threads 1    # group sizes of 'ours'
    python benchmarks/train_speed.py --impls ours --baseline HEAD~1   # 'ours' before and after a change
    python benchmarks/train_speed.py --products default,mkl-isa --precisions fp32   # both product paths

Each measurement is a fresh process that fills 1000 uniform-random steps (the start phase) and then
times N learning steps of Reacher-v5 (act with exploration noise, env step, store, sample, update).
Implementations alternate inside every repetition so that drift of a shared machine hits all alike;
the table shows the median steps/s over repetitions, and each ratio's median with its min-max.

- ours: `python -m td3core train` itself (the real training loop), fp32 and bf16, as one run
  (`--seed 0`) and as groups (`--seeds 0-{K-1}`: K runs as batched networks, one process). Its
  speed is member-steps/s: K environment steps (one per run) per loop step.
- authors: the straightforward update of tests/reference_td3.py (two critic modules, autograd,
  per-tensor Adam, per-parameter soft-update loop) in the authors' main-loop shape (sfujim/TD3),
  on gymnasium's `gym.make("Reacher-v5")` as their main.py steps it.
- ours@REV (with --baseline REV): the same command from a git worktree of commit REV, so that a
  change's cost is measured side by side with the code before it, alternating in one invocation.
- --products: every implementation on each product path (td3core.products: default, MKL as torch calls
  it; mkl-isa, MKL's kernels for the CPU's instruction set); a path's rows are compared with their
  peers on the same path, and each path with the default one, like for like. Default: the default
  path and the one `--products auto` chooses here, when that is another.
- sb3: Stable-Baselines3 TD3 with the same hyper-parameters (256-256, batch 256, lr 3e-4,
  train_freq 1, one gradient step, policy delay 2, target noise 0.2 clipped 0.5, N(0, 0.1)).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from baseline_worktree import baseline_worktree  # beside this file: a script's folder is on its path

ROOT = Path(__file__).resolve().parents[1]

START = 1000


def worker_ours(steps: int, threads: int, precision: str, members: int = 1, root: Path = ROOT) -> dict:
    # The real command, as the workflow runs it (from `root`: `-m td3core` imports the cwd's package).
    with tempfile.TemporaryDirectory() as d:
        who = ["--seed", "0", "--out", d] if members == 1 else ["--seeds", f"0-{members - 1}", "--out", d + "/s{seed}"]
        run = subprocess.run(
            [
                sys.executable,
                "-m",
                "td3core",
                "train",
                "--total-steps",
                str(START + steps),
                "--eval-every",
                str(10**9),
                "--eval-episodes",
                "1",
                "--checkpoint-every",
                "0",
                "--precision",
                precision,
                "--threads",
                str(threads),
                *who,
                "--log-every",
                str(10**9),
            ],
            cwd=root,
            capture_output=True,
            text=True,
        )
        if run.returncode:
            raise RuntimeError(f"python -m td3core train failed:\n{run.stderr[-2000:]}")
        info = json.loads((Path(d) / ("run.json" if members == 1 else "s0/run.json")).read_text())
    return {"steps_per_second": info["learning_steps_per_second"] * members, "update_share": info["update_share"]}


def worker_authors(steps: int, threads: int, precision: str) -> dict:
    import gymnasium as gym
    import numpy as np
    import torch

    # The tests' oracle of the authors' TD3, from its file (tests/ is no package).
    spec = importlib.util.spec_from_file_location("reference_td3", ROOT / "tests" / "reference_td3.py")
    reference_td3 = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(reference_td3)
    ReferenceTD3 = reference_td3.ReferenceTD3

    from td3core.agent import Batch, TD3Agent
    from td3core.config import resolve

    torch.set_num_threads(threads)
    torch.manual_seed(0)
    cfg = resolve("td3")
    # The authors' main.py: gym.make with its wrappers (time limit, checks), stepped as is.
    env = gym.make("Reacher-v5")
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    agent = ReferenceTD3(TD3Agent(cfg, [0], obs_dim, act_dim, float(env.action_space.high[0])))
    n = START + steps
    # The authors' ReplayBuffer: numpy arrays, a float tensor per field per sample.
    buf = {k: np.zeros((n, dim)) for k, dim in (("s", obs_dim), ("a", act_dim), ("r", 1), ("s2", obs_dim), ("nd", 1))}
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    update_t, t0 = 0.0, None
    for t in range(n):
        if t == START:
            t0 = time.perf_counter()
        if t < START:
            a = rng.uniform(-1, 1, act_dim)
        else:
            with torch.no_grad():
                a = agent.actor(torch.FloatTensor(obs.reshape(1, -1))).numpy().flatten()
            a = (a + rng.normal(0, 0.1, act_dim)).clip(-1, 1)
        nxt, r, term, trunc, _ = env.step(a)
        for k, v in (("s", obs), ("a", a), ("r", r), ("s2", nxt), ("nd", 1.0 - term)):
            buf[k][t] = v
        obs = env.reset()[0] if term or trunc else nxt
        if t >= START:
            tick = time.perf_counter()
            idx = rng.integers(0, t + 1, size=256)
            b = Batch(*(torch.FloatTensor(buf[k][idx]) for k in ("s", "a", "r", "s2", "nd")))
            agent.train(b, torch.randn(256, act_dim))
            update_t += time.perf_counter() - tick
    total = time.perf_counter() - t0
    return {"steps_per_second": steps / total, "update_share": update_t / total}


def worker_sb3(steps: int, threads: int, precision: str) -> dict:
    import gymnasium as gym
    import numpy as np
    import torch
    from stable_baselines3 import TD3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    torch.set_num_threads(threads)

    class Clock(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps == START:
                self.t0 = time.perf_counter()
            return True

    env = gym.make("Reacher-v5")
    model = TD3(
        "MlpPolicy",
        env,
        learning_rate=3e-4,
        buffer_size=START + steps,
        learning_starts=START,
        batch_size=256,
        tau=0.005,
        gamma=0.99,
        train_freq=1,
        gradient_steps=1,
        policy_delay=2,
        target_policy_noise=0.2,
        target_noise_clip=0.5,
        device="cpu",
        seed=0,
        action_noise=NormalActionNoise(np.zeros(2), 0.1 * np.ones(2)),
        policy_kwargs={"net_arch": [256, 256]},
    )
    clock = Clock()
    model.learn(total_timesteps=START + steps, callback=clock)
    return {"steps_per_second": steps / (time.perf_counter() - clock.t0), "update_share": None}


WORKERS = {"ours": worker_ours, "authors": worker_authors, "sb3": worker_sb3}


def measure(
    impl: str,
    steps: int,
    threads: int,
    precision: str,
    members: int = 1,
    worktree: Path | None = None,
    path: str = "default",
) -> dict:
    where = ["--root", str(worktree)] if impl.startswith("ours@") else []
    cmd = [
        sys.executable,
        __file__,
        *where,
        "--worker",
        impl.split("@")[0],
        "--steps",
        str(steps),
        "--threads",
        str(threads),
        "--precision",
        precision,
        "--members",
        str(members),
    ]
    from td3core import products

    # The worker and what it starts run on `path`: preloaded or not, and td3core told so.
    env = {**products.environment(path), "OMP_NUM_THREADS": str(threads), products.ENV: path}
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    if out.returncode:
        raise RuntimeError(f"{impl} worker failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=3000, help="timed learning steps per measurement")
    p.add_argument("--reps", type=int, default=3, help="repetitions (implementations alternate within each)")
    p.add_argument("--threads", default="1", help="comma-separated torch thread counts")
    p.add_argument("--impls", default="ours,authors,sb3", help="comma-separated subset of ours,authors,sb3")
    p.add_argument("--precisions", default="fp32,bf16", help="precisions of 'ours'")
    p.add_argument("--members", default="1,10", help="comma-separated group sizes of 'ours' (1 = one run)")
    p.add_argument("--json", type=Path, help="also write every measurement here")
    p.add_argument("--baseline", help="a git revision whose 'ours' runs beside this checkout's, as ours@REV")
    p.add_argument("--products", help="comma-separated product paths (default: default, and auto's choice here)")
    p.add_argument("--worker", help=argparse.SUPPRESS)
    p.add_argument("--root", type=Path, default=ROOT, help=argparse.SUPPRESS)
    p.add_argument("--precision", default="fp32", help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.worker:
        extra = {"members": int(a.members), "root": a.root} if a.worker == "ours" else {}
        print(json.dumps(WORKERS[a.worker](a.steps, int(a.threads), a.precision, **extra)))
        return 0

    impls = a.impls.split(",")
    if "sb3" in impls:
        try:
            import stable_baselines3  # noqa: F401
        except ImportError:
            print("stable-baselines3 is not installed (pip install -r benchmarks/requirements.txt); skipping sb3")
            impls.remove("sb3")
    if not a.baseline:
        return _compare(a, impls, None)
    if "ours" not in impls:
        p.error("--baseline compares with 'ours': keep it in --impls")
    impls.insert(impls.index("ours") + 1, f"ours@{a.baseline}")
    # Removed on the way out, killed too where a signal can be caught; a later run removes one a
    # SIGKILL left (baseline_worktree.py).
    with baseline_worktree(ROOT, a.baseline, "train_speed_baseline_") as worktree:
        return _compare(a, impls, worktree)


def _paths(a) -> list[str]:
    from td3core import products

    if a.products:
        paths = a.products.split(",")
        if bad := [x for x in paths if x not in products.PATHS]:
            raise SystemExit(f"--products: {', '.join(bad)} not among {', '.join(products.PATHS)}")
    else:
        paths = list(dict.fromkeys(["default", products.choose("auto", "cpu")[0]]))
    for path in paths[:]:
        try:
            products.environment(path)
        except products.Unavailable as e:
            print(f"product path {path} cannot be used here ({e}); skipping it", file=sys.stderr)
            paths.remove(path)
    return paths


def _compare(a, impls: list[str], worktree: Path | None) -> int:
    paths = _paths(a)
    # (implementation, precision, members, product path); only 'ours' has precisions and groups.
    variants = [
        (i, pr, k, path)
        for path in paths
        for i in impls
        for pr in (a.precisions.split(",") if i.startswith("ours") else ["fp32"])
        for k in ([int(m) for m in a.members.split(",")] if i.startswith("ours") else [1])
    ]
    threads = [int(t) for t in a.threads.split(",")]
    results: dict[tuple, list[dict]] = {}
    for rep in range(a.reps):
        for t in threads:
            for impl, pr, k, path in variants:
                r = measure(impl, a.steps, t, pr, k, worktree, path)
                results.setdefault((impl, pr, k, t, path), []).append(r)
                print(
                    f"rep {rep + 1}/{a.reps}  {impl:8s} {pr} K={k} threads {t} {path}: {r['steps_per_second']:.1f} "
                    "member-steps/s",
                    file=sys.stderr,
                    flush=True,
                )

    def sps(key):
        return [r["steps_per_second"] for r in results[key]]

    def ratio(key, bkey) -> str:
        if bkey not in results or bkey == key:
            return ""
        ratios = [x / y for x, y in zip(sps(key), sps(bkey))]  # paired by repetition
        return f"{statistics.median(ratios):.2f}x ({min(ratios):.2f}-{max(ratios):.2f})"

    import torch

    from td3core import products
    from td3core.runtime import choose_precision, cpu_kind

    auto, why = choose_precision(torch.device("cpu"))
    chosen, chosen_why = products.choose("auto", "cpu")
    print(
        f"\nReacher-v5 learning phase, {a.steps} timed steps x {a.reps} reps, torch threads as shown;"
        f" K = runs trained together in one process\nCPU: {cpu_kind()}; --precision auto chooses {auto} ({why});"
        f" --products auto chooses {chosen} ({chosen_why})\n"
    )
    baseline = next((i for i in impls if i.startswith("ours@")), None)
    bases = ["authors", "sb3"] + ([baseline] if baseline else [])
    others = [p for p in paths if p != "default"] and ["default path"]
    print(
        "| implementation | products | precision | K | threads | member-steps/s (median) | update share | "
        + " | ".join(f"vs {b}" for b in bases + others)
        + " |"
    )
    print("|---|---|---|---|---|---|---|" + "---|" * len(bases + others))
    for t in threads:
        for impl, pr, k, path in variants:
            key = (impl, pr, k, t, path)
            share = [r["update_share"] for r in results[key] if r["update_share"] is not None]
            cols = []
            for base in bases:
                # The authors' and SB3 are one fp32 run, on the same path; the baseline is compared like for like.
                bkey = (base, pr, k, t, path) if base == baseline else (base, "fp32", 1, t, path)
                cols.append(ratio(key, bkey) if base != baseline or impl == "ours" else "")
            if others:
                cols.append(ratio(key, (impl, pr, k, t, "default")))
            print(
                f"| {impl} | {path} | {pr} | {k} | {t} | {statistics.median(sps(key)):.1f} | "
                f"{f'{statistics.median(share):.0%}' if share else ''} | " + " | ".join(cols) + " |"
            )
    if a.json:
        a.json.write_text(json.dumps({"/".join(map(str, k)): v for k, v in results.items()}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
