"""The `python -m td3core` command: arguments are parsed here and each subcommand's work is its module's.

`train` hands a configuration (td3core.config) and run options (td3core.options) to td3core.train;
`evaluate` and `render` parse their own arguments (td3core.final_eval, td3core.render).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import signal
import sys
from pathlib import Path

from td3core import products
from td3core.config import (
    FIELDS,
    LOCOMOTION_START_STEPS,
    METHODS,
    SHORT_START_TASKS,
    ConfigError,
    field_docs,
    parse_seeds,
    read_config_file,
    resolve,
    task_defaults,
)

# Hyper-parameters settable on the command line; the flag is the field name with dashes.
HYPER_FLAGS = [f for f in FIELDS if f not in ("method", "seed")]

USAGE = """\
usage: python -m td3core COMMAND [ARGS]    (python -m td3core COMMAND --help: its arguments)

A compact TD3 (Fujimoto et al., 2018), its ablations and DDPG, on MuJoCo Reacher-v5 or any
gymnasium MuJoCo task.

commands:
  train     train one run, or a group of runs that differ only in seed (--seeds)
  evaluate  a finished run's final evaluation, on episodes every run shares
  presets   print every method's resolved hyper-parameters, as JSON
  render    a scene image and a policy filmstrip of a finished run

examples:
  python -m td3core train --method td3 --seed 0 --out DIR [--tau X] [--policy-delay D] ...
  python -m td3core train --method td3 --seeds 0-9 --out DIR/seed{seed} ...   # a group: 10 runs, one process
  python -m td3core train --env-id Hopper-v5 ...   # any gymnasium MuJoCo task (default Reacher-v5)
  python -m td3core evaluate --run DIR             # writes DIR/final_evaluation.csv"""


def _default_text(name: str) -> str:
    """A hyper-parameter's default as a user types it on the command line (256,256, not (256, 256))."""
    if name == "start_steps":  # set by the task (config.task_defaults), not by the field's default
        short = task_defaults(SHORT_START_TASKS[0])["start_steps"]
        return f"the task's own: {short} on {', '.join(SHORT_START_TASKS)}, {LOCOMOTION_START_STEPS} on the others"
    value = FIELDS[name].default
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, tuple):
        return ",".join(str(v) for v in value) or "0"  # measure_every: no periods, typed as 0
    return str(value)


def _train_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m td3core train",
        description="Train one run, or a group of runs that differ only in seed (--seeds). The defaults"
        " below are TD3's; a --method preset changes some (python -m td3core presets prints each method's).",
    )
    p.add_argument("--method", default=None, help=f"one of {', '.join(METHODS)} (default td3)")
    p.add_argument("--seed", default=None, help="random seed (default 0)")
    p.add_argument(
        "--seeds",
        default=None,
        metavar="LIST",
        help="train these seeds together as one group, e.g. 0-9 or 0,3,5-7; --out must contain {seed}",
    )
    p.add_argument(
        "--out",
        required=True,
        type=Path,
        help="folder for the run's outputs; with --seeds, a path containing {seed} (one folder per run)",
    )
    docs = field_docs()
    p.add_argument("--config", type=Path, help="YAML/JSON file of hyper-parameters (flags override it)")
    for name in HYPER_FLAGS:
        p.add_argument(
            "--" + name.replace("_", "-"),
            dest=name,
            default=None,
            metavar="X",
            help=f"{docs.get(name, '')} (default {_default_text(name)})".replace("%", "%%"),
        )
    p.add_argument(
        "--checkpoint",
        type=Path,
        help="checkpoint file (default OUT/checkpoint.pt; a group: checkpoint-seeds<seeds>.pt)",
    )
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    p.add_argument(
        "--products",
        default=os.environ.get(products.ENV, "auto"),
        metavar="PATH",
        help=f"the kernels of the fp32 products on the CPU: {', '.join(products.CHOICES)} (default auto, or"
        f" ${products.ENV}): auto takes mkl-isa only where it is measured faster (docs/performance.md); a resumed"
        " run keeps its checkpoint's",
    )
    p.add_argument(
        "--fixed-actor",
        type=Path,
        help="fixed-policy mode: train critics only towards this actor.pt ({seed}: one per run of a group)",
    )
    p.add_argument("--log-every", type=int, default=2500, help="progress line period in steps")
    p.add_argument("--restart", action="store_true", help="discard an incompatible checkpoint and start over")
    p.add_argument(
        "--no-live-view",
        dest="live_view",
        action="store_false",
        help="write no TensorBoard scalars (default: each run's OUT/tensorboard/, for tensorboard --logdir)",
    )
    return p


