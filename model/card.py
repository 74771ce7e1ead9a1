"""The weights card as a typed object: what the served recipe reads, checked once at load.

The card is written by ``graspseg-export`` beside the TorchScript file. The service and the
evaluation both build their ``Segmenter`` from this object, so every setting the card records
(neighbourhood, upsampling, pose prior and its weight, logit shift, smoothing) is the one used,
and a card that lacks one or spells it wrong is refused at start-up, not at the first request.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from model.geometry.end_segment import EndSegment
from model.geometry.neighbourhood import Graph, Method
from model.geometry.pose import BodyAxisRule, LieFlatRule, check_class_weights
from model.geometry.resample import Fills, Upsample
from model.threshold import LogitShift


class CardError(ValueError):
    """A weights card that cannot be served as written; the message names the field."""


class NeighbourhoodCard(BaseModel):
    model_config = ConfigDict(extra="allow")

    method: Method
    alpha: float = Field(2.0, gt=0)
    # how "mesh" builds its surface graph (model.geometry.neighbourhood); cards written before
    # the tangent-plane graph existed meant the 3-D Delaunay one
    graph: Graph = "delaunay"


class BodyAxisCard(BaseModel):
    """The classes whose up axis is found as their body's axis (``model.geometry.pose.body_axis``)."""

    model_config = ConfigDict(extra="allow")

    classes: list[str]
    max_ratio: float = Field(gt=0, le=1)
    neighbours: int = Field(ge=3)

    @field_validator("classes")
    @classmethod
    def _known_classes(cls, value: list[str]) -> list[str]:
        BodyAxisRule(frozenset(value))  # raises, naming the unknown classes
        return value


class LieFlatCard(BaseModel):
    """The classes laid flat when sent z-up standing on an edge (``model.geometry.pose.LieFlatRule``)."""

    model_config = ConfigDict(extra="allow")

    classes: list[str]
    min_tilt_deg: float = Field(ge=0, le=90)
    max_ratio: float = Field(gt=0, le=1)

    @field_validator("classes")
    @classmethod
    def _known_classes(cls, value: list[str]) -> list[str]:
        LieFlatRule(frozenset(value))  # raises, naming the unknown classes
        return value


class PoseCard(BaseModel):
    """The up-axis prior for ``orientation=any``, and the classes laid flat when sent z-up
    standing on an edge (``model.geometry.pose``)."""

    model_config = ConfigDict(extra="allow")

    up_rank_counts: dict[str, list[int]]
    graspable_share_range: dict[str, list[float]] | None = None
    likelihood_weight: float = Field(gt=0)
    # class name -> that class's own weight (0: the prior alone), where bench/pose.py chose one
    class_likelihood_weight: dict[str, float] | None = None
    body_axis: BodyAxisCard | None = None
    lie_flat: LieFlatCard | None = None
    # how far past graspable_share_range a candidate still counts as inside (model.geometry.pose)
    graspable_share_slack: float = Field(0.0, ge=0, lt=1)

    @field_validator("class_likelihood_weight")
    @classmethod
    def _known_classes(cls, value: dict[str, float] | None) -> dict[str, float] | None:
        check_class_weights(value or {})  # raises, naming the problem
        return value


class SmoothingCard(BaseModel):
    model_config = ConfigDict(extra="allow")

    k: int = Field(ge=1)
    blend: float = Field(ge=0, le=1)
    rounds: int = Field(ge=1)


class LogitShiftCard(BaseModel):
    """Class name -> offset added to the graspable logit before the smoothing (model.threshold)."""

    model_config = ConfigDict(extra="allow")

    offsets: dict[str, float]

    @field_validator("offsets")
    @classmethod
    def _known_classes(cls, value: dict[str, float]) -> dict[str, float]:
        LogitShift(value)  # raises, naming the unknown classes
        return value


class EndSegmentCard(BaseModel):
    """Class names whose graspable part is drawn as one end segment (model.geometry.end_segment)."""

    model_config = ConfigDict(extra="allow")

    classes: list[str]

    @field_validator("classes")
    @classmethod
    def _known_classes(cls, value: list[str]) -> list[str]:
        EndSegment(tuple(value))  # raises, naming the unknown classes
        return value


class ProfileStepCard(EndSegmentCard):
    """Class names whose graspable part's edge is moved to a step in the object's profile, and
    where the step is looked for (model.geometry.profile_step: the cap step, the width step)."""

    window: float = Field(gt=0)
    band: float = Field(gt=0)


class EndCheckCard(EndSegmentCard):
    """Class names whose graspable end is checked against the blunter end, the network's margin
    that keeps its own end, the share of the length each end covers and the ratio of their point
    counts that moves the part (model.geometry.end_check)."""

    margin: float = Field(ge=0, le=1)
    tail: float = Field(gt=0, lt=0.5)
    ratio: float = Field(ge=1)


class GuardStepCard(EndSegmentCard):
    """Class names whose graspable part is cut back to where a guard begins, the slice length
    and the factor a guard's spread must reach over its neighbours' (model.geometry.guard_step)."""

    slice: float = Field(gt=0)
    factor: float = Field(gt=1)


class FillsCard(BaseModel):
    """Class name -> fills of a smaller upload averaged (model.geometry.resample.Fills)."""

    model_config = ConfigDict(extra="allow")

    counts: dict[str, int]

    @field_validator("counts")
    @classmethod
    def _known_classes(cls, value: dict[str, int]) -> dict[str, int]:
        Fills(value)  # raises, naming the unknown class or the count out of range
        return value


class PostprocessCard(BaseModel):
    model_config = ConfigDict(extra="allow")

    smoothing: SmoothingCard | None = None
    logit_shift: LogitShiftCard | None = None
    end_segment: EndSegmentCard | None = None
    end_check: EndCheckCard | None = None
    width_step: ProfileStepCard | None = None
    guard_step: GuardStepCard | None = None
    cap_step: ProfileStepCard | None = None


class ModelCard(BaseModel):
    """The fields serving reads; everything else the card holds (training, metrics) is kept."""

    model_config = ConfigDict(extra="allow")

    name: str
    version: str
    sha256: str = Field(pattern=r"^[0-9a-f]{64}$")
    points: int = Field(ge=16)
    k: int = Field(ge=1)
    neighbourhood: NeighbourhoodCard
    # what fills a smaller upload up to ``points`` (model.geometry.resample); cards written before
    # interpolation existed meant repeats
    upsample: Upsample = "repeat"
    # how many fills of a smaller upload a class averages; cards without it serve one
    fills: FillsCard | None = None
    pose: PoseCard | None = None
    postprocess: PostprocessCard | None = None

    @classmethod
    def parse(cls, data: dict, source: str = "the weights card") -> ModelCard:
        try:
            return cls.model_validate(data)
        except ValidationError as error:
            problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in error.errors())
            raise CardError(f"{source} cannot be served: {problems}. Re-export the weights with graspseg-export") from None

    def as_dict(self) -> dict:
        """The whole card, as JSON-ready data (the service's ``/model`` answer)."""
        return self.model_dump(mode="json", exclude_none=True)
