import torch

from model.network.dgcnn import DGCNNPartSeg, SpatialTransform, class_part_scores


def test_output_shape_and_masking():
    torch.manual_seed(0)
    model = DGCNNPartSeg().eval()
    pts = torch.randn(2, 3, 256)
    idx = torch.randint(0, 256, (2, 256, 20))
    cls = torch.tensor([4, 0])
    out = model(pts, cls, idx)
    assert out.shape == (2, 12, 256)
    parts = class_part_scores(out, cls)
    assert parts.shape == (2, 2, 256)
    assert torch.equal(parts[0], out[0, 8:10]) and torch.equal(parts[1], out[1, 0:2])


def test_transform_starts_as_identity():
    t = SpatialTransform().eval()
    m = t(torch.randn(2, 3, 64), torch.randint(0, 64, (2, 64, 20)))
    assert torch.allclose(m, torch.eye(3).expand(2, 3, 3))


def test_class_vector_changes_the_answer():
    torch.manual_seed(1)
    model = DGCNNPartSeg().eval()
    pts, idx = torch.randn(1, 3, 128), torch.randint(0, 128, (1, 128, 20))
    a = model(pts, torch.tensor([1]), idx)
    b = model(pts, torch.tensor([2]), idx)
    assert not torch.allclose(a, b)
