"""The final evaluation: a finished run's actor on N deterministic episodes that every run shares.

Training evaluates with the authors' protocol (10 episodes in an environment reset with seed + 100),
so each seed is scored on its own 10 initial states: on Reacher, 10 target positions, which decide
most of the spread between seeds. The final evaluation resets episode i with FIRST_RESET_SEED + i
for every run, whatever its seed, so all runs of the study are scored on the same N targets, and
100 episodes measure the policy rather than the targets it happened to draw.

    python -m td3core evaluate --run DIR [--episodes 100]    # writes DIR/final_evaluation.csv

It reads DIR/actor.pt and DIR/run.json (task and network shape) and never trains, so adding it to
finished runs, or changing N, retrains nothing. The actor acts as in training's evaluations: the
deterministic policy, fp32 on the CPU. The file is byte-for-byte reproducible on one machine.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

# Far from any run's seed + 100, so that no training evaluation replays these episodes.
FIRST_RESET_SEED = 1_000_000
FILE = "final_evaluation.csv"
COLUMNS = ("episode", "reset_seed", "return", "length", "init_qpos")


def numpy_policy(state: dict, max_action: float):
    """pi(s) from an Actor state dict (actor.pt) as numpy products: the arithmetic of TD3Agent.act."""
    layers, i = [], 0
    while f"net.{i}.weight" in state:
        w = state[f"net.{i}.weight"].detach().cpu().numpy().astype(np.float32)
        b = state[f"net.{i}.bias"].detach().cpu().numpy().astype(np.float32)
        layers.append((np.ascontiguousarray(w.T), b))
        i += 2

    def act(obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)[None, :]
        for j, (w, b) in enumerate(layers):
            x = np.matmul(x, w) + b
            if j < len(layers) - 1:
                np.maximum(x, 0.0, out=x)
        return np.tanh(x[0]).astype(np.float64) * max_action

    finite = all(np.isfinite(w).all() and np.isfinite(b).all() for w, b in layers)
    return act, finite


def evaluate(actor_state: dict, env_id: str, episodes: int, first_seed: int = FIRST_RESET_SEED) -> list[dict]:
    """One row per episode: its reset seed, undiscounted return, length and initial qpos (on Reacher
    the last two entries are the target's position). A diverged actor (non-finite weights) scores NaN."""
    from td3core.envs import Env

    if episodes < 1:
        raise ValueError(f"episodes: must be >= 1, got {episodes}")
    env = Env(env_id)
    act, finite = numpy_policy(actor_state, env.max_action)
    rows = []
    for i in range(episodes):
        obs = env.reset(seed=first_seed + i)
        qpos = env.data.qpos.copy()
        total, length, done = 0.0, 0, False
        while finite and not done:
            obs, reward, terminated, truncated = env.step(act(obs))
            total += reward
            length += 1
            done = terminated or truncated
        rows.append(
            {
                "episode": i,
                "reset_seed": first_seed + i,
                "return": total if finite else float("nan"),
                "length": length,
                "init_qpos": ";".join(repr(float(q)) for q in qpos),
            }
        )
    env.close()
    return rows


def to_csv(rows: list[dict]) -> str:
    lines = [",".join(COLUMNS)] + [",".join(str(r[c]) if c != "return" else repr(r[c]) for c in COLUMNS) for r in rows]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m td3core evaluate", description=__doc__.splitlines()[0])
    p.add_argument("--run", type=Path, required=True, help="a finished run's folder (actor.pt and run.json)")
    p.add_argument("--episodes", type=int, default=100, help="deterministic episodes (default 100)")
    p.add_argument("--out", type=Path, help=f"default RUN/{FILE}")
    a = p.parse_args(argv)
    actor, run_json = a.run / "actor.pt", a.run / "run.json"
    for f in (actor, run_json):
        if not f.is_file():
            print(f"error: run: no {f.name} in {str(a.run)!r} (a finished run's folder has both)", file=sys.stderr)
            return 2
    if a.episodes < 1:
        print(f"error: episodes: must be >= 1, got {a.episodes}", file=sys.stderr)
        return 2
    import time

    import torch

    from td3core.checkpoint import atomic_write_text

    torch.set_num_threads(1)
    env_id = json.loads(run_json.read_text())["config"]["env_id"]
    tick = time.perf_counter()
    rows = evaluate(torch.load(actor, map_location="cpu", weights_only=True), env_id, a.episodes)
    atomic_write_text(a.out or a.run / FILE, to_csv(rows))
    returns = np.array([r["return"] for r in rows])
    print(
        f"{a.run}: {a.episodes} episodes on {env_id}"
        f" (reset seeds {FIRST_RESET_SEED}..{FIRST_RESET_SEED + a.episodes - 1}):"
        f" mean return {returns.mean():.3f} (std {returns.std():.3f}) in {time.perf_counter() - tick:.2f} s"
    )
    return 0
