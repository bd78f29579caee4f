"""The C heap of a process that runs jobs: undo a fixed small trim threshold.

glibc's malloc serves a request above its mmap threshold with a fresh ``mmap``, whose pages
the kernel zeroes one fault at a time when they are first touched, and gives it back with
``munmap`` when it is freed. By default the threshold is dynamic: it starts at 128 KiB and
rises to the size of each mmapped block that is freed (up to 32 MiB on 64-bit, with the
trim threshold at twice it), so a loop over temporaries of a few MiB soon takes them from
the heap. Setting ``MALLOC_TRIM_THRESHOLD_`` in the environment turns that rule off
(mallopt(3)) and the threshold stays at 128 KiB. dask's nanny starts every worker so
(``distributed.nanny.pre-spawn-environ``: ``MALLOC_TRIM_THRESHOLD_=65536``, to give memory
back to the system sooner). A mode job of the Aster 570 envelope, whose arrays are 0.1-3
MiB, then takes about ten times the page faults and 1.3-1.7 times the time (three mode jobs
in one process: 445,000-468,000 minor faults and 4.4-5.2 s against 44,000 and 2.8-3.5 s
without the variable, 27,000 and 2.6-3.0 s with the thresholds below; docs/performance.md
Sec. 8q).

:func:`relax_fixed_trim_threshold` sets the thresholds the dynamic rule would reach (mmap
32 MiB, trim 64 MiB) in such a process, once; a job then keeps up to 64 MiB of freed heap
instead of returning it at once. Processes without the variable (the CLI, its fork pool,
loky workers) and systems without glibc are left alone. The numbers a job computes do not
depend on where its arrays live (the dask runs' CSVs are byte-identical to the fork
pool's).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

#: mallopt(3) parameters (glibc malloc.h)
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
#: the mmap threshold glibc's dynamic rule reaches at most on 64-bit
#: (DEFAULT_MMAP_THRESHOLD_MAX), and the trim threshold it keeps at twice it
MMAP_THRESHOLD = 32 * 2**20
TRIM_THRESHOLD = 2 * MMAP_THRESHOLD

_relaxed = False


def relax_fixed_trim_threshold() -> bool:
    """In a process started with ``MALLOC_TRIM_THRESHOLD_`` set, set glibc's mmap and trim
    thresholds to MMAP_THRESHOLD and TRIM_THRESHOLD (once per process); True when they are
    so set (now or before), False where nothing was done (no such variable, no glibc)."""
    global _relaxed
    if _relaxed:
        return True
    if "MALLOC_TRIM_THRESHOLD_" not in os.environ:
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    _relaxed = bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)
                    and mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
    return _relaxed
