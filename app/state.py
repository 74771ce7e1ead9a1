"""What the routes share: settings, metrics, the loaded model and the inference gate."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import anyio

from app.metrics import Metrics
from app.settings import Settings
from model.inference import Segmenter


@dataclass
class ServiceState:
    settings: Settings
    metrics: Metrics = field(default_factory=Metrics)
    segmenter: Segmenter | None = None
    ready: bool = False
    waiting: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)
    limiter: anyio.CapacityLimiter | None = None
