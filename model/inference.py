"""The request path without HTTP: resample, normalise, neighbourhoods, network, carry back."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from model.geometry.neighbourhood import neighbourhood
from model.geometry.normalize import normalize_points, to_network_frame
from model.geometry.resample import nearest_sampled, resample_indices
from model.network.dgcnn import class_part_scores
from model.weights import load_torchscript


@dataclass
class Segmentation:
    """Per received point: 0/1 graspable flag and probability; stage timings in ms."""

    labels: np.ndarray
    probability: np.ndarray
    timings_ms: dict[str, float] = field(default_factory=dict)
    neighbourhood: str = "mesh"
    fallback_reason: str | None = None


class Segmenter:
    """Wraps one loaded network and the card's settings (points, k, neighbourhood)."""

    def __init__(self, network: torch.nn.Module, card: dict) -> None:
        self.network = network
        # what runs the network: the network itself, or a MicroBatcher around it
        self.forward = network
        self.card = card
        self.points = int(card["points"])
        self.k = int(card["k"])
        self.method = card["neighbourhood"]["method"]
        self.alpha = float(card["neighbourhood"].get("alpha", 2.0))

    @classmethod
    def from_file(cls, weights: Path) -> Segmenter:
        network, card = load_torchscript(weights)
        return cls(network, card)

    @torch.inference_mode()
    def segment(self, points: np.ndarray, class_id: int) -> Segmentation:
        t0 = time.perf_counter()
        idx = resample_indices(len(points), self.points)
        sampled = points[idx]
        unit, _, _ = normalize_points(sampled)
        unit = to_network_frame(unit)
        t1 = time.perf_counter()
        nb = neighbourhood(unit, self.k, self.method, self.alpha)
        t2 = time.perf_counter()
        pts = torch.from_numpy(unit).T.unsqueeze(0).contiguous()
        cls = torch.tensor([class_id], dtype=torch.long)
        nbr = torch.from_numpy(nb.indices).unsqueeze(0)
        scores = class_part_scores(self.forward(pts, cls, nbr), cls)
        prob_sampled = torch.softmax(scores, dim=1)[0, 1].numpy()
        t3 = time.perf_counter()
        if len(points) == self.points and np.array_equal(idx, np.arange(self.points)):
            prob = prob_sampled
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
        )
