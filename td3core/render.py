"""Pictures of Reacher-v5 with MuJoCo's own offscreen renderer: the scene, and a trained policy.

    python -m td3core render --out-scene scene.png --actor RUN/actor.pt \
        --out-filmstrip strip.png [--gif reach.gif] [--seed S] [--frames N]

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
    return p


def _camera(mujoco, elevation: float, distance: float = 0.62):
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = (0.0, 0.0, 0.0)
    cam.distance = distance
    cam.azimuth = 90.0
    cam.elevation = elevation
    return cam


def _load_actor(actor_path: Path, obs_dim: int, act_dim: int, max_action: float):
    import torch

    from td3core.networks import Actor

    run_json = actor_path.parent / "run.json"
    hidden = (256, 256)
    if run_json.exists():
        hidden = tuple(int(h) for h in json.loads(run_json.read_text())["config"]["hidden"])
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


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if (args.out_filmstrip or args.gif) and not args.actor:
        print("error: actor: --out-filmstrip/--gif need --actor", file=sys.stderr)
        return 2
    if args.actor and not args.actor.is_file():
        print(f"error: actor: no such file {str(args.actor)!r}", file=sys.stderr)
        return 2
    if args.frames < 1:
        print(f"error: frames: must be >= 1, got {args.frames}", file=sys.stderr)
        return 2
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco
    from PIL import Image

    from td3core.envs import Env

    env = Env("Reacher-v5")
    # The arena is 0.4 x 0.4 m; enlarge the offscreen buffer if asked for big frames.
    env.model.vis.global_.offwidth = max(env.model.vis.global_.offwidth, args.size)
    env.model.vis.global_.offheight = max(env.model.vis.global_.offheight, args.size)
    renderer = mujoco.Renderer(env.model, args.size, args.size)

    def frame(camera) -> Image.Image:
        renderer.update_scene(env.data, camera=camera)
        return Image.fromarray(renderer.render())

    obs = env.reset(seed=args.seed)
    args.out_scene.parent.mkdir(parents=True, exist_ok=True)
    frame(_camera(mujoco, elevation=-50.0, distance=1.0)).save(args.out_scene)
    print(f"scene -> {args.out_scene}")

    if args.actor:
        actor, torch = _load_actor(args.actor, env.obs_dim, env.act_dim, env.max_action)
        top = _camera(mujoco, elevation=-90.0, distance=0.8)
        frames, texts = [], []

        def distance() -> float:
            tip = env.env.get_body_com("fingertip") - env.env.get_body_com("target")
            return float(np.linalg.norm(tip[:2]))

        ret, t = 0.0, 0
        frames.append(frame(top))
        texts.append(f"t={t} d={distance():.3f}")
        done = False
        while not done:
            with torch.no_grad():
                action = actor(torch.as_tensor(obs, dtype=torch.float32)[None])[0].numpy()
            obs, reward, terminated, truncated = env.step(action)
            ret += reward
            t += 1
            done = terminated or truncated
            frames.append(frame(top))
            texts.append(f"t={t} d={distance():.3f}")
        print(f"episode: {t} steps, return {ret:.2f}, final distance {distance():.3f} m")
        if args.out_filmstrip:
            picks = np.unique(np.linspace(0, len(frames) - 1, args.frames).round().astype(int))
            strip = Image.new("RGB", (args.size * len(picks), args.size), "white")
            for i, k in enumerate(picks):
                strip.paste(_annotate(frames[k].copy(), texts[k]), (i * args.size, 0))
            args.out_filmstrip.parent.mkdir(parents=True, exist_ok=True)
            strip.save(args.out_filmstrip)
            print(f"filmstrip ({len(picks)} frames) -> {args.out_filmstrip}")
        if args.gif:
            annotated = [_annotate(f, s) for f, s in zip(frames, texts)]
            args.gif.parent.mkdir(parents=True, exist_ok=True)
            annotated[0].save(args.gif, save_all=True, append_images=annotated[1:], duration=80, loop=0)
            print(f"gif ({len(annotated)} frames) -> {args.gif}")
    renderer.close()
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
