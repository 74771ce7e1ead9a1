"""Every setting of the service, from ``GRASPSEG_*`` environment variables (see the README)."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from model.geometry.resample import MAX_FILLS
from model.geometry.views import MAX_VIEWS
from model.weights import DEFAULT_WEIGHTS


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="GRASPSEG_", extra="ignore")

    host: str = Field("127.0.0.1", description="address to bind")
    port: int = Field(8000, description="port to serve on")
    weights: Path = Field(DEFAULT_WEIGHTS, description="TorchScript weights; the JSON card must sit beside them")
    max_upload_bytes: int = Field(64 * 1024 * 1024, description="largest request body, enforced while it streams in")
    max_points: int = Field(500_000, description="most points one upload may hold")
    min_points: int = Field(64, description="fewest points one upload may hold")
    torch_threads: int = Field(2, description="cores the network's forwards share (a lone forward uses them all)")
    views: int = Field(
        1, ge=1, le=MAX_VIEWS, description="test-time views averaged when a request does not ask (1 = none; each adds one forward pass)"
    )
    max_fills: int = Field(
        MAX_FILLS,
        ge=1,
        le=MAX_FILLS,
        description="most fills of an upload smaller than the network's count averaged, where the weights card gives more "
        "(1 = one forward pass a request, the fastest)",
    )
    max_concurrency: int = Field(
        2, description="inferences run at the same time: with 2, one request's mesh stage and forward overlap another's (1: one at a time)"
    )
    max_queue: int = Field(16, description="requests waiting for inference before new ones get 503")
    retry_after_s: int = Field(1, description="Retry-After sent with 503 when the queue is full")
    batch_max: int = Field(1, description="micro-batching: most clouds joined into one forward (1 = off; needs max_concurrency > 1)")
    batch_wait_ms: float = Field(0.0, description="micro-batching: ms the first cloud waits for others (0 = join only those queued)")
    malloc_arenas: int = Field(2, description="glibc malloc arenas (0 = glibc's default); keeps memory flat under load")
    api_key: str | None = Field(None, description="when set, /segment and /model require it")
