"""The Open Inference Protocol v2 (KServe, Triton, Seldon): the same segmentation as ``/segment``
for clients and platforms that speak the protocol's JSON tensors.

Inputs: ``points`` FP32 [N, 3] (row-major, flat or nested), ``class_id`` INT32 [1] (or BYTES
[1] holding the class name), optional ``labels`` INT32 / UINT8 / INT64 [N]. Request
``parameters``: ``orientation`` ("up" or "any") and ``views`` (1..6). Outputs: ``labels`` INT32
[N] and ``graspable_probability`` FP32 [N], and, when labels were sent, ``iou`` FP32 [3]
(graspable, non-graspable, mean) in the response parameters. Errors are the protocol's
``{"error": "<message>"}``. The same limits (points, upload bytes, queue) and metrics apply.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
from fastapi import APIRouter, Depends, Request
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, Field, ValidationError

from app.routes import require_key, run_gated, state_of
from model.classes import UnknownClassError, resolve_class
from model.geometry.views import MAX_VIEWS
from model.io.errors import PointCloudError
from model.pipeline import segment_cloud

router = APIRouter(prefix="/v2", tags=["open inference protocol v2"])
MODEL = "graspseg"
POINT_TYPES = {"FP32": np.float32, "FP64": np.float64, "FP16": np.float16}
LABEL_TYPES = {"INT32", "INT64", "INT16", "INT8", "UINT8", "UINT16", "UINT32", "UINT64", "BOOL"}


class MetadataTensor(BaseModel):
    name: str
    datatype: str
    shape: list[int]


class ServerMetadata(BaseModel):
    name: str
    version: str
    extensions: list[str]


class ModelMetadata(BaseModel):
    name: str
    versions: list[str]
    platform: str
    inputs: list[MetadataTensor]
    outputs: list[MetadataTensor]
    parameters: dict[str, Any] = Field(default_factory=dict)


class RequestInput(BaseModel):
    name: str
    shape: list[int]
    datatype: str
    parameters: dict[str, Any] | None = None
    data: list[Any]


class InferenceRequest(BaseModel):
    id: str | None = None
    parameters: dict[str, Any] | None = None
    inputs: list[RequestInput]
    outputs: list[dict[str, Any]] | None = None


class ResponseOutput(BaseModel):
    name: str
    shape: list[int]
    datatype: str
    data: list[Any]


class InferenceResponse(BaseModel):
    model_name: str
    model_version: str | None = None
    id: str | None = None
    parameters: dict[str, Any] | None = None
    outputs: list[ResponseOutput]


class ErrorBody(BaseModel):
    error: str


class OipError(Exception):
    """An error in the protocol's form: ``{"error": message}`` with an HTTP status."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status, self.message = status, message


def error_response(exc: OipError) -> JSONResponse:
    return JSONResponse({"error": exc.message}, status_code=exc.status)


ERRORS = {code: {"model": ErrorBody} for code in (400, 401, 404, 413, 503)}


def _model(request: Request, name: str):
    state = state_of(request)
    if name != MODEL:
        raise OipError(404, f"model '{name}' is not served here; the one model is '{MODEL}'")
    if not state.ready or state.segmenter is None:
        raise OipError(503, "the model is still loading; retry shortly")
    return state


@router.get("/health/live", responses=ERRORS)
def live() -> dict:
    """The process answers (the protocol's server-live)."""
    return {"live": True}


@router.get("/health/ready", responses=ERRORS)
def ready(request: Request) -> JSONResponse:
    """The model is loaded and verified (the protocol's server-ready): 200, else 503."""
    state = state_of(request)
    return JSONResponse({"ready": bool(state.ready)}, status_code=200 if state.ready else 503)


@router.get("", response_model=ServerMetadata)
def server_metadata(request: Request) -> ServerMetadata:
    return ServerMetadata(name="graspseg", version=request.app.version, extensions=[])


@router.get("/models/{name}/ready", responses=ERRORS)
def model_ready(request: Request, name: str) -> JSONResponse:
    try:
        _model(request, name)
    except OipError as exc:
        return error_response(exc) if exc.status == 404 else JSONResponse({"name": name, "ready": False}, status_code=503)
    return JSONResponse({"name": name, "ready": True})


@router.get("/models/{name}", response_model=ModelMetadata, responses=ERRORS, dependencies=[Depends(require_key)])
def model_metadata(request: Request, name: str):
    try:
        state = _model(request, name)
    except OipError as exc:
        return error_response(exc)
    card = state.segmenter.card
    return ModelMetadata(
        name=MODEL,
        versions=[card.version],
        platform="pytorch_torchscript",
        inputs=[
            MetadataTensor(name="points", datatype="FP32", shape=[-1, 3]),
            MetadataTensor(name="class_id", datatype="INT32", shape=[1]),
            MetadataTensor(name="labels", datatype="INT32", shape=[-1]),
        ],
        outputs=[
            MetadataTensor(name="labels", datatype="INT32", shape=[-1]),
            MetadataTensor(name="graspable_probability", datatype="FP32", shape=[-1]),
        ],
        parameters={"sha256": card.sha256, "orientation": ["up", "any"], "views": [1, MAX_VIEWS]},
    )


