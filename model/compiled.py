"""Whether numba may keep compiled kernels on disk: one rule for every compiled module.

A read-only install (the container's root file system) cannot keep numba's cache next to the
code; the image points NUMBA_CACHE_DIR at a writable place, and without one the kernels are
compiled in memory at first use.
"""

from __future__ import annotations

import os
from pathlib import Path


def disk_cache(module_file: str) -> bool:
    """``cache=`` for ``numba.njit`` in the module at ``module_file``."""
    return os.access(Path(module_file).parent, os.W_OK) or bool(os.environ.get("NUMBA_CACHE_DIR"))
