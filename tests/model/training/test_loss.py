import numpy as np
import pytest
import torch

from model.training.loss import class_loss_weights, weighted_part_loss


def test_paper_weights_on_a_toy_count():
    # class 0: 30 non-graspable, 10 graspable points -> D = (40/30, 40/10), w = D / sum(D)
    labels = np.array([[0] * 30 + [1] * 10])
    w = class_loss_weights(labels, np.array([0]))
    d = np.array([40 / 30, 40 / 10])
    assert w[0] == pytest.approx(d / d.sum())
    assert w[0].tolist() == pytest.approx([0.25, 0.75])
    assert w[1].tolist() == [0.5, 0.5]  # a class absent from training keeps equal weights


def test_weighted_loss_matches_hand_computation():
    scores = torch.tensor([[[2.0, 0.0, 1.0], [0.0, 1.0, 1.0]]])  # (B=1, 2, N=3)
    labels = torch.tensor([[0, 1, 1]])
    cls = torch.tensor([0])
    weights = torch.tensor([[0.25, 0.75]] + [[0.5, 0.5]] * 5)
    per_point = torch.nn.functional.cross_entropy(scores, labels, reduction="none")[0]
    expected = (0.25 * per_point[0] + 0.75 * per_point[1] + 0.75 * per_point[2]) / (0.25 + 0.75 + 0.75)
    assert weighted_part_loss(scores, labels, cls, weights) == pytest.approx(float(expected))
    assert weighted_part_loss(scores, labels, cls, None) == pytest.approx(float(per_point.mean()))
