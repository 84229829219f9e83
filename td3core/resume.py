"""Resuming: what a checkpoint holds, whether a command may resume it or a finished run, and what trained it.

A command resumes only what it would itself have computed: a checkpoint or a finished run made with
other hyper-parameters is refused by name, never overwritten. A resumed group keeps the precision
its checkpoint chose, and its run.json records every process that trained it (`trained_on`).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import torch

from td3core import checkpoint as ckpt
from td3core.config import SCHEDULE_FIELDS, TD3Config, seed_spec
from td3core.group import Group
from td3core.options import RunOptions
from td3core.outputs import file_sha256
from td3core.runtime import choose_precision

# The layout of a checkpoint; a checkpoint of another format is refused. 3: the actor's parameters
# (and its optimiser's state) in networks.param_order, as the critic's.
CHECKPOINT_FORMAT = 3
# Hyper-parameters that may differ between a checkpoint and the command that resumes it: they
# change when the run ends or how often it saves, not what it computed so far.
RESUMABLE_CHANGES = {"total_steps", "checkpoint_every", *SCHEDULE_FIELDS}


def config_differences(saved: dict, cfg: TD3Config, ignore=RESUMABLE_CHANGES) -> list[str]:
    now = cfg.to_dict()
    return [f"{k} (saved {saved.get(k)!r}, now {now[k]!r})" for k in now if k not in ignore and saved.get(k) != now[k]]


def save_checkpoint(path: Path, group: Group, opts: RunOptions, elapsed_s: float, trained_on: list[dict]) -> None:
    """Everything a killed group needs to go on as if uninterrupted (resumable_state reads it back)."""
    ckpt.save_torch(
        path,
        {
            "format": CHECKPOINT_FORMAT,
            "config": group.cfg.to_dict(),
            "group": group.state_dict(),
            "fixed_actor": str(opts.fixed_actor) if opts.fixed_actor else None,
            "elapsed_s": elapsed_s,
            "trained_on": trained_on,
        },
    )


def resumable_state(path: Path, cfg: TD3Config, seeds: list[int], opts: RunOptions, log) -> dict | None:
    """The checkpoint's state when it can resume this command; None when there is none (or --restart)."""
    if not path.exists():
        return None
    try:
        state = ckpt.read_checkpoint(path)
        if state.get("format") != CHECKPOINT_FORMAT:
            raise ckpt.CheckpointError(
                f"checkpoint {str(path)!r} has format {state.get('format')!r}, this td3core writes {CHECKPOINT_FORMAT}"
            )
        diffs = config_differences(state["config"], cfg, RESUMABLE_CHANGES | {"seed", *_unchecked(cfg)})
        if state["fixed_actor"] != (str(opts.fixed_actor) if opts.fixed_actor else None):
            diffs.append(f"fixed_actor (checkpoint {state['fixed_actor']!r}, now {str(opts.fixed_actor)!r})")
        extra = sorted(set(state["group"]["seeds"]) - set(seeds))
        if extra:
            diffs.append(f"seeds (checkpoint holds {seed_spec(extra)}, not asked for now)")
        if diffs:
            raise ckpt.CheckpointError(
                f"checkpoint {str(path)!r} was made with other hyper-parameters: " + "; ".join(diffs)
            )
    except ckpt.CheckpointError as e:
        if not opts.restart:
            raise ckpt.CheckpointError(
                f"{e}. Nothing was changed; delete it or pass --restart to start over."
            ) from None
        log(f"WARNING: {e}; starting over (--restart)")
        path.rename(path.with_name(path.name + ".discarded"))
        return None
    return state


def _unchecked(cfg: TD3Config) -> set[str]:
    """Saved settings that the command does not fix: with precision auto, a run keeps the one it chose."""
    return {"precision"} if cfg.precision == "auto" else set()


def resolve_precision(cfg: TD3Config, device: torch.device, state: dict | None) -> tuple[TD3Config, str]:
    """precision auto made concrete, and why: a resumed group keeps its checkpoint's (so that it computes
    what it would have uninterrupted, on any machine), a new one takes the device's faster path."""
    if cfg.precision != "auto":
        return cfg, "asked for"
    if state is not None:
        precision, why = state["config"]["precision"], "auto: the checkpoint's"
    else:
        precision, why = choose_precision(device)
        why = f"auto: {why}"
    return dataclasses.replace(cfg, precision=precision), why


def finished_members(cfg: TD3Config, seeds: list[int], opts: RunOptions) -> list[int]:
    """The seeds whose run folder already holds a finished run of this configuration (run.json).

    A finished run made with other hyper-parameters is an error naming them: it is never overwritten.
    """
    done = []
    for s in seeds:
        run_json = opts.member_out(s) / "run.json"
        if not run_json.exists():
            continue
        try:
            info = json.loads(run_json.read_text())
            saved, fixed = info["config"], info.get("fixed_actor")
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise ValueError(f"out: {str(run_json)!r} cannot be read ({e}); remove it to train again") from None
        ignore = {"checkpoint_every", *SCHEDULE_FIELDS, *_unchecked(cfg)}  # a schedule never changes training
        diffs = config_differences(saved, dataclasses.replace(cfg, seed=s), ignore)
        member_fixed = str(opts.member_fixed_actor(s)) if opts.fixed_actor else None
        if fixed != member_fixed:
            diffs.append(f"fixed_actor (saved {fixed!r}, now {member_fixed!r})")
        elif fixed and info.get("fixed_actor_sha256") != file_sha256(opts.member_fixed_actor(s)):
            continue  # the fixed actor has changed since: that run is stale and is trained again
        if diffs:
            raise ValueError(
                f"out: {str(run_json.parent)!r} already holds a finished run made with other "
                f"hyper-parameters: {'; '.join(diffs)}; remove it to train again"
            )
        done.append(s)
    return done


def trained_on_so_far(state: dict | None, here: dict, step: int, log) -> list[dict]:
    """Every process that has trained a group: its machine and td3core commit and when it started
    (`here`: {"machine", "commit", "started_at"}), with the step and the group's elapsed seconds at
    which it took over. Each resume appends its own entry, so run.json shows every interruption.

    Numbers are reproducible per machine and code only, so a group resumed on another machine warns
    (its later steps match neither machine's uninterrupted run), and one resumed by another commit
    says so (they match only if that commit trains the same)."""
    if state is None:
        return [{**here, "from_step": 0, "from_seconds": 0.0}]
    # A checkpoint that records no machine (or commit): its steps are taken as trained on an unknown one.
    before = state.get("trained_on") or [{"machine": None, "from_step": 0, "from_seconds": 0.0}]
    last = before[-1]
    commits = (
        f"td3core at {here['commit'] or 'no recorded commit'}; the checkpoint was written at"
        f" {last.get('commit') or 'a commit it does not record'}"
    )
    if last["machine"] != here["machine"]:
        wrote = last["machine"] or "a machine the checkpoint does not record"
        also = "" if last.get("commit") == here["commit"] else f" ({commits})"
        log(
            f"WARNING: resuming at step {step} on {here['machine']}; the checkpoint was written on {wrote}"
            f"{also}. From here on this run's numbers are not those an"
            " uninterrupted run on either machine gives (run.json records both: trained_on)"
        )
    elif last.get("commit") != here["commit"]:
        log(f"resuming at step {step} with {commits} (run.json records both: trained_on)")
    return [*before, {**here, "from_step": step, "from_seconds": float(state["elapsed_s"])}]
