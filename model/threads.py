"""Forwards from several worker threads sharing the machine's cores.

On two cores the network's forward gains far less than twice from its second thread (the
EdgeConv blocks are bound by memory, not arithmetic; ``reports/performance.md`` times both), so
two requests whose forwards run side by side on one thread each finish sooner than the same two
run one after the other on two threads.
A lone request should still get every core. ``SharedCores`` wraps the network: each forward
sets its own thread's intra-op thread count to the cores divided by the forwards running at
that moment (at least one), so a lone forward uses them all and two at once use one each.
PyTorch's intra-op setting is per calling thread (OpenMP's and MKL's thread-local counts), so
one worker's choice does not change another's forward in flight. ``bench/performance.py``
measures the throughput this gives against one inference at a time.
"""

from __future__ import annotations

import threading

import torch

from model.inference import Network


class SharedCores:
    def __init__(self, network: Network, cores: int) -> None:
        if cores < 1:
            raise ValueError(f"cores must be at least 1, got {cores}")
        self.network = network
        self.cores = cores
        self.running = 0
        self._lock = threading.Lock()

    def __call__(self, points: torch.Tensor, class_ids: torch.Tensor, neighbours: torch.Tensor) -> torch.Tensor:
        with self._lock:
            self.running += 1
            threads = max(1, self.cores // self.running)
        try:
            torch.set_num_threads(threads)
            return self.network(points, class_ids, neighbours)
        finally:
            with self._lock:
                self.running -= 1
