"""The glibc settings in model/allocator.py, measured in fresh processes (they are process-wide)."""

import json
import os
import subprocess
import sys

import pytest

from model.allocator import limit_malloc_arenas

# allocates and frees a 96 MB tensor ten times to settle the heap, then counts the page faults of
# ten more
CHILD = r"""
import json, resource
import sys
import torch
from model.allocator import keep_freed_memory
kept = keep_freed_memory(sys.argv[1] == "batch")
for _ in range(10):
    torch.empty(24 << 20).fill_(1.0)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(10):
    torch.empty(24 << 20).fill_(1.0)
print(json.dumps({"kept": kept, "faults": resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before}))
"""

glibc = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the settings are glibc's")


def child(entry_point: str, keep: str | None = None) -> dict:
    """``entry_point``: "batch" (training, evaluation) or "service"; ``keep``: the environment's override."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("MALLOC_", "GRASPSEG_KEEP"))}
    if keep is not None:
        env["GRASPSEG_KEEP_FREED_MEMORY"] = keep
    out = subprocess.run([sys.executable, "-c", CHILD, entry_point], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


@glibc
def test_freed_tensor_memory_is_reused_instead_of_faulted_in_again():
    kept, default = child("batch"), child("service")
    assert kept["kept"] and not default["kept"]
    # glibc's default maps and unmaps the tensor each time: about 24,000 faults per 96 MB (245,770
    # for the ten, measured); kept, the settled heap serves them all (0 measured)
    assert default["faults"] > 100_000, default
    assert kept["faults"] < 5_000, kept


def test_no_arena_cap_is_asked_for_with_zero():
    assert limit_malloc_arenas(0) is False


@glibc
def test_the_environment_overrides_either_default():
    assert child("service", keep="1")["kept"] is True
    assert child("batch", keep="0")["kept"] is False
