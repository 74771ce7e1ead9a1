"""The routes: thin wrappers that validate the request, call ``model``, and shape the answer."""

from __future__ import annotations

import hmac
from pathlib import Path
from typing import Annotated, Literal

import anyio
from fastapi import APIRouter, Depends, File, Form, Query, Request, UploadFile
from fastapi.responses import FileResponse, PlainTextResponse, Response
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from app.errors import ApiError
from app.schemas import ClassInfo, ErrorResponse, SegmentResponse, Status, segment_response
from app.state import ServiceState
from model.classes import CLASSES, UnknownClassError, resolve_class
from model.geometry.views import MAX_VIEWS
from model.io.errors import PointCloudError
from model.io.pointcloud import write_ply
from model.pipeline import RequestResult, segment_upload

router = APIRouter()
STATIC = Path(__file__).resolve().parent / "static"
# The viewer loads only what the service serves: no CDN, no inline script, nothing leaves the host.
VIEWER_CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; connect-src 'self'; "
    "object-src 'none'; base-uri 'none'; frame-ancestors 'none'"
)

ERRORS = {
    400: {"model": ErrorResponse, "description": "unreadable file (truncated, lying header, bad values)"},
    401: {"model": ErrorResponse, "description": "missing or wrong API key (only when one is configured)"},
    413: {"model": ErrorResponse, "description": "upload or point count over the limit"},
    415: {
        "model": ErrorResponse,
        "description": "not a point cloud (PLY, PCD, NPY, NPZ, text) or mesh (PLY with faces, OBJ, STL, OFF, GLB)",
    },
    422: {"model": ErrorResponse, "description": "wrong parameters: unknown class, label count, too few points, NaN/Inf"},
    503: {"model": ErrorResponse, "description": "model not ready, or the inference queue is full (see Retry-After)"},
}


def state_of(request: Request) -> ServiceState:
    return request.app.state.service


def require_key(request: Request) -> None:
    """Bearer token or X-API-Key, compared in constant time; open when no key is configured."""
    key = state_of(request).settings.api_key
    if not key:
        return
    supplied = request.headers.get("x-api-key", "")
    auth = request.headers.get("authorization", "")
    if auth.lower().startswith("bearer "):
        supplied = auth[7:].strip()
    if not hmac.compare_digest(supplied.encode(), key.encode()):
        raise ApiError(401, "unauthorized", "send the API key as 'Authorization: Bearer <key>' or 'X-API-Key: <key>'")


def ready_state(request: Request) -> ServiceState:
    state = state_of(request)
    if not state.ready or state.segmenter is None:
        raise ApiError(503, "not_ready", "the model is still loading; retry shortly", {"Retry-After": "1"})
    return state


@router.get("/healthz", response_model=Status, tags=["probes"])
def healthz() -> Status:
    """Liveness: 200 while the process runs."""
    return Status(status="ok")


@router.get("/readyz", response_model=Status, responses={503: ERRORS[503]}, tags=["probes"])
def readyz(request: Request) -> Status:
    """Readiness: 200 once the model is loaded, verified and warmed up."""
    ready_state(request)
    return Status(status="ready")


@router.get("/", include_in_schema=False)
@router.get("/viewer", include_in_schema=False)
def viewer() -> FileResponse:
    """The viewer page for people (app/static/viewer.html); it calls /segment like any client."""
    return FileResponse(STATIC / "viewer.html", media_type="text/html", headers={"Content-Security-Policy": VIEWER_CSP})


@router.get("/classes", response_model=list[ClassInfo], tags=["model"])
def classes() -> list[ClassInfo]:
    """The six classes, their ids and what is graspable on each."""
    return [
        ClassInfo(id=c.id, name=c.name, graspable=c.graspable_part, non_graspable=c.non_graspable_part, part_ids=[2 * c.id, 2 * c.id + 1])
        for c in CLASSES
    ]


@router.get("/model", dependencies=[Depends(require_key)], responses={401: ERRORS[401], 503: ERRORS[503]}, tags=["model"])
def model_card(request: Request) -> dict:
    """The weights card: classes, version, training, metrics, sha256."""
    return ready_state(request).segmenter.card.as_dict()


@router.get("/metrics", response_class=PlainTextResponse, tags=["probes"])
def metrics(request: Request) -> Response:
    """Prometheus text format."""
    return Response(generate_latest(state_of(request).metrics.registry), media_type=CONTENT_TYPE_LATEST)


