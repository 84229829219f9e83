"""Memory allocator setting for the training process (speed only: no arithmetic changes).

Each update allocates and frees a few dozen half-megabyte activations. glibc returns freed blocks
above its trim and mmap thresholds to the OS and page-faults them back in one step later;
`keep_freed_memory()` keeps them in its heap instead (about 3% of a step here, within the noise of
this shared machine; the heap grows by the update's working set, a few tens of MiB). jemalloc,
preloaded, measures +2% (fp32) and +3% (bf16), also within the noise, so it is not used.
"""

from __future__ import annotations

import ctypes


def keep_freed_memory() -> None:
    """Stop glibc from trimming its heap and unmapping blocks under 32 MiB on free. No-op elsewhere."""
    try:
        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt(-1, 1 << 30)  # M_TRIM_THRESHOLD
        libc.mallopt(-3, 1 << 25)  # M_MMAP_THRESHOLD (glibc's maximum, 32 MiB)
    except (OSError, AttributeError):
        pass