def _tensor(inp: RequestInput, dtype: type, width: int | None, max_points: int) -> np.ndarray:
    """A request tensor as an array of its declared shape, checked before it is built."""
    count = int(np.prod(inp.shape)) if inp.shape else 0
    wrong = len(inp.shape) != 1 if width is None else (len(inp.shape) != 2 or inp.shape[1] != width)
    if any(d < 0 for d in inp.shape) or wrong:
        want = f"[N, {width}]" if width is not None else "[N]"
        raise OipError(400, f"input '{inp.name}' must have shape {want}, got {inp.shape}")
    if (count // (width or 1)) > max_points:
        raise OipError(413, f"input '{inp.name}' holds {count // (width or 1)} points; the limit is {max_points}")
    try:
        array = np.asarray(inp.data, dtype=np.float64).reshape(-1)
    except (ValueError, TypeError):
        raise OipError(400, f"input '{inp.name}' data must be numbers") from None
    if array.size != count:
        raise OipError(400, f"input '{inp.name}' declares shape {inp.shape} ({count} values) but holds {array.size}")
    return array.astype(dtype).reshape(inp.shape)


def _class(inp: RequestInput) -> int:
    if inp.shape != [1] or len(inp.data) != 1:
        raise OipError(400, f"input 'class_id' must have shape [1], got {inp.shape}")
    try:
        return resolve_class(inp.data[0] if inp.datatype == "BYTES" else int(inp.data[0])).id
    except (UnknownClassError, ValueError, TypeError) as exc:
        raise OipError(400, str(exc)) from None


@router.post(
    "/models/{name}/infer",
    response_model=InferenceResponse,
    responses=ERRORS,
    dependencies=[Depends(require_key)],
    openapi_extra={"requestBody": {"content": {"application/json": {"schema": InferenceRequest.model_json_schema()}}, "required": True}},
)
async def infer(request: Request, name: str):
    """Segment the ``points`` tensor as ``/segment`` segments an upload."""
    try:
        state = _model(request, name)
        try:
            body = InferenceRequest.model_validate(json.loads(await request.body()))
        except (json.JSONDecodeError, UnicodeDecodeError):
            raise OipError(400, "the request body is not JSON") from None
        except ValidationError as exc:
            first = exc.errors()[0]
            raise OipError(400, f"invalid inference request: {'.'.join(map(str, first['loc']))}: {first['msg']}") from None
        inputs = {i.name: i for i in body.inputs}
        unknown = set(inputs) - {"points", "class_id", "labels"}
        if unknown or "points" not in inputs or "class_id" not in inputs:
            raise OipError(400, f"inputs must be 'points' [N, 3] and 'class_id' [1], optionally 'labels' [N]; got {sorted(inputs)}")
        settings = state.settings
        if inputs["points"].datatype not in POINT_TYPES:
            raise OipError(400, f"input 'points' must be FP32 (or FP64, FP16), got {inputs['points'].datatype}")
        points = _tensor(inputs["points"], np.float64, 3, settings.max_points)
        if not np.isfinite(points).all() or not np.isfinite(points.astype(np.float32)).all():
            raise OipError(400, "input 'points' holds NaN, Inf or values beyond 32-bit floats: remove or rescale them")
        class_id = _class(inputs["class_id"])
        truth = None
        if "labels" in inputs:
            if inputs["labels"].datatype not in LABEL_TYPES:
                raise OipError(400, f"input 'labels' must be an integer tensor, got {inputs['labels'].datatype}")
            truth = _tensor(inputs["labels"], np.float64, None, settings.max_points)
            if not np.all(truth == np.round(truth)):
                raise OipError(400, "input 'labels' must hold whole numbers (0/1 or part ids)")
            truth = truth.astype(np.int64)
        params = body.parameters or {}
        orientation = params.get("orientation", "up")
        views = params.get("views", settings.views)
        if orientation not in ("up", "any"):
            raise OipError(400, f"parameter 'orientation' must be 'up' or 'any', got {orientation!r}")
        if not isinstance(views, int) or isinstance(views, bool) or not 1 <= views <= MAX_VIEWS:
            raise OipError(400, f"parameter 'views' must be an integer 1..{MAX_VIEWS}, got {views!r}")
        cls = resolve_class(class_id)
        cloud = points.astype(np.float32)
        try:
            result = await run_gated(
                state, lambda: segment_cloud(state.segmenter, cls, cloud, truth, settings.min_points, orientation, views)
            )
        except PointCloudError as exc:
            raise OipError(400, exc.message) from None
    except OipError as exc:
        return error_response(exc)
    seg = result.segmentation
    n = len(seg.labels)
    parameters: dict[str, Any] = {"class_name": cls.name, "up": [round(v, 4) for v in seg.up], "sha256": state.segmenter.card.sha256}
    if result.iou is not None:
        parameters["iou"] = [result.iou.graspable, result.iou.non_graspable, result.iou.mean]
    if result.warnings:
        parameters["warnings"] = list(result.warnings)
    outputs = [
        ResponseOutput(name="labels", shape=[n], datatype="INT32", data=seg.labels.astype(int).tolist()),
        ResponseOutput(
            name="graspable_probability", shape=[n], datatype="FP32", data=np.round(seg.probability.astype(np.float64), 4).tolist()
        ),
    ]
    wanted = {o.get("name") for o in body.outputs or []}
    if wanted:
        outputs = [o for o in outputs if o.name in wanted]
    response = InferenceResponse(
        model_name=MODEL, model_version=state.segmenter.card.version, id=body.id, parameters=parameters, outputs=outputs
    )
    return Response(response.model_dump_json(), media_type="application/json")
