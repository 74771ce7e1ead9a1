"""Micro-batching: concurrent requests' forwards joined into one network call.

Worker threads call the batcher like the network (one cloud each) and block on a future;
one thread takes the first waiting cloud, gathers whatever else arrives within
``max_wait_ms`` (up to ``max_batch``), runs one forward and hands each caller its rows.
With ``max_wait_ms`` 0 it only joins clouds that queued while the previous forward ran, so a
lone request never waits. Whether it pays is measured by bench/performance.py: off by default.
"""

from __future__ import annotations

import queue
import threading
import time
from concurrent.futures import Future

import torch

from model.inference import Network


class MicroBatcher:
    def __init__(self, network: Network, max_batch: int, max_wait_ms: float = 0.0) -> None:
        if max_batch < 1:
            raise ValueError(f"max_batch must be at least 1, got {max_batch}")
        self.network = network
        self.max_batch = max_batch
        self.max_wait_s = max(0.0, max_wait_ms) / 1000.0
        self.batches_run = 0
        self.clouds_run = 0
        self._queue: queue.Queue = queue.Queue()
        self._thread = threading.Thread(target=self._run, name="graspseg-batcher", daemon=True)
        self._thread.start()

    def __call__(self, points: torch.Tensor, class_ids: torch.Tensor, neighbours: torch.Tensor) -> torch.Tensor:
        """(B, 3, N), (B,), (B, N, k) -> (B, 12, N): one request's clouds (one a pass from the
        segmenter, ``model.inference.FRAMES_PER_PASS``), answered from a shared batch."""
        done: Future = Future()
        self._queue.put((points, class_ids, neighbours, done))
        return done.result()

    def _gather(self, first) -> list:
        batch = [first]
        deadline = time.monotonic() + self.max_wait_s
        while len(batch) < self.max_batch:
            try:
                remaining = deadline - time.monotonic()
                item = self._queue.get(timeout=remaining) if remaining > 0 else self._queue.get_nowait()
            except queue.Empty:
                break
            if item is None:
                self._queue.put(None)
                break
            batch.append(item)
        return batch

    def _run(self) -> None:
        while True:
            first = self._queue.get()
            if first is None:
                return
            batch = self._gather(first)
            try:
                with torch.inference_mode():
                    out = self.network(torch.cat([b[0] for b in batch]), torch.cat([b[1] for b in batch]), torch.cat([b[2] for b in batch]))
                self.batches_run += 1
                start = 0
                for b in batch:
                    size = b[0].shape[0]
                    b[3].set_result(out[start : start + size])
                    start += size
                self.clouds_run += start
            except Exception as exc:  # every caller gets the failure, the thread lives on
                for b in batch:
                    b[3].set_exception(exc)

    def close(self) -> None:
        self._queue.put(None)
        self._thread.join(timeout=5)
