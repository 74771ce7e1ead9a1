"""Three replicas behind nginx, one drained and one killed under load (the full run is
`python bench/replicas.py`); skipped only where Debian's nginx is not installed."""

import importlib.util
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("replicas", ROOT / "bench" / "replicas.py")
replicas = importlib.util.module_from_spec(spec)
spec.loader.exec_module(replicas)

pytestmark = [
    pytest.mark.slow,  # real server processes
    pytest.mark.skipif(shutil.which("nginx") is None and not Path("/usr/sbin/nginx").exists(), reason="apt-get install nginx-light"),
]


def test_a_drain_and_a_kill_behind_nginx_lose_no_request(random_weights):
    report = replicas.run(random_weights, seconds=18, concurrency=4, throughput_seconds=0)
    windows = report["windows"]
    assert all(w["requests"] > 0 for w in windows.values()), report
    # the drained replica finished what it held and exited cleanly; nginx sent new requests elsewhere
    assert report["drained_replica_exit"] == 0
    assert windows["before"]["failed"] == 0 and windows["after_drain"]["failed"] == 0, report["failures"]
    # the killed replica dropped requests mid-answer: nginx logged them and resent each one
    assert report["killed_replica_exit"] == -9
    errors = report["nginx_upstream_errors"]
    assert errors["closed_early"] + errors["reset"] + errors["refused"] >= 1, errors
    assert windows["after_kill"]["failed"] == 0, report["failures"]