def _fail(message: str) -> int:
    print(f"error: {message}", file=sys.stderr)
    return 2


class Stopped(KeyboardInterrupt):
    """SIGINT or SIGTERM (args[0]) reached `train`: it ends at once, as a kill does, keeping its checkpoint."""


_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _stop_on_signals() -> dict:
    """SIGINT and SIGTERM raise Stopped, once (a second signal does not interrupt the way out); returns
    the handlers they replace ({} off the main thread, where Python cannot set any)."""

    def stop(signum, frame):
        for s in _STOP_SIGNALS:
            signal.signal(s, signal.SIG_IGN)
        raise Stopped(signum)

    try:
        return {s: signal.signal(s, stop) for s in _STOP_SIGNALS}
    except ValueError:
        return {}


def train_main(argv: list[str], reexec: bool = False) -> int:
    """`train`; with `reexec` (the command's own process, not a caller's) it may re-execute itself on the
    product path it chooses (td3core.products)."""
    args = _train_parser().parse_args(argv)
    try:
        overrides = read_config_file(args.config) if args.config else {}
        for name in ["method", "seed", *HYPER_FLAGS]:
            if getattr(args, name) is not None:
                overrides[name] = getattr(args, name)
        if args.seeds is not None and args.seed is not None:
            raise ConfigError("seeds: give --seed S (one run) or --seeds LIST (a group), not both")
        seeds = parse_seeds(args.seeds) if args.seeds is not None else None
        if seeds is not None:
            overrides["seed"] = seeds[0]
        cfg = resolve(overrides.pop("method", "td3"), overrides)
        seeds = seeds or [cfg.seed]
    except ConfigError as e:
        return _fail(str(e))
    template = "{seed}" in str(args.out)
    if len(seeds) > 1 and not template:
        return _fail(
            f"out: a group of {len(seeds)} seeds needs {{seed}} in --out (one folder per run), got {str(args.out)!r}"
        )
    if args.fixed_actor is not None and len(seeds) > 1 and "{seed}" not in str(args.fixed_actor):
        return _fail("fixed-actor: a group needs {seed} in --fixed-actor (each run fixes its own actor)")
    if args.threads < 1:
        return _fail(f"threads: must be >= 1, got {args.threads}")
    if args.checkpoint is not None and cfg.checkpoint_every == 0:
        return _fail("checkpoint: --checkpoint is given but --checkpoint-every is 0, so none would be written")
    if args.log_every < 1:
        return _fail(f"log-every: must be >= 1, got {args.log_every}")
    if args.products not in products.CHOICES:
        given = any(a == "--products" or a.startswith("--products=") for a in argv)
        source = "--products" if given else f"${products.ENV}"
        return _fail(f"products: {source} is {args.products!r}; choose one of {', '.join(products.CHOICES)}")

    # Ctrl-C or a kill (the workflow's clean stop, workflow/td3workflow/clean_stop.py) ends training with a line
    # and exit status 128 + the signal, not a traceback; files are atomic, so it is a kill's outcome.
    products_choice = _product_path(args, seeds, argv, reexec)
    previous = _stop_on_signals()
    try:
        return _train(args, cfg, seeds, argv, products_choice)
    except Stopped as e:
        from td3core.options import RunOptions

        path = RunOptions(out=args.out, checkpoint=args.checkpoint).checkpoint_path(seeds)
        kept = (
            f"its checkpoint {path} is kept and the same command resumes from it"
            if path.exists()
            else "no checkpoint had been written: the same command starts over"
        )
        print(f"stopped by {signal.Signals(e.args[0]).name}: {kept}", flush=True)
        return 128 + e.args[0]
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _product_path(args: argparse.Namespace, seeds: list[int], argv: list[str], reexec: bool) -> str:
    """Why this process multiplies on its product path. Where the path chosen is not the one it runs on,
    the command re-executes itself with it (MKL fixes its kernels once per process), so this returns
    only in a process on its path, or with the reason it stays on another."""
    from td3core.options import RunOptions

    device = args.device
    if device == "auto":
        import torch

        device = "cuda" if torch.cuda.is_available() else "cpu"
    checkpoint = RunOptions(out=args.out, checkpoint=args.checkpoint).checkpoint_path(seeds)
    path, why = products.choose(args.products, device, None if args.restart else checkpoint)
    here = products.active()
    if path == here:
        os.environ.pop(products.REEXEC_ENV, None)  # not inherited by what this process starts
        return why
    if not reexec:
        return f"{why}, but {path} needs a new process: this one, a caller's, runs {here}"
    if os.environ.get(products.REEXEC_ENV):
        os.environ.pop(products.REEXEC_ENV)
        print(f"WARNING: products {path} ({why}) was not loaded in the re-executed process; {here} instead")
        return f"{why}, but the dynamic linker did not load its library: {here} instead"
    env = products.environment(path)
    env[products.REEXEC_ENV] = "1"
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, [sys.executable, "-m", "td3core", "train", *argv], env)
    raise AssertionError("unreachable: execve returns only by raising")


