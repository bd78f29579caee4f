"""The C heap of a process that runs jobs: glibc's malloc set for large numerical temporaries.

glibc's malloc serves a request above its mmap threshold with a fresh ``mmap``, whose pages
the kernel zeroes one fault at a time when they are first touched, and gives it back with
``munmap`` when it is freed; freed memory at the top of the heap beyond the trim threshold
goes back to the system too, and is faulted in again at the next growth. By default the
mmap threshold is dynamic: it starts at 128 KiB and rises to the size of each mmapped block
that is freed (at most 32 MiB on 64-bit), the trim threshold at twice it. Two costs follow
for this package's jobs (docs/performance.md Sec. 8q):

* ``MALLOC_TRIM_THRESHOLD_`` in the environment turns the dynamic rule off (mallopt(3)) and
  the mmap threshold stays at 128 KiB. dask's nanny starts every worker so
  (``distributed.nanny.pre-spawn-environ``: 65536). Three mode jobs of the Aster 570
  envelope (arrays of 0.1-3 MiB) then take 445,000-468,000 minor page faults and 4.4-5.2 s
  against 44,000 and 2.8-3.5 s without the variable; the full envelope on two dask workers
  took twice the fork pool's CPU.
* A 200-mode branch (410 states) works on stacks of tens of MiB (the Floquet core's time
  parts, the Magnus steps): with the default rule its heap grows and is trimmed again and
  again, 18.4 s of system time in a 141.8 s branch; with the thresholds below 4.2 s of
  system time, and 116.1 s and 127.0 s in all in two runs.

:func:`set_heap_for_numerics` sets the mmap threshold to its largest value (32 MiB: larger
blocks are mapped whatever the setting) and the trim threshold to 1 GiB, once per process:
a job keeps up to 1 GiB of freed heap for its next temporaries instead of giving it back
at once. The CLI calls it at start (its fork pool inherits it) and every job that joblib or
dask runs calls it first. Systems without glibc are left alone. The numbers a job computes
do not depend on where its arrays live (the CSVs of the full envelope are byte-identical
with and without it, on the fork pool and on dask).
"""

from __future__ import annotations

import ctypes
import ctypes.util

#: mallopt(3) parameters (glibc malloc.h)
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
#: the largest mmap threshold glibc accepts on 64-bit (DEFAULT_MMAP_THRESHOLD_MAX)
MMAP_THRESHOLD = 32 * 2**20
#: freed heap a process keeps before giving it back
TRIM_THRESHOLD = 2**30

_set = False


def set_heap_for_numerics() -> bool:
    """Set glibc's mmap threshold to MMAP_THRESHOLD and its trim threshold to
    TRIM_THRESHOLD, once per process; True when they are so set (now or before), False
    without glibc's mallopt (nothing done)."""
    global _set
    if _set:
        return True
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    _set = bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)
                and mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
    return _set
