"""Keep freed memory in the process for the next batch flight (glibc's malloc; a no-op elsewhere).

A batch flight allocates some 4-5 MB of arrays (its sensor noise, truth and telemetry
histories, the telemetry's transposed copy) and frees them when its record goes. glibc serves
blocks that large with mmap and hands them back to the kernel on free, so every flight of a
campaign faulted its arrays in again, page by page: 550-1,000 minor page faults and 1.5-3.5 ms
of system time a flight (of ~28 ms), more in a Dask worker, whose tasks run in a thread with
its own malloc arena. With the thresholds below, blocks up to 64 MB come from the heap and
the heap keeps up to 256 MB of free memory at its top, so the second flight on reuses the
first one's pages: 0-20 faults and ~0.1 ms of system time a flight.

The price: a process keeps its high-water mark of freed memory (for a batch flight, a few
MB) instead of returning it. Arithmetic is untouched: flights are bit-identical either way.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import functools

M_TRIM_THRESHOLD = -1           # glibc <malloc.h>
M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD_BYTES = 64 << 20
TRIM_THRESHOLD_BYTES = 256 << 20


@functools.cache
def keep_freed_memory() -> bool:
    """Set the thresholds once per process; True where glibc took them."""
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError, TypeError):      # not glibc (macOS, musl without it)
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
                and mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))
