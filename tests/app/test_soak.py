"""A shortened, bounded soak against the real server (the full run is `python bench/soak.py`)."""

import pytest

from tests.conftest import soak

pytestmark = pytest.mark.slow  # real server processes


def test_short_soak_is_clean_deterministic_and_flat(random_weights):
    port = soak.free_port()
    proc = soak.start_server(random_weights, port)
    try:
        report = soak.run_soak(f"http://127.0.0.1:{port}", seconds=12, concurrency=4, max_requests=400, server_pid=proc.pid)
    finally:
        proc.terminate()
        assert proc.wait(60) == 0
    assert report["requests"] > 8 and report["good"] > 0 and report["bad"] > 0
    assert report["server_errors"] == 0 and report["unexpected_status"] == 0, report["problems"]
    assert report["mismatched"] == 0
    # With malloc arenas capped and freed memory handed back (model/allocator.py, at server start) memory settles
    # after warm-up; bounds leave room for request buffers in flight. The long form is `bench/soak.py --mixed`.
    assert report["rss_samples"] >= 10
    assert report["rss_last_mb"] - report["rss_first_mb"] < 150, report
    assert report["rss_second_half_growth_mb"] < 100, report
