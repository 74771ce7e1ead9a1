import torch

from model.network.pointnet import PointNetPartSeg, TNet


def test_output_shape_ignores_neighbours_and_uses_the_class():
    torch.manual_seed(0)
    model = PointNetPartSeg(global_channels=64).eval()
    pts = torch.randn(2, 3, 100)
    idx_a = torch.randint(0, 100, (2, 100, 20))
    idx_b = torch.randint(0, 100, (2, 100, 20))
    cls = torch.tensor([4, 0])
    out = model(pts, cls, idx_a)
    assert out.shape == (2, 12, 100)
    assert torch.equal(out, model(pts, cls, idx_b))
    assert not torch.allclose(out, model(pts, torch.tensor([1, 2]), idx_a))


def test_transform_nets_start_as_identity():
    t = TNet(5).eval()
    assert torch.allclose(t(torch.randn(3, 5, 40)), torch.eye(5).expand(3, 5, 5))


def test_per_point_scores_follow_a_permutation_of_the_points():
    torch.manual_seed(1)
    model = PointNetPartSeg(global_channels=64).eval()
    pts = torch.randn(1, 3, 50)
    perm = torch.randperm(50)
    idx = torch.zeros(1, 50, 20, dtype=torch.long)
    out = model(pts, torch.tensor([3]), idx)
    out_perm = model(pts[:, :, perm], torch.tensor([3]), idx)
    assert torch.allclose(out[:, :, perm], out_perm, atol=1e-5)
