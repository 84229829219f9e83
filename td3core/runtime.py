"""Process-wide settings of a training command: threads, denormals, the allocator.

They belong to the command's entry, not to a run: a process that trains a group sets them once.
Flushing denormals changes results in their last bits (values below 1e-38 become 0), so a run is
reproducible under the same entry: `python -m td3core train` always sets it.
"""

from __future__ import annotations

import torch

from td3core import allocator


def configure_process(threads: int) -> None:
    # Flush denormals to zero: Adam's moments of dead ReLU units decay geometrically into the
    # denormal range, where every CPU operation on them is ~100x slower (measured: 10% of a step).
    # Set before torch starts its worker threads, which inherit it.
    torch.set_flush_denormal(True)
    torch.set_num_threads(threads)
    allocator.keep_freed_memory()


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("device: cuda was asked for but torch sees no CUDA device")
    return torch.device(name)
