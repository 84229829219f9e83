"""How a training command runs, as opposed to what it computes (td3core.config): folders, device, logging.

A group's paths hold the placeholder {seed}: one run folder (and fixed actor) per member.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from td3core.config import seed_spec

SEED = "{seed}"  # the placeholder of a group's --out (and --fixed-actor) path


@dataclass
class RunOptions:
    """How to run, as opposed to what to compute (never part of a run's identity)."""

    out: Path
    """Folder of the final outputs; for a group, a path with {seed} (one folder per member)."""
    checkpoint: Path | None = None
    """Checkpoint file; default out/checkpoint.pt, for a group checkpoint-seeds<seeds>.pt beside the member folders."""
    threads: int = 1
    """torch intra-op threads (1 lets two jobs share two cores)."""
    device: str = "auto"
    """auto (CUDA when present), cpu or cuda."""
    fixed_actor: Path | None = None
    """Fixed-policy mode: this actor.pt ({seed} per member) is loaded and never trained; only critics learn."""
    log_every: int = 2500
    """Progress line period in steps."""
    restart: bool = False
    """Discard an incompatible checkpoint instead of refusing to run."""
    live_view: bool = True
    """Write TensorBoard scalars into each run folder's tensorboard/ while it trains (td3core/live.py)."""
    command: str | None = None
    """The command as a user types it (run.json's `command`); default: this process's own arguments."""
    products_choice: str = "the path of the process that called train"
    """Why the process runs on its product path (td3core.products.choose; run.json's `products_choice`)."""

    def member_out(self, seed: int) -> Path:
        return Path(str(self.out).replace(SEED, str(seed)))

    def member_fixed_actor(self, seed: int) -> Path | None:
        return Path(str(self.fixed_actor).replace(SEED, str(seed))) if self.fixed_actor else None

    def checkpoint_path(self, seeds: list[int]) -> Path:
        if self.checkpoint:
            return Path(self.checkpoint)
        if SEED not in str(self.out):
            return Path(self.out) / "checkpoint.pt"
        # The deepest folder above every member folder: where the group's one checkpoint lives.
        parts = Path(self.out).parts
        base = Path(*parts[: next(i for i, p in enumerate(parts) if SEED in p)] or ["."])
        return base / f"checkpoint-seeds{seed_spec(seeds)}.pt"
