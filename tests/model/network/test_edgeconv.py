import torch

from model.network.edgeconv import EdgeConv, gather, knn, reference_edge_features


def test_knn_includes_self_and_matches_brute_force():
    torch.manual_seed(0)
    x = torch.randn(2, 5, 64)
    idx = knn(x, 8)
    assert idx.shape == (2, 64, 8)
    assert (idx[:, :, 0] == torch.arange(64)).all()
    d = torch.cdist(x.transpose(1, 2), x.transpose(1, 2))
    brute = d.topk(8, dim=-1, largest=False).indices
    assert torch.equal(idx.sort(-1).values, brute.sort(-1).values)


def test_gather_and_reference_edges():
    x = torch.arange(12.0).view(1, 2, 6)
    idx = torch.tensor([[[1, 2]] * 6])
    g = gather(x, idx)
    assert g.shape == (1, 2, 6, 2) and g[0, 1, 0].tolist() == [7.0, 8.0]
    e = reference_edge_features(x, idx)
    assert e.shape == (1, 4, 6, 2) and e[0, 2, 3].tolist() == [3.0, 3.0]


def test_decomposed_edgeconv_equals_materialised_edges():
    torch.manual_seed(0)
    for cin, chans in ((3, [64, 64]), (64, [64])):
        layer = EdgeConv(cin, chans)
        layer.train()
        with torch.no_grad():  # warm the batch-norm statistics, then compare in eval mode
            layer(torch.randn(4, cin, 128), knn(torch.randn(4, cin, 128), 20))
        layer.eval()
        x = torch.randn(2, cin, 256)
        idx = knn(x, 20)
        fast, ref = layer(x, idx), layer.forward_reference(x, idx)
        assert fast.shape == (2, chans[-1], 256)
        assert (fast - ref).abs().max() < 1e-4