def _train(args: argparse.Namespace, cfg, seeds: list[int], argv: list[str], products_choice: str) -> int:
    from td3core.checkpoint import CheckpointError
    from td3core.options import RunOptions
    from td3core.runtime import configure_process
    from td3core.train import train

    opts = RunOptions(
        out=args.out,
        checkpoint=args.checkpoint,
        threads=args.threads,
        device=args.device,
        fixed_actor=args.fixed_actor,
        log_every=args.log_every,
        restart=args.restart,
        live_view=args.live_view,
        # What a user types, not this machine's path to td3core/__main__.py.
        command=shlex.join(["python", "-m", "td3core", "train", *argv]),
        products_choice=products_choice,
    )
    for s in seeds:
        actor, out = opts.member_fixed_actor(s), opts.member_out(s)
        if actor is not None and not actor.is_file():
            return _fail(f"fixed-actor: no such file {str(actor)!r}")
        if out.exists() and not out.is_dir():
            return _fail(f"out: {str(out)!r} exists and is not a folder")
    configure_process(args.threads)
    try:
        train(cfg, seeds, opts, log=lambda s: print(s, flush=True))
    except (CheckpointError, ValueError) as e:
        return _fail(str(e))
    return 0


def main(argv: list[str] | None = None, reexec: bool = False) -> int:
    """The command; `reexec`: this is `python -m td3core`'s own process, which `train` may re-execute."""
    argv = list(sys.argv[1:] if argv is None else argv)
    commands = "train, evaluate, presets, render"
    if not argv or argv[0] in ("-h", "--help"):
        print(USAGE)
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    if command == "train":
        return train_main(rest, reexec)
    if command == "evaluate":
        from td3core import final_eval

        return final_eval.main(rest)
    if command == "presets":
        print(json.dumps({m: resolve(m).to_dict() for m in METHODS}, indent=2))
        return 0
    if command == "render":
        from td3core import render

        return render.main(rest)
    return _fail(f"unknown command {command!r}; choose one of {commands}")
