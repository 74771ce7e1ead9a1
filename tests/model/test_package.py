import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

PROBE = """
import builtins, json, os
first = []
real = builtins.__import__
def spy(name, *args, **kwargs):
    root = name.split(".")[0]
    if root in ("torch", "model") and root not in first:
        first.append(root)
    return real(name, *args, **kwargs)
builtins.__import__ = spy
import {module}
print(json.dumps({{"first": first, "policy": os.environ.get("OMP_WAIT_POLICY")}}))
"""


@pytest.mark.parametrize("module", ["app.main", "app.__main__", "model.inference", "model.evaluation.evaluate"])
def test_openmp_waits_passively_because_the_package_loads_before_torch(module):
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    probe = [sys.executable, "-c", PROBE.format(module=module)]
    done = subprocess.run(probe, cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    assert seen["first"][0] == "model" and seen["policy"] == "PASSIVE"


def test_a_policy_the_user_set_wins():
    env = {**os.environ, "OMP_WAIT_POLICY": "ACTIVE"}
    code = "import os, model; print(os.environ['OMP_WAIT_POLICY'])"
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "ACTIVE"
