"""Keep freed host memory in the process for the next update (glibc's malloc), instead of handing it back.

One fp32 update of the image network allocates and frees about a dozen 1–24 MB buffers (activations, their
gradients, the zero-filled input gradient of the first max-pool's backward). glibc serves blocks above its mmap
threshold (128 KiB at start, raised up to 32 MiB by what is freed) with fresh ``mmap`` s, and trims the top of the
heap once more than twice that is free, so each update page-faults those megabytes in again (~30 000 faults per
batch-32 update). On the 2-core Xeon VM of docs/results.md ("Freed memory kept") that cost up to ~25 % of an image
update and ~10 % of a map-only one when the host made faults expensive, and nothing when it was quiet. Raising
``M_MMAP_THRESHOLD`` to its maximum and ``M_TRIM_THRESHOLD`` to 1 GiB keeps the pages mapped between updates:
the same arithmetic on the same values, bit for bit, with fewer page faults; the cost is that up to the peak of
one update stays resident after it.

Hand-written because it is one C call: torch's own advice for CPUs is to preload jemalloc or tcmalloc
(``torch.backends.xeon.run_cpu``), which a plain pip install does not have. It does nothing off glibc (macOS,
musl), when ``CANOPY_KEEP_FREED_MEMORY=0``, or when the user already tuned glibc through its own
``MALLOC_MMAP_THRESHOLD_`` / ``MALLOC_TRIM_THRESHOLD_`` variables.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
"""mallopt parameters (glibc's malloc.h)."""

MMAP_THRESHOLD = 32 * 1024 * 1024
"""glibc's largest mmap threshold on 64-bit (``DEFAULT_MMAP_THRESHOLD_MAX``); larger blocks (the replay's storage)
still get their own mapping."""
TRIM_THRESHOLD = 1 << 30

OPT_OUT = "CANOPY_KEEP_FREED_MEMORY"
GLIBC_TUNING = ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_")

_applied: bool | None = None


def keep_freed_memory() -> bool:
    """Set glibc's mmap and trim thresholds once per process; return whether they are set (see module docstring)."""
    global _applied
    if _applied is None:
        _applied = _set_thresholds()
    return _applied


def _set_thresholds() -> bool:
    if os.environ.get(OPT_OUT, "1") == "0" or any(name in os.environ for name in GLIBC_TUNING):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    except OSError:
        return False
    if not hasattr(libc, "gnu_get_libc_version") or not hasattr(libc, "mallopt"):
        return False  # not glibc: other allocators have other knobs
    return bool(libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(libc.mallopt(M_TRIM_THRESHOLD,
                                                                                    TRIM_THRESHOLD))
