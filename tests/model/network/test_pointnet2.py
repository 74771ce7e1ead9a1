import torch

from model.network.pointnet2 import PointNet2PartSeg, ball_query, farthest_point_sample, index_points, square_distance


def test_square_distance_matches_cdist():
    a, b = torch.randn(2, 7, 3), torch.randn(2, 11, 3)
    assert torch.allclose(square_distance(a, b), torch.cdist(a, b) ** 2, atol=1e-5)


def test_farthest_point_sample_picks_the_spread_points():
    # Four corners far apart and a tight cluster: FPS from point 0 must visit every corner first.
    corners = torch.tensor([[0.0, 0, 0], [10, 0, 0], [0, 10, 0], [10, 10, 0]])
    cluster = torch.tensor([[5.0, 5, 0], [5.1, 5, 0], [5, 5.1, 0]])
    xyz = torch.cat([corners, cluster]).unsqueeze(0)
    idx = farthest_point_sample(xyz, 4)[0].tolist()
    assert idx[0] == 0 and sorted(idx) == [0, 1, 2, 3]
    assert idx[1] == 3  # the opposite corner is the farthest from the first


def test_ball_query_takes_the_first_points_inside_in_index_order_and_pads():
    xyz = torch.tensor([[[0.0, 0, 0], [5, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [9, 9, 9]]])
    centres = torch.tensor([[[0.0, 0, 0], [9, 9, 9]]])
    idx = ball_query(0.5, 4, xyz, centres)
    assert idx[0, 0].tolist() == [0, 2, 3, 0]  # three inside, padded with the first
    assert idx[0, 1].tolist() == [4, 4, 4, 4]  # only the centre itself


def test_index_points_gathers_per_batch():
    pts = torch.arange(2 * 4 * 2, dtype=torch.float32).view(2, 4, 2)
    idx = torch.tensor([[3, 0], [1, 1]])
    assert index_points(pts, idx).tolist() == [[[6.0, 7.0], [0.0, 1.0]], [[10.0, 11.0], [10.0, 11.0]]]


def test_output_shape_class_vector_and_scripting():
    torch.manual_seed(0)
    model = PointNet2PartSeg(npoints=(32, 8), nsamples=(8, 8)).eval()
    pts = torch.randn(2, 3, 96) * 0.3
    idx = torch.zeros(2, 96, 20, dtype=torch.long)
    out = model(pts, torch.tensor([4, 0]), idx)
    assert out.shape == (2, 12, 96)
    assert not torch.allclose(out, model(pts, torch.tensor([1, 1]), idx))
    scripted = torch.jit.script(model)
    assert (scripted(pts, torch.tensor([4, 0]), idx) - out).abs().max() < 1e-5
