"""The one inference path: resample, normalise, neighbourhoods, network, pose, views, smoothing.

The service, the evaluation (``graspseg-evaluate``, the client protocols), the offline tools and
the benchmarks all call ``Segmenter.segment``, so a served request and an evaluated object
cannot differ. Its settings come from the typed weights card (``model.card``), never from code
constants, and what runs the network (the network itself, or a micro-batcher around it) is
passed in when the segmenter is built.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from model.card import ModelCard
from model.geometry.cap_step import CapStep
from model.geometry.end_check import EndCheck
from model.geometry.end_segment import EndSegment
from model.geometry.guard_step import GuardStep
from model.geometry.neighbourhood import Neighbourhood, neighbourhood
from model.geometry.normalize import normalize_points, to_network_frame
from model.geometry.pose import UpPrior, candidate_frames, rotation_to_z
from model.geometry.resample import MAX_FILLS, RESAMPLE_SEED, Fills, nearest_sampled, resample
from model.geometry.smoothing import MeshSmoothing
from model.geometry.views import apply_views, served_views
from model.geometry.width_step import WidthStep
from model.network.dgcnn import class_part_scores
from model.threshold import LogitShift
from model.weights import load_torchscript

Network = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]
ORIENTATIONS = ("up", "any")
# Frames of one request (fills, views, up candidates) each forward pass takes. On two CPU cores
# one at a time was faster than all in one batch and held far less memory (python
# bench/passes.py, docs/passes.md); a GPU deployment would want them batched.
FRAMES_PER_PASS = 1


@dataclass
class Segmentation:
    """Per received point: 0/1 graspable flag and probability; stage timings in ms."""

    labels: np.ndarray
    probability: np.ndarray
    timings_ms: dict[str, float] = field(default_factory=dict)
    neighbourhood: str = "mesh"
    fallback_reason: str | None = None
    # the up direction the labels were computed for, in the caller's frame
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    # test-time views averaged (model.geometry.views)
    views: int = 1
    # the smoothing along the mesh applied after the network (model.geometry.smoothing), if any
    smoothing: MeshSmoothing | None = None
    # the class's offset added to the graspable logit before the smoothing (model.threshold)
    logit_shift: float = 0.0
    # whether the graspable part was drawn as one end segment (model.geometry.end_segment)
    end_segment: bool = False
    # whether the end segment was checked against the blunter end (model.geometry.end_check)
    end_check: bool = False
    # whether its edge was moved to where the object narrows (model.geometry.width_step)
    width_step: bool = False
    # whether it was cut back to the handle's side of a guard (model.geometry.guard_step)
    guard_step: bool = False
    # whether the graspable part's edge was moved to the radius step (model.geometry.cap_step)
    cap_step: bool = False
    # fills of a smaller upload averaged (model.geometry.resample.Fills), and each one's
    # probabilities per received point, (fills, N): ``probability`` is their mean
    fills: int = 1
    fill_probability: np.ndarray | None = None


def graspable_probability(
    network: Network, frames: np.ndarray, class_ids: np.ndarray, neighbours: np.ndarray, per_pass: int | None = None
) -> np.ndarray:
    """(F, N, 3) network-frame clouds -> (F, N) graspable probability: the softmax over the
    class's two parts, ``per_pass`` frames a forward pass (None: all in one). ``class_ids`` (F,)
    and ``neighbours`` (F, N, k) may have a leading 1 to share one class and one neighbourhood
    across the frames (poses, views, fills)."""
    step = len(frames) if per_pass is None else per_pass
    if step < 1:
        raise ValueError(f"per_pass must be 1 or more, got {per_pass}")
    class_ids = np.broadcast_to(np.asarray(class_ids, dtype=np.int64), (len(frames),))
    neighbours = np.asarray(neighbours, dtype=np.int64)
    neighbours = np.broadcast_to(neighbours, (len(frames), *neighbours.shape[1:]))
    out = []
    for start in range(0, len(frames), step):
        sl = slice(start, start + step)
        pts = torch.from_numpy(np.ascontiguousarray(frames[sl])).transpose(1, 2).contiguous()
        cls = torch.from_numpy(np.array(class_ids[sl]))  # copies: a broadcast view is read-only
        scores = class_part_scores(network(pts, cls, torch.from_numpy(np.array(neighbours[sl]))), cls)
        out.append(torch.softmax(scores, dim=1)[:, 1].numpy())
    return np.concatenate(out)


class Segmenter:
    """One loaded network and its card's recipe.

    ``forward`` is what runs the network: by default the network itself; the service passes a
    ``model.batching.MicroBatcher`` around it to join concurrent requests' forwards.
    ``max_fills`` caps the card's fills of a small upload (a deployment that wants one forward
    pass a request sets 1).
    """

    def __init__(
        self,
        network: torch.nn.Module,
        card: ModelCard,
        forward: Network | None = None,
        max_fills: int = MAX_FILLS,
        frames_per_pass: int = FRAMES_PER_PASS,
    ) -> None:
        if frames_per_pass < 1:
            raise ValueError(f"frames_per_pass must be 1 or more, got {frames_per_pass}")
        self.network = network
        self.frames_per_pass = frames_per_pass
        self.forward: Network = network if forward is None else forward
        self.card = card
        self.points = card.points
        self.k = card.k
        self.method = card.neighbourhood.method
        self.alpha = card.neighbourhood.alpha
        self.graph = card.neighbourhood.graph
        self.upsample = card.upsample
        recorded = card.as_dict()  # the rules read their own sections, as the card checked them
        self.up_prior = UpPrior.from_card(recorded)
        self.smoothing = MeshSmoothing.from_card(recorded)
        self.shift = LogitShift.from_card(recorded)
        self.end_segment = EndSegment.from_card(recorded)
        self.end_check = EndCheck.from_card(recorded)
        self.width_step = WidthStep.from_card(recorded)
        self.guard_step = GuardStep.from_card(recorded)
        self.cap_step = CapStep.from_card(recorded)
        self.fills = Fills.from_card(recorded)
        if not 1 <= max_fills <= MAX_FILLS:
            raise ValueError(f"max_fills must be 1 to {MAX_FILLS}, got {max_fills}")
        self.max_fills = max_fills

    @classmethod
    def from_file(cls, weights: Path, forward: Callable[[Network], Network] | None = None, max_fills: int = MAX_FILLS) -> Segmenter:
        """The verified weights and card; ``forward`` wraps the loaded network (a batcher)."""
        network, card = load_torchscript(weights)
        return cls(network, ModelCard.parse(card, str(weights)), None if forward is None else forward(network), max_fills)

    def postprocess(self, probabilities: np.ndarray, class_id: int, neighbours: np.ndarray, points: np.ndarray) -> np.ndarray:
        """The card's rules after the network: (N,) graspable probabilities of one cloud, the
        class's logit shift, then the smoothing along its (N, k) mesh neighbours, then the end
        segment, the end check, the width step, the guard step and the cap step along its (N, 3)
        network-frame points. One place, so that what ``bench/`` scores is what a request gets."""
        out = probabilities
        if self.shift is not None:
            out = self.shift.apply(out, class_id)
        if self.smoothing is not None:
            out = self.smoothing.apply(out, neighbours)
        if self.end_segment is not None:
            out = self.end_segment.apply(out, points, class_id)
        if self.end_check is not None:
            out = self.end_check.apply(out, points, class_id)
        if self.width_step is not None:
            out = self.width_step.apply(out, points, class_id)
        if self.guard_step is not None:
            out = self.guard_step.apply(out, points, class_id)
        if self.cap_step is not None:
            out = self.cap_step.apply(out, points, class_id)
        return out

    def sample(self, points: np.ndarray, draw: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """The card's count of points drawn from an upload, as sent and in the unit sphere: what
        every later step sees (``bench/`` reads it to study the pose rule object by object).
        ``draw`` numbers the fills of a smaller upload (``model.geometry.resample.Fills``)."""
        sampled, _ = resample(points, self.points, self.upsample, seed=RESAMPLE_SEED + draw)
        unit, _, _ = normalize_points(sampled, np.float64)  # float32 only once in the network frame
        return sampled, unit

    def fill_count(self, received: int, class_id: int, fills: int | None = None) -> int:
        """How many fills an upload of ``received`` points gets: ``fills`` if given (a benchmark
        asks), else the card's count for the class up to ``max_fills``; always one for the
        network's count or more."""
        if fills is not None and not 1 <= fills <= MAX_FILLS:
            raise ValueError(f"fills must be 1 to {MAX_FILLS}, got {fills}")
        if received >= self.points:
            return 1
        if fills is not None:
            return fills
        return min(self.fills.count(class_id), self.max_fills) if self.fills else 1

    def _neighbourhood(self, framed: np.ndarray) -> Neighbourhood:
        return neighbourhood(framed, self.k, self.method, self.alpha, self.graph)

    @torch.inference_mode()
    def segment(self, points: np.ndarray, class_id: int, orientation: str = "up", views: int = 1, fills: int | None = None) -> Segmentation:
        """Labels for every point. ``orientation="up"``: the cloud is z-up (the contract; a
        class the card lays flat is turned onto its flat side where it stands on an edge);
        ``"any"``: its pose is unknown, so the up axis is found first (six candidate poses on
        one shared neighbourhood, model.geometry.pose), about six times the network's time. ``views`` > 1
        averages that many test-time views (model.geometry.views), a forward pass each. The
        card's rules (logit shift, smoothing, end segment, end check, width step, guard step, cap step), if any, come last, after
        the pose is chosen and the views averaged. An upload smaller than the network's count is filled up
        the card's number of times for its class (``fills`` overrides it), each fill on its own
        neighbourhood and with its own rules, and the fills' probabilities are averaged; the pose
        is found on the first."""
        if orientation not in ORIENTATIONS:
            raise ValueError(f"orientation {orientation!r}: choose from {ORIENTATIONS}")
        maps = served_views(views)
        count = self.fill_count(len(points), class_id, fills)
        t0 = time.perf_counter()
        clouds = [self.sample(points, draw) for draw in range(count)]
        sampled, unit = clouds[0]
        cls = np.array([class_id])
        if orientation == "up":
            # a class that rests flat, sent standing on an edge, is laid flat first (the card's
            # pose.lie_flat), every fill by the first one's axis
            flat = None if self.up_prior.lie_flat is None else self.up_prior.lie_flat.up(unit, class_id)
            turn = np.eye(3) if flat is None else rotation_to_z(flat)
            framed = [to_network_frame(u @ turn.T) for _, u in clouds]
            ups, chosen = np.array([[0.0, 0.0, 1.0] if flat is None else flat]), 0
            frames = apply_views(framed[0], maps)
        else:
            frames, ups = candidate_frames(unit, self.up_prior.candidates(unit, class_id))
        t1 = time.perf_counter()
        # Mesh neighbourhoods depend on distances only, so one serves every pose and view of a fill.
        nbs = [self._neighbourhood(frames[0])]
        mesh_s = time.perf_counter() - t1
        if orientation == "up":
            nbs += [self._neighbourhood(f) for f in framed[1:]]
            mesh_s = time.perf_counter() - t1
            batch = [frames] + [apply_views(f, maps) for f in framed[1:]]
            probs = graspable_probability(self.forward, np.concatenate(batch), cls, _per_frame(nbs, len(maps)), self.frames_per_pass)
        else:
            first = graspable_probability(self.forward, frames, cls, nbs[0].indices[None], self.frames_per_pass)
            chosen = self.up_prior.choose(first, class_id)
            turn = rotation_to_z(ups[chosen])
            framed = [frames[chosen]] + [to_network_frame(u @ turn.T) for _, u in clouds[1:]]
            t_mesh = time.perf_counter()
            nbs += [self._neighbourhood(f) for f in framed[1:]]
            mesh_s += time.perf_counter() - t_mesh
            batch = ([apply_views(framed[0], maps[1:])] if views > 1 else []) + [apply_views(f, maps) for f in framed[1:]]
            probs = first[chosen][None]
            if batch:
                rest = _per_frame(nbs, len(maps))[1:]
                probs = np.vstack([probs, graspable_probability(self.forward, np.concatenate(batch), cls, rest, self.frames_per_pass)])
        per_fill = probs.reshape(count, len(maps), -1).mean(axis=1)
        # each fill in the chosen pose's frame, whose z the cap step reads as up (the other rules
        # read distances and the principal axis only)
        answers = [self.postprocess(p, class_id, nb.indices, at) for p, nb, at in zip(per_fill, nbs, framed, strict=True)]
        t3 = time.perf_counter()
        if len(points) <= self.points:
            # every received point is itself among the first len(points) sampled (the fill comes
            # after them): a nearest-point search would tie it with its own repeats and break the
            # tie by the k-d tree's layout, which depends on the frame the cloud was sent in
            draws = np.stack([a[: len(points)] for a in answers])
        else:
            draws = answers[0][nearest_sampled(points, sampled)][None]
        prob = draws.mean(axis=0)
        t4 = time.perf_counter()
        return Segmentation(
            labels=(prob > 0.5).astype(np.uint8),
            probability=prob.astype(np.float32),
            timings_ms={
                "resample": 1000 * (t1 - t0),
                "mesh": 1000 * mesh_s,
                "model": 1000 * (t3 - t1 - mesh_s),
                "carry_back": 1000 * (t4 - t3),
            },
            neighbourhood=nbs[0].method,
            fallback_reason=nbs[0].fallback_reason,
            up=tuple(float(v) for v in ups[chosen]),
            views=views,
            fills=count,
            fill_probability=draws,
            smoothing=self.smoothing,
            logit_shift=self.shift.offset(class_id) if self.shift else 0.0,
            end_segment=self.end_segment is not None and self.end_segment.applies(class_id),
            end_check=self.end_check is not None and self.end_check.applies(class_id),
            width_step=self.width_step is not None and self.width_step.applies(class_id),
            guard_step=self.guard_step is not None and self.guard_step.applies(class_id),
            cap_step=self.cap_step is not None and self.cap_step.applies(class_id),
        )


def _per_frame(neighbourhoods: list[Neighbourhood], views: int) -> np.ndarray:
    """(F * V, N, k): each fill's neighbour indices once per view, in the batch's order."""
    return np.repeat(np.stack([nb.indices for nb in neighbourhoods]), views, axis=0)
