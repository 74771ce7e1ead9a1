"""Request time without HTTP, shared by the benches that weigh accuracy against latency."""

from __future__ import annotations

import time
from collections.abc import Hashable, Mapping

import numpy as np

from model.data.dataset import Split
from model.inference import Segmenter


def segment_latency(segmenter: Segmenter, split: Split, settings: Mapping[Hashable, dict], repeats: int = 20) -> dict[Hashable, float]:
    """Median ms of ``Segmenter.segment`` (resampling, mesh and network: a request without
    HTTP) under each setting's keyword arguments. The settings are interleaved shape by shape,
    so a slow spell of this shared machine falls on every setting alike instead of on one."""
    for kwargs in settings.values():  # warm-up: first calls pay for TorchScript's optimisation
        segmenter.segment(split.points[0], int(split.class_ids[0]), **kwargs)
    times: dict[Hashable, list[float]] = {key: [] for key in settings}
    for i in range(repeats):
        points, class_id = split.points[i % len(split)], int(split.class_ids[i % len(split)])
        for key, kwargs in settings.items():
            started = time.perf_counter()
            segmenter.segment(points, class_id, **kwargs)
            times[key].append(1000 * (time.perf_counter() - started))
    return {key: float(np.median(v)) for key, v in times.items()}
