"""Prometheus metrics, one registry per app so tests and workers never share counters."""

from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram

STAGE_BUCKETS = (0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0)


class Metrics:
    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter("graspseg_requests_total", "HTTP requests by route and status", ["route", "status"], registry=self.registry)
        self.latency = Histogram(
            "graspseg_request_seconds", "request latency by route", ["route"], buckets=STAGE_BUCKETS, registry=self.registry
        )
        self.stages = Histogram(
            "graspseg_stage_seconds", "segmentation latency per stage", ["stage"], buckets=STAGE_BUCKETS, registry=self.registry
        )
        self.errors = Counter("graspseg_errors_total", "error responses by code", ["kind"], registry=self.registry)
        self.in_flight = Gauge("graspseg_in_flight_requests", "HTTP requests being handled", registry=self.registry)
        self.queued = Gauge("graspseg_inference_queue", "requests holding or waiting for an inference slot", registry=self.registry)
        self.fallbacks = Counter("graspseg_mesh_fallbacks_total", "clouds that could not be meshed and used k-NN", registry=self.registry)
