import numpy as np
import pytest
import torch

from model.network.topk import select, topk_indices


def _scores(shape, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(*shape, generator=g)


@pytest.mark.parametrize("points", [2048, 300, 64, 21])  # whole blocks, a part-block, fewer blocks than k
def test_equals_torch_topk_on_distinct_scores(points):
    s = _scores((2, points, points))
    k = min(20, points)
    assert torch.equal(topk_indices(s, k), s.topk(k, dim=-1).indices)


def test_float64_scores_are_ranked_in_float64():
    s = _scores((1, 128, 128), seed=4).double()
    s[0, :, 7] = s[0, :, 3] + 1e-12  # equal in float32, not in float64
    assert torch.equal(topk_indices(s, 10), s.topk(10, dim=-1).indices)


def test_ties_give_the_same_values_largest_first():
    g = torch.Generator().manual_seed(1)
    repeated = torch.randint(0, 40, (2048,), generator=g)
    x = torch.randn(1, 8, 40, generator=g)[:, :, repeated]  # every point repeated ~50 times
    s = torch.bmm(x.transpose(1, 2), x)
    picked = topk_indices(s, 20)
    assert torch.equal(torch.gather(s, -1, picked), s.topk(20, dim=-1).values)
    assert len(set(picked[0, 0].tolist())) == 20  # distinct columns, even among equal scores
    constant = torch.zeros(1, 30, 2048)
    assert torch.equal(topk_indices(constant, 20)[0, 0], torch.arange(20))  # ties in index order


def test_rows_split_over_threads_give_the_same_answer():
    s = _scores((4096, 512), seed=2).numpy()
    assert np.array_equal(select(s, 20, threads=1), select(s, 20, threads=2))


def test_scripted_and_exported_code_can_call_it():
    def knn_like(s: torch.Tensor) -> torch.Tensor:
        return torch.ops.graspseg.topk_indices(s, 5)

    s = _scores((1, 64, 64), seed=3)
    assert torch.equal(torch.jit.script(knn_like)(s), s.topk(5).indices)

    class Wrapper(torch.nn.Module):
        def forward(self, s: torch.Tensor) -> torch.Tensor:
            return torch.ops.graspseg.topk_indices(s, 5)

    program = torch.export.export(Wrapper(), (s,))
    assert torch.equal(program.module()(s), s.topk(5).indices)


def test_k_outside_the_row_is_refused():
    with pytest.raises(ValueError, match="k must be between 1 and the number of points"):
        topk_indices(torch.zeros(1, 4, 4), 5)
