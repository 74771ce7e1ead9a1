"""bench/served.py: what the benches that score the served path share."""

import numpy as np
import torch

from tests.bench import load_bench


def test_a_forward_pass_seen_before_is_answered_from_memory():
    served = load_bench("served")
    calls = []

    def network(points, class_ids, neighbours):
        calls.append(1)
        return points.sum() + class_ids.sum() + neighbours.sum()

    memo = served.MemoForward(network)
    a = (torch.ones(1, 3, 4), torch.zeros(1, dtype=torch.int64), torch.zeros(1, 4, 2, dtype=torch.int64))
    b = (torch.zeros(1, 3, 4), *a[1:])
    assert memo(*a) == memo(*a) == 12 and memo(*b) == 0 and len(calls) == 2


def test_a_neighbourhood_seen_before_is_answered_from_memory():
    served = load_bench("served")
    calls = []

    def compute(framed):
        calls.append(1)
        return framed.sum()

    memo = served.MemoNeighbourhood(compute)
    a, b = np.ones((4, 3)), np.zeros((4, 3))
    assert memo(a) == memo(a.copy()) == 12 and memo(b) == 0 and len(calls) == 2
