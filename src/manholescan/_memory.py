"""The C allocator's hold on freed memory: kept for the next frame instead of handed back to the system."""

from __future__ import annotations

import ctypes
import sys

# glibc's mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3


def keep_freed_memory(*, trim_mb: int = 512, mmap_mb: int = 64) -> bool:
    """Ask glibc's malloc to keep up to ``trim_mb`` of freed memory and to serve blocks under ``mmap_mb`` from it.

    An inspection allocates its per-point arrays afresh (a 640x480 cloud: 2.5-7.5 MB each). glibc returns
    freed memory at the heap's top to the system once more than twice the last block size is free there,
    and maps blocks over its threshold directly, so whether the next frame's arrays reuse that memory or
    fault in new pages depends on where other allocations happened to land: in some runs about 3,000 page
    faults per inspection, 3-5 ms of system time on a 25 ms frame (``benchmarks/bench_frame.py``). With
    the thresholds fixed the pages stay mapped across frames; the price is that the process keeps its peak
    (a few hundred MB at most) instead of shrinking between frames. Called by the command line and the batch
    workers; a program that inspects frame after frame (``inspect_frame``) may call it once. Returns False
    where the C library is not glibc (nothing is changed).
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(_M_TRIM_THRESHOLD, trim_mb << 20)) and bool(mallopt(_M_MMAP_THRESHOLD, mmap_mb << 20))
