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
from model.geometry.end_segment import EndSegment
from model.geometry.neighbourhood import neighbourhood
from model.geometry.normalize import normalize_points, to_network_frame
from model.geometry.pose import UpPrior, candidate_frames
from model.geometry.resample import nearest_sampled, resample
from model.geometry.smoothing import MeshSmoothing
from model.geometry.views import apply_views, served_views
from model.network.dgcnn import class_part_scores
from model.threshold import LogitShift
from model.weights import load_torchscript

Network = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]
ORIENTATIONS = ("up", "any")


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


def graspable_probability(network: Network, frames: np.ndarray, class_ids: np.ndarray, neighbours: np.ndarray) -> np.ndarray:
    """(F, N, 3) network-frame clouds -> (F, N) graspable probability, in one forward pass: the
    softmax over the class's two parts. ``class_ids`` (F,) and ``neighbours`` (F, N, k) may have a
    leading 1 to share one class and one neighbourhood across the frames (poses, views)."""
    pts = torch.from_numpy(np.ascontiguousarray(frames)).transpose(1, 2).contiguous()
    cls = torch.from_numpy(np.asarray(class_ids, dtype=np.int64)).expand(len(frames))
    nbr = torch.from_numpy(np.asarray(neighbours, dtype=np.int64))
    nbr = nbr.expand(len(frames), -1, -1)
    scores = class_part_scores(network(pts, cls, nbr), cls)
    return torch.softmax(scores, dim=1)[:, 1].numpy()


class Segmenter:
    """One loaded network and its card's recipe.

    ``forward`` is what runs the network: by default the network itself; the service passes a
    ``model.batching.MicroBatcher`` around it to join concurrent requests' forwards.
    """

    def __init__(self, network: torch.nn.Module, card: ModelCard, forward: Network | None = None) -> None:
        self.network = network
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

    @classmethod
    def from_file(cls, weights: Path, forward: Callable[[Network], Network] | None = None) -> Segmenter:
        """The verified weights and card; ``forward`` wraps the loaded network (a batcher)."""
        network, card = load_torchscript(weights)
        return cls(network, ModelCard.parse(card, str(weights)), None if forward is None else forward(network))

    def postprocess(self, probabilities: np.ndarray, class_id: int, neighbours: np.ndarray, points: np.ndarray) -> np.ndarray:
        """The card's rules after the network: (N,) graspable probabilities of one cloud, the
        class's logit shift, then the smoothing along its (N, k) mesh neighbours, then the end
        segment along its (N, 3) points. One place, so that what ``bench/`` scores is what a
        request gets."""
        out = probabilities
        if self.shift is not None:
            out = self.shift.apply(out, class_id)
        if self.smoothing is not None:
            out = self.smoothing.apply(out, neighbours)
        if self.end_segment is not None:
            out = self.end_segment.apply(out, points, class_id)
        return out

    def sample(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The card's count of points drawn from an upload, as sent and in the unit sphere: what
        every later step sees (``bench/`` reads it to study the pose rule object by object)."""
        sampled, _ = resample(points, self.points, self.upsample)
        unit, _, _ = normalize_points(sampled, np.float64)  # float32 only once in the network frame
        return sampled, unit

    @torch.inference_mode()
    def segment(self, points: np.ndarray, class_id: int, orientation: str = "up", views: int = 1) -> Segmentation:
        """Labels for every point. ``orientation="up"``: the cloud is z-up (the contract);
        ``"any"``: its pose is unknown, so the up axis is found first (six candidate poses in
        one batch, model.geometry.pose), about six times the network's time. ``views`` > 1
        averages that many test-time views (model.geometry.views), one forward pass each. The
        card's rules (logit shift, smoothing, end segment), if any, come last, after the pose is
        chosen and the views averaged."""
        if orientation not in ORIENTATIONS:
            raise ValueError(f"orientation {orientation!r}: choose from {ORIENTATIONS}")
        maps = served_views(views)
        t0 = time.perf_counter()
        sampled, unit = self.sample(points)
        if orientation == "up":
            frames, ups = apply_views(to_network_frame(unit), maps), np.array([[0.0, 0.0, 1.0]])
        else:
            frames, ups = candidate_frames(unit, self.up_prior.candidates(unit, class_id))
        t1 = time.perf_counter()
        # Mesh neighbourhoods depend on distances only, so one serves every pose and view.
        nb = neighbourhood(frames[0], self.k, self.method, self.alpha, self.graph)
        t2 = time.perf_counter()
        cls, nbr = np.array([class_id]), nb.indices[None]
        probs = graspable_probability(self.forward, frames, cls, nbr)
        if orientation == "up":
            chosen, prob_sampled = 0, probs.mean(axis=0)
        else:
            chosen = self.up_prior.choose(probs, class_id)
            prob_sampled = probs[chosen]
            if views > 1:
                extra = graspable_probability(self.forward, apply_views(frames[chosen], maps[1:]), cls, nbr)
                prob_sampled = np.vstack([prob_sampled[None], extra]).mean(axis=0)
        prob_sampled = self.postprocess(prob_sampled, class_id, nb.indices, frames[0])
        t3 = time.perf_counter()
        if len(points) <= self.points:
            # every received point is itself among the first len(points) sampled (the fill comes
            # after them): a nearest-point search would tie it with its own repeats and break the
            # tie by the k-d tree's layout, which depends on the frame the cloud was sent in
            prob = prob_sampled[: len(points)]
        else:
            prob = prob_sampled[nearest_sampled(points, sampled)]
        t4 = time.perf_counter()
        return Segmentation(
            labels=(prob > 0.5).astype(np.uint8),
            probability=prob.astype(np.float32),
            timings_ms={
                "resample": 1000 * (t1 - t0),
                "mesh": 1000 * (t2 - t1),
                "model": 1000 * (t3 - t2),
                "carry_back": 1000 * (t4 - t3),
            },
            neighbourhood=nb.method,
            fallback_reason=nb.fallback_reason,
            up=tuple(float(v) for v in ups[chosen]),
            views=views,
            smoothing=self.smoothing,
            logit_shift=self.shift.offset(class_id) if self.shift else 0.0,
            end_segment=self.end_segment is not None and self.end_segment.applies(class_id),
        )