async def run_gated(state: ServiceState, fn):
    """Run ``fn`` in a worker thread under the concurrency limit, or refuse when the queue is full."""
    with state.lock:
        if state.waiting >= state.settings.max_queue:
            raise ApiError(
                503,
                "overloaded",
                "too many requests are waiting for the model; retry after the delay",
                {"Retry-After": str(state.settings.retry_after_s)},
            )
        state.waiting += 1
    state.metrics.queued.inc()
    try:
        return await anyio.to_thread.run_sync(fn, limiter=state.limiter)
    finally:
        with state.lock:
            state.waiting -= 1
        state.metrics.queued.dec()


@router.post(
    "/segment",
    response_model=SegmentResponse,
    dependencies=[Depends(require_key)],
    responses={**ERRORS, 200: {"content": {"application/octet-stream": {}}, "description": "JSON labels, or a PLY with ?format=ply"}},
    tags=["segmentation"],
)
async def segment(
    request: Request,
    file: Annotated[UploadFile, File(description="point cloud (PLY, PCD, NPY, NPZ or text) or mesh (PLY with faces, OBJ, STL, OFF, GLB)")],
    class_id: Annotated[str, Form(description="class id 0..5 or name, e.g. 'mug'")],
    labels: Annotated[UploadFile | None, File(description="optional ground truth: NPY or text, one 0/1 per point")] = None,
    format: Annotated[
        Literal["json", "ply"], Query(description="'ply' returns a coloured binary PLY (with the mesh's faces for a mesh upload)")
    ] = "json",
    include_points: Annotated[
        bool, Query(description="JSON only: also return the received points, so a client (the viewer at /) can draw them")
    ] = False,
    orientation: Annotated[
        Literal["up", "any"],
        Form(
            description="'up' (default): the cloud is z-up, as from a levelled camera or a robot's base frame; "
            "'any': the pose is unknown and the service finds the up axis first (about 6x the model time)"
        ),
    ] = "up",
    views: Annotated[
        int | None,
        Form(
            ge=1,
            le=MAX_VIEWS,
            description=f"test-time views averaged, 1 to {MAX_VIEWS}: the cloud mirrored and turned a little in the network's frame, "
            "one more forward pass each, for steadier labels (default: the service's GRASPSEG_VIEWS, 1 unless set)",
        ),
    ] = None,
):
    """Label every received point graspable (1) or not (0)."""
    state = ready_state(request)
    try:
        cls = resolve_class(class_id)
    except UnknownClassError as exc:
        raise ApiError(422, "invalid_class", str(exc)) from None
    data = await file.read()
    labels_data = await labels.read() if labels is not None else None
    settings = state.settings

    def work() -> RequestResult:
        return segment_upload(
            state.segmenter,
            cls,
            data,
            file.filename,
            labels_data,
            labels.filename if labels else None,
            min_points=settings.min_points,
            max_points=settings.max_points,
            orientation=orientation,
            views=views or settings.views,
        )

    start = anyio.current_time()
    try:
        result = await run_gated(state, work)
    except PointCloudError as exc:
        raise ApiError.from_reader(exc, "labels" if exc.kind == "invalid_labels" else "file") from None
    total = 1000 * (anyio.current_time() - start)
    seg = result.segmentation
    for stage in ("parse", "mesh", "model", "carry_back"):
        state.metrics.stages.labels(stage).observe(result.timings_ms[stage] / 1000)
    if seg.fallback_reason:
        state.metrics.fallbacks.inc()
    if format == "ply":
        return Response(
            write_ply(result.points, seg.labels, regions=result.region_of, faces=result.faces),
            media_type="application/octet-stream",
            headers={"Content-Disposition": 'attachment; filename="segmented.ply"'},
        )
    # Serialised here rather than by FastAPI, which would dump the model to a dict and validate
    # every label again against the response schema it was just built from.
    answer = segment_response(result, cls, state.segmenter.card, total, include_points)
    # fields a request did not ask for stay out, so a point-cloud answer is what it always was
    omit = {name for name, wanted in (("points", include_points), ("face_labels", answer.face_labels is not None)) if not wanted}
    body = answer.model_dump_json(exclude=omit or None)
    return Response(body, media_type="application/json")
