"""The product path: which kernels multiply a training process's fp32 matrices on the CPU.

torch's CPU build multiplies fp32 matrices with MKL, linked into libtorch_cpu. MKL chooses its
kernels by instruction set only on a CPU it takes for Intel's (its exported check
`mkl_serv_intel_cpu_true`); on any other it takes a generic branch. On an AMD Zen 5 (full-width
AVX-512) that branch runs the update's products at under half of what MKL's AVX-512 kernels do
(docs/performance.md, "Product floor"). Two paths, one per process, fixed when it starts:

  default   MKL as torch calls it.
  mkl-isa   MKL's kernels for the CPU's instruction set: the process runs with a one-function library
            preloaded (td3core/native/mkl_isa.c) whose check answers yes.

Why a preloaded library: the check is called through libtorch_cpu's PLT, so the dynamic linker's
standard interposition (LD_PRELOAD) replaces it without touching torch's files or code. It is built
from the repo's source by the system C compiler at first use (into the environment, once per
source), and where it cannot be built or loaded the run takes the default path with one line
saying why. MKL reads the answer once per process, so `python -m td3core train` re-executes itself
with the library when the path it chooses is not the one it runs on (td3core.cli).

`--products auto` (the default; TD3CORE_PRODUCTS sets another for every command) chooses mkl-isa
only where it was measured faster: an AMD CPU with full-width AVX-512 (family 26 and later). A
resumed run keeps the path its checkpoint was trained on, as it keeps its precision.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path

PATHS = ("default", "mkl-isa")
CHOICES = ("auto", *PATHS)
ENV = "TD3CORE_PRODUCTS"  # the default of --products: set it to default to turn the choice off everywhere
# Set on the process td3core re-executes, so that a preload the dynamic linker refused cannot loop.
REEXEC_ENV = "TD3CORE_PRODUCTS_REEXEC"
SOURCE = Path(__file__).resolve().parent / "native" / "mkl_isa.c"
MARKER = "td3core_mkl_isa_preloaded"  # a symbol only the preloaded library defines
# AMD's first family whose AVX-512 units are full width (Zen 5); Zen 4 (family 25) splits each
# 512-bit operation in two and its default path already reaches its FMA peak.
FULL_WIDTH_AVX512_FAMILY = 26

# What a run.json and a machine string say of each path.
DESCRIPTION = {"default": "MKL as torch calls it", "mkl-isa": "MKL's kernels for the CPU's instruction set"}


class Unavailable(RuntimeError):
    """The mkl-isa path cannot be used here; the message says why."""


@dataclass(frozen=True)
class CpuId:
    """What the choice reads of the CPU: /proc/cpuinfo's vendor, family and AVX-512 flag."""

    vendor: str  # GenuineIntel, AuthenticAMD, ...
    family: int
    avx512: bool  # avx512f


@cache
def cpu_id() -> CpuId:
    fields: dict[str, str] = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if not line.strip():
                break  # the first processor's block is the machine's
            key, _, value = line.partition(":")
            fields.setdefault(key.strip(), value.strip())
    except OSError:
        pass
    family = fields.get("cpu family", "")
    return CpuId(
        vendor=fields.get("vendor_id", "unknown"),
        family=int(family) if family.isdigit() else -1,
        avx512="avx512f" in fields.get("flags", "").split(),
    )


def auto_path(cpu: CpuId) -> tuple[str, str]:
    """`--products auto`: the path measured faster on this CPU, and why."""
    if cpu.vendor == "AuthenticAMD" and cpu.avx512 and cpu.family >= FULL_WIDTH_AVX512_FAMILY:
        return "mkl-isa", f"auto: AMD family {cpu.family} with full-width AVX-512, where MKL's generic branch is slow"
    if cpu.vendor == "GenuineIntel":
        return "default", "auto: an Intel CPU, where MKL dispatches by instruction set itself"
    return "default", f"auto: {cpu.vendor} family {cpu.family}, where mkl-isa is not measured faster"


