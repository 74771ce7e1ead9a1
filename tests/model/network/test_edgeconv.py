import pytest
import torch

from model.network.edgeconv import EdgeConv, gather, knn, max_edge_layer, max_gathered, reference_edge_features, reference_knn


def test_knn_includes_self_and_matches_brute_force():
    torch.manual_seed(0)
    x = torch.randn(2, 5, 64)
    idx = knn(x, 8)
    assert idx.shape == (2, 64, 8)
    assert (idx[:, :, 0] == torch.arange(64)).all()
    d = torch.cdist(x.transpose(1, 2), x.transpose(1, 2))
    brute = d.topk(8, dim=-1, largest=False).indices
    assert torch.equal(idx.sort(-1).values, brute.sort(-1).values)
    assert torch.equal(reference_knn(x, 8).sort(-1).values, brute.sort(-1).values)


def test_gather_is_neighbour_major_and_reference_edges_are_textbook():
    x = torch.arange(12.0).view(1, 2, 6)
    idx = torch.tensor([[[1, 2]] * 6])
    g = gather(x, idx)
    assert g.shape == (1, 2, 2, 6) and g[0, 1, :, 0].tolist() == [7.0, 8.0]
    e = reference_edge_features(x, idx)
    assert e.shape == (1, 4, 6, 2)
    assert e[0, 2, 3].tolist() == [3.0, 3.0]  # centre channel: x_i
    assert e[0, 0, 3].tolist() == [1.0 - 3.0, 2.0 - 3.0]  # neighbour channel: x_j - x_i


def _warmed(cin, chans):
    layer = EdgeConv(cin, chans)
    layer.train()
    with torch.no_grad():  # give the batch norms non-trivial statistics
        for _ in range(3):
            x = torch.randn(4, cin, 128) * 2 + 0.5
            layer(x, knn(x, 20))
    return layer


def test_fast_edgeconv_equals_materialised_edges_in_eval_and_training():
    torch.manual_seed(0)
    for cin, chans in ((3, [64, 128]), (64, [64, 64]), (64, [64])):
        layer = _warmed(cin, chans)
        x = torch.randn(2, cin, 256)
        idx = knn(x, 20)
        layer.eval()
        fast, ref = layer(x, idx), layer.forward_reference(x, idx)
        assert fast.shape == (2, chans[-1], 256)
        assert (fast - ref).abs().max() < 1e-4
        layer.train()  # batch statistics over the same edges, in either layout
        assert (layer(x, idx) - layer.forward_reference(x, idx)).abs().max() < 1e-4


@pytest.mark.parametrize("k", [1, 4, 5, 7, 20])  # fewer, as many as, and not a multiple of NEIGHBOUR_CHUNK slots
def test_chunked_max_over_neighbours_equals_one_max(k):
    torch.manual_seed(1)
    x, centre = torch.randn(2, 16, 300), torch.randn(2, 16, 300)
    idx = torch.randint(0, 300, (2, 300, k))
    weight = torch.randn(24, 16)
    point_major = x.transpose(1, 2).contiguous()  # (B, N, C), as the eval-mode layer lays them out
    assert torch.equal(max_gathered(point_major, idx), gather(x, idx).amax(dim=2).transpose(1, 2))
    edges = torch.nn.functional.leaky_relu(gather(x, idx) + centre.unsqueeze(2), 0.2)
    whole = torch.matmul(weight, edges.reshape(2, 16, -1)).view(2, 24, k, 300).amax(dim=2)
    fast = max_edge_layer(point_major, centre.transpose(1, 2).contiguous(), idx, weight)
    assert fast.shape == (2, 300, 24)
    assert torch.allclose(fast, whole.transpose(1, 2), atol=1e-5)
