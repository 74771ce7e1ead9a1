"""glibc malloc settings, the one place the project calls ``mallopt``.

Why freed tensor memory is kept in the process instead of handed back to the kernel: glibc
serves any allocation over its mmap threshold (at most 32 MB) with a fresh ``mmap`` and returns
it with ``munmap`` when freed. The network's edge tensors are larger than that (a batch
of 8 clouds of 2,048 points with 20 neighbours and 64 channels is 84 MB), so every training step
mapped, zero-filled and unmapped gigabytes: about 300,000 page faults a second, half the CPU time
spent in the kernel, and one step at batch 8 took 9.7 s on two cores where it takes 3.2 s with the
memory kept (``bench/allocator.py`` measures both). Raising the mmap and trim thresholds makes
glibc reuse its heap; the cost is that the process keeps its peak footprint rather than
shrinking after a large batch.

Why the service does not: a long-running server with clouds of mixed sizes (2,048 to 50,000
points) fragments a heap that never shrinks, and its RSS kept climbing; with glibc's own dynamic
thresholds it stays flat and one request at batch 1 costs little in page faults
(``python bench/soak.py --mixed`` compares ``--env GRASPSEG_KEEP_FREED_MEMORY=1`` and ``=0``).

So the batch entry points (training, evaluation, the report) call ``keep_freed_memory(True)`` and
the service ``keep_freed_memory(False)``, each at start, before any tensor is made.
``GRASPSEG_KEEP_FREED_MEMORY=1`` or ``0`` overrides either default; it does nothing off glibc or
when the user has set ``MALLOC_MMAP_THRESHOLD_`` (their setting wins).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import os

# mallopt parameters from glibc's malloc.h
M_TRIM_THRESHOLD = -1
M_TOP_PAD = -2
M_MMAP_THRESHOLD = -3
M_ARENA_MAX = -8

# mallopt takes a C int, so 2**31 - 1 is the largest threshold it can be given
MMAP_THRESHOLD = 2**31 - 1  # tensors up to 2 GB come from the heap (none this project makes is larger)
TRIM_THRESHOLD = 2**31 - 1  # give back the heap's free top only past 2 GB
TOP_PAD = 2**30  # grow the heap a gigabyte at a time, not a page at a time


@functools.cache
def _libc_mallopt() -> ctypes._CFuncPtr | None:
    """glibc's ``mallopt``, looked up once (``find_library`` runs ``ldconfig``), None off glibc."""
    name = ctypes.util.find_library("c")
    if name is None:
        return None
    try:
        mallopt = ctypes.CDLL(name).mallopt
    except (OSError, AttributeError):
        return None
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return mallopt


def _mallopt(settings: tuple[tuple[int, int], ...]) -> bool:
    """Apply (parameter, value) pairs; True when glibc took every one, False off glibc."""
    mallopt = _libc_mallopt()
    if mallopt is None:
        return False
    return all([mallopt(param, value) == 1 for param, value in settings])


def keep_freed_memory(default: bool) -> bool:
    """Set glibc's thresholds so freed memory is reused, when ``default`` or the environment
    (``GRASPSEG_KEEP_FREED_MEMORY``) asks for it; True when they were set."""
    wanted = {"0": False, "1": True}.get(os.environ.get("GRASPSEG_KEEP_FREED_MEMORY", ""), default)
    if not wanted or "MALLOC_MMAP_THRESHOLD_" in os.environ:
        return False
    return _mallopt(((M_MMAP_THRESHOLD, MMAP_THRESHOLD), (M_TRIM_THRESHOLD, TRIM_THRESHOLD), (M_TOP_PAD, TOP_PAD)))


def limit_malloc_arenas(arenas: int) -> bool:
    """Cap glibc's malloc arenas before any worker thread starts (the service does, at start).

    Each request runs in a worker thread, and glibc gives threads arenas of their own that it
    rarely returns to the system, so a soak's RSS keeps climbing with more arenas
    (``python bench/soak.py`` with ``--env GRASPSEG_MALLOC_ARENAS=0`` against the default).
    ``arenas`` <= 0 keeps glibc's default.
    Returns False where there is no glibc.
    """
    return arenas > 0 and _mallopt(((M_ARENA_MAX, arenas),))
