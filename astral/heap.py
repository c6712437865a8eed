"""Large numpy temporaries from the heap, not fresh pages: glibc's malloc thresholds, once per process.

glibc serves an allocation above M_MMAP_THRESHOLD (128 KiB unless it adapted) with a fresh
mmap, whose pages the kernel then faults in one by one, and gives memory above M_TRIM_THRESHOLD
back at every free. semi's lookups work on stacks of table rows x points (up to ~200 x 4096
doubles, 6 MiB) made and freed dozens of times per arc, so by default most of their cost was
page faults. Measured on this machine (2026-12-22, one process, best of 5): the z-power stacks
of one 4096-point block, 5.2 ms by default against 0.8 ms with the thresholds below; a 20000-
point semi3 arc, 506 ms against 367 ms (the row-by-row code before the stacks: 421-426 ms
either way). The cost: up to M_TRIM_THRESHOLD of freed memory stays with the process.

Nothing here changes a number: where mallopt is missing (not glibc) it does nothing.
"""
import ctypes
import ctypes.util
import functools

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3          # glibc malloc.h
MMAP_THRESHOLD = 64 << 20
TRIM_THRESHOLD = 256 << 20


@functools.lru_cache(maxsize=1)
def keep_large_blocks():
    """Set the process's malloc thresholds (above) once; True where glibc took them."""
    try:
        mallopt = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
