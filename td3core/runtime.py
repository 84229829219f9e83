"""Process-wide settings of a training command: threads, denormals, the allocator.

They belong to the command's entry, not to a run: a process that trains a group sets them once.
Flushing denormals changes results in their last bits (values below 1e-38 become 0), so a run is
reproducible under the same entry: `python -m td3core train` always sets it.
"""

from __future__ import annotations

import platform
import subprocess
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import torch

from td3core import allocator, products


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


@dataclass(frozen=True)
class CpuKind:
    """What the CPU offers the products: the vector ISA torch dispatches to and its bf16 engines."""

    model: str  # /proc/cpuinfo's model name
    capability: str  # torch's dispatch level: AVX512, AVX2, DEFAULT, ...
    amx: bool  # AMX tiles (bf16 products at several times the vector rate)
    avx512_bf16: bool  # bf16 dot-product instructions; without them bf16 products are emulated

    @property
    def matrix_engine(self) -> str:
        """What multiplies bf16 here: AMX tiles, avx512_bf16's dot products, or nothing (emulated)."""
        return "AMX" if self.amx else "avx512_bf16, no AMX" if self.avx512_bf16 else "no bf16 instructions"

    def __str__(self) -> str:
        return f"{self.model} ({self.capability}; {self.matrix_engine})"


@cache
def cpu_kind() -> CpuKind:
    """This machine's CPU kind (cached: it cannot change under a running process)."""
    model = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return CpuKind(
        model=model,
        capability=torch.backends.cpu.get_cpu_capability(),
        amx=bool(torch.cpu._is_amx_tile_supported()),
        avx512_bf16=bool(torch.cpu._is_avx512_bf16_supported()),
    )


def machine(device: torch.device) -> str:
    """What computes a run's numbers: the CPU kind and, off the default, its product path (td3core.products),
    or the GPU. Results are reproducible per machine, so runs on different paths are noted as machines are."""
    if device.type == "cuda":
        return f"CUDA {torch.cuda.get_device_name(device)}"
    path = products.active()
    return str(cpu_kind()) + ("" if path == "default" else f"; {products.DESCRIPTION[path]}")


def git_commit(path: Path, only: str | None = None) -> str | None:
    """The commit checked out at `path`, "-dirty" when tracked files have uncommitted changes; with
    `only` (a path under `path`), the last commit that changed it and its own changes alone. None
    outside a git checkout or without git."""
    spec = ["--", only] if only else []
    # --no-optional-locks: parallel training jobs must not take the index lock from a user's commit.
    git = ["git", "--no-optional-locks", "-C", str(path)]
    try:
        commit = subprocess.run([*git, "log", "-1", "--format=%H", *spec], capture_output=True, text=True, check=True)
        dirty = subprocess.run(
            [*git, "status", "--porcelain", "--untracked-files=no", *spec], capture_output=True, text=True, check=True
        )
    except (OSError, subprocess.CalledProcessError):
        return None
    if not (last := commit.stdout.strip()):
        return None  # nothing committed there yet
    return last + ("-dirty" if dirty.stdout.strip() else "")


@cache
def code_commit() -> str | None:
    """The td3core that computes this process's numbers: the last commit that changed td3core
    ("-dirty": td3core has uncommitted changes). Other files cannot change a run, so a pull that
    changes only them (docs, figures) keeps it. A run records it with its machine."""
    return git_commit(Path(__file__).resolve().parent, only=".")


def choose_precision(device: torch.device, cpu: CpuKind | None = None) -> tuple[str, str]:
    """`--precision auto`: the faster training precision on this device, and why.

    The update's time is mostly its wide products, so the choice follows what the CPU multiplies
    bf16 with (docs/performance.md, "Training speed", measures each kind). On CUDA it is not
    measured: bf16, which a GPU's tensor cores multiply at several times the fp32 rate.
    """
    if device.type == "cuda":
        return "bf16", "CUDA (unmeasured)"
    cpu = cpu or cpu_kind()
    if cpu.amx:
        return "bf16", f"bf16 products on AMX tiles ({cpu.model})"
    if cpu.avx512_bf16:
        return "bf16", f"bf16 products on avx512_bf16 ({cpu.model})"
    return "fp32", f"no bf16 instructions: bf16 products would be emulated, slower than fp32 ({cpu.model})"