def active() -> str:
    """The path this process runs on: mkl-isa when the library is preloaded, else default."""
    try:
        getattr(ctypes.CDLL(None), MARKER)
    except (AttributeError, OSError, TypeError):  # TypeError: no process-wide handle (not ELF)
        return "default"
    return "mkl-isa"


def mkl_branch() -> int | None:
    """MKL's code branch in this process (`mkl_serv_cpu_detect`: 0 is its generic branch, higher numbers
    its instruction-set branches), or None where this torch has no MKL. Read after a product has run."""
    import torch

    lib = Path(torch.__file__).parent / "lib" / "libtorch_cpu.so"
    try:
        return int(ctypes.CDLL(str(lib)).mkl_serv_cpu_detect())
    except (OSError, AttributeError):
        return None


def library() -> Path:
    """The preload library, built from SOURCE on first use; raises Unavailable naming why it cannot be."""
    digest = hashlib.sha256(SOURCE.read_bytes()).hexdigest()[:12]
    name = f"libtd3core_mkl_isa-{digest}.so"
    places = [Path(sys.prefix) / "lib" / "td3core", Path.home() / ".cache" / "td3core"]
    for place in places:
        if (place / name).is_file():
            return place / name
    compiler = os.environ.get("CC", "cc")
    if shutil.which(compiler) is None:
        raise Unavailable(f"no C compiler ({compiler!r}) to build {SOURCE.name}")
    errors = []
    for place in places:
        try:
            place.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", dir=place)
            os.close(fd)
        except OSError as e:
            errors.append(f"{place}: {e.strerror}")
            continue
        try:
            build = [compiler, "-shared", "-fPIC", "-O2", "-o", tmp, str(SOURCE)]
            done = subprocess.run(build, capture_output=True, text=True, timeout=120)
            if done.returncode:
                raise Unavailable(f"{' '.join(build)} failed: {done.stderr.strip()[-300:]}")
            os.replace(tmp, place / name)  # atomic: jobs starting together each build, one file results
            return place / name
        finally:
            Path(tmp).unlink(missing_ok=True)
    raise Unavailable("nowhere to build it: " + "; ".join(errors))


def environment(path: str, base: dict[str, str] | None = None) -> dict[str, str]:
    """`base` (default os.environ) with the preload that runs a new process on `path`; raises Unavailable."""
    env = dict(os.environ if base is None else base)
    kept = [p for p in env.get("LD_PRELOAD", "").split() if "libtd3core_mkl_isa" not in p]
    if path == "mkl-isa":
        kept.insert(0, str(library()))
    if kept:
        env["LD_PRELOAD"] = " ".join(kept)
    else:
        env.pop("LD_PRELOAD", None)
    return env


def checkpoint_path_of(checkpoint: Path) -> str | None:
    """The path a checkpoint's last process trained on (None: no checkpoint, or one from before paths)."""
    if not checkpoint.is_file():
        return None
    import torch

    try:  # mmap: only the small records are read, not the replay buffers
        state = torch.load(checkpoint, map_location="cpu", weights_only=True, mmap=True)
        return state["trained_on"][-1].get("products")
    except Exception:  # noqa: BLE001 - an unreadable checkpoint is reported by the resume itself
        return None


def choose(requested: str, device: str, checkpoint: Path | None = None) -> tuple[str, str]:
    """The path a training command runs on, and why: the one asked for, or under auto the checkpoint's
    (a resumed run keeps its path) or the CPU's (auto_path); default where mkl-isa cannot be had."""
    if requested not in CHOICES:
        raise ValueError(f"products: {requested!r} is not one of {', '.join(CHOICES)}")
    if device == "cuda":
        return "default", "CUDA: the CPU's products are not the update's"
    kept = checkpoint_path_of(checkpoint) if requested == "auto" and checkpoint is not None else None
    if requested != "auto":
        path, why = requested, "asked for"
    elif kept in PATHS:
        path, why = kept, "auto: the checkpoint's"
    else:
        path, why = auto_path(cpu_id())
    if path == "mkl-isa":
        try:
            library()
        except Unavailable as e:
            return "default", f"mkl-isa unavailable ({e}); the default path instead"
    return path, why
