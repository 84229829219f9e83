"""Pictures of a MuJoCo task with MuJoCo's own offscreen renderer: the scene, and a trained policy.

    python -m td3core render --out-scene scene.png --actor RUN/actor.pt \
        --out-filmstrip strip.png [--gif reach.gif] [--seed S] [--frames N] [--env-id ID]

The task is the run's (config.env_id in the run.json beside actor.pt), else --env-id (default
Reacher-v5). Reacher is filmed from above with the fingertip's distance to the target; any other
task with a camera tracking its root body and the return so far.

Without a display, pick an offscreen OpenGL backend with MUJOCO_GL: `egl` (Debian packages
libegl1 + libegl-mesa0, software rendering through Mesa's llvmpipe when there is no GPU) or
`osmesa` (libosmesa6). The actor's hidden widths come from the run.json next to actor.pt.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m td3core render", description=__doc__.split("\n\n")[0])
    p.add_argument("--out-scene", type=Path, required=True, help="PNG of the scene at reset")
    p.add_argument("--actor", type=Path, help="actor.pt of a finished run (run.json beside it)")
    p.add_argument("--out-filmstrip", type=Path, help="PNG strip of --frames frames of one episode")
    p.add_argument("--gif", type=Path, help="animated GIF of the whole episode")
    p.add_argument("--seed", type=int, default=0, help="episode seed (target position), default 0")
    p.add_argument("--frames", type=int, default=8, help="frames in the filmstrip, default 8")
    p.add_argument("--size", type=int, default=320, help="frame width and height in pixels")
    p.add_argument("--env-id", default=None, help="the task when no run.json names it (default Reacher-v5)")
    return p


def _run_config(actor_path: Path | None) -> dict:
    run_json = actor_path.parent / "run.json" if actor_path else None
    return json.loads(run_json.read_text())["config"] if run_json and run_json.exists() else {}


# GIF frames at most: a 1000-step locomotion episode is subsampled to keep the file small.
GIF_FRAMES = 200


def _camera(mujoco, elevation: float, distance: float = 0.62):
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = (0.0, 0.0, 0.0)
    cam.distance = distance
    cam.azimuth = 90.0
    cam.elevation = elevation
    return cam


def _tracking_camera(mujoco, env):
    """A side view following the task's root body (a walker's torso) at the task's own default
    distance and elevation (gymnasium's default_cam_config)."""
    config = getattr(getattr(env.env, "mujoco_renderer", None), "default_cam_config", None) or {}
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    cam.trackbodyid = 1
    cam.distance = float(config.get("distance", 0.4 * env.model.stat.extent))
    cam.azimuth = 90.0
    cam.elevation = float(config.get("elevation", -20.0))
    return cam


def _load_actor(actor_path: Path, obs_dim: int, act_dim: int, max_action: float):
    import torch

    from td3core.networks import Actor

    hidden = tuple(int(h) for h in _run_config(actor_path).get("hidden", (256, 256)))
    actor = Actor(obs_dim, act_dim, hidden, max_action)
    actor.load_state_dict(torch.load(actor_path, weights_only=True, map_location="cpu"))
    actor.eval()
    return actor, torch


def _annotate(image, text: str):
    from PIL import ImageDraw

    draw = ImageDraw.Draw(image)
    draw.rectangle([0, 0, image.width, 16], fill=(255, 255, 255))
    draw.text((4, 2), text, fill=(0, 0, 0))
    return image


def _input_problem(args) -> str | None:
    """What is wrong with the command line before anything is opened, naming the option."""
    if (args.out_filmstrip or args.gif) and not args.actor:
        return "actor: --out-filmstrip/--gif need --actor"
    if args.actor and not args.actor.is_file():
        return f"actor: no such file {str(args.actor)!r}"
    if args.frames < 1:
        return f"frames: must be >= 1, got {args.frames}"
    return None


def _open_env(args):
    """The task of the actor's run (or --env-id, or the study's): (Env, None), or (None, the problem)."""
    from td3core.config import FIELDS
    from td3core.envs import Env

    run_env = _run_config(args.actor).get("env_id")
    if run_env and args.env_id and run_env != args.env_id:
        return None, f"env-id: {args.env_id!r}, but the actor's run trained on {run_env!r}"
    try:
        return Env(run_env or args.env_id or FIELDS["env_id"].default), None
    except ValueError as e:
        return None, str(e)


def _episode(env, obs, actor, torch, frame, camera):
    """One deterministic episode of the actor from obs: its frames, each frame's caption (Reacher: the
    fingertip's distance to the target; else the return so far), and a line of what happened."""
    reacher = env.is_reacher

    def distance() -> float:
        tip = env.env.get_body_com("fingertip") - env.env.get_body_com("target")
        return float(np.linalg.norm(tip[:2]))

    def caption() -> str:
        return f"t={t} d={distance():.3f}" if reacher else f"t={t} return={ret:.1f}"

    ret, t = 0.0, 0
    frames, texts = [frame(camera)], [caption()]
    done = terminated = False
    while not done:
        with torch.no_grad():
            action = actor(torch.as_tensor(obs, dtype=torch.float32)[None])[0].numpy()
        obs, reward, terminated, truncated = env.step(action)
        ret += reward
        t += 1
        done = terminated or truncated
        frames.append(frame(camera))
        texts.append(caption())
    end = f", final distance {distance():.3f} m" if reacher else (", fell" if terminated else "")
    return frames, texts, f"episode: {t} steps, return {ret:.2f}{end}"


def _write_filmstrip(path: Path, frames, texts, n: int, size: int) -> None:
    """n frames spread evenly over the episode, side by side, each with its caption."""
    from PIL import Image

    picks = np.unique(np.linspace(0, len(frames) - 1, n).round().astype(int))
    strip = Image.new("RGB", (size * len(picks), size), "white")
    for i, k in enumerate(picks):
        strip.paste(_annotate(frames[k].copy(), texts[k]), (i * size, 0))
    path.parent.mkdir(parents=True, exist_ok=True)
    strip.save(path)
    print(f"filmstrip ({len(picks)} frames) -> {path}")


def _write_gif(path: Path, frames, texts) -> None:
    """The episode as a GIF of at most GIF_FRAMES captioned frames."""
    every = -(-len(frames) // GIF_FRAMES)  # ceil: Reacher's 51 frames all stay
    annotated = [_annotate(f, s) for f, s in list(zip(frames, texts))[::every]]
    path.parent.mkdir(parents=True, exist_ok=True)
    annotated[0].save(path, save_all=True, append_images=annotated[1:], duration=80, loop=0)
    print(f"gif ({len(annotated)} frames) -> {path}")


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    problem = _input_problem(args)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco
    from PIL import Image

    env, problem = _open_env(args)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    reacher = env.is_reacher
    # The Reacher arena is 0.4 x 0.4 m; enlarge the offscreen buffer if asked for big frames.
    env.model.vis.global_.offwidth = max(env.model.vis.global_.offwidth, args.size)
    env.model.vis.global_.offheight = max(env.model.vis.global_.offheight, args.size)
    renderer = mujoco.Renderer(env.model, args.size, args.size)

    def frame(camera) -> Image.Image:
        renderer.update_scene(env.data, camera=camera)
        return Image.fromarray(renderer.render())

    obs = env.reset(seed=args.seed)
    args.out_scene.parent.mkdir(parents=True, exist_ok=True)
    scene = _camera(mujoco, elevation=-50.0, distance=1.0) if reacher else _tracking_camera(mujoco, env)
    frame(scene).save(args.out_scene)
    print(f"scene -> {args.out_scene}")

    if args.actor:
        actor, torch = _load_actor(args.actor, env.obs_dim, env.act_dim, env.max_action)
        top = _camera(mujoco, elevation=-90.0, distance=0.8) if reacher else _tracking_camera(mujoco, env)
        frames, texts, summary = _episode(env, obs, actor, torch, frame, top)
        print(summary)
        if args.out_filmstrip:
            _write_filmstrip(args.out_filmstrip, frames, texts, args.frames, args.size)
        if args.gif:
            _write_gif(args.gif, frames, texts)
    renderer.close()
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
