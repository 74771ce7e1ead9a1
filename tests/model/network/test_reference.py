import torch

from model.network.dgcnn import DGCNNPartSeg
from model.network.edgeconv import knn
from model.network.reference import reference_forward


def test_served_forward_matches_the_textbook_forward():
    """The speed-ups (folded batch norms, decomposed edges, split head) change no score."""
    torch.manual_seed(0)
    model = DGCNNPartSeg()
    model.train()
    with torch.no_grad():
        for _ in range(2):
            pts = torch.randn(2, 3, 256)
            model(pts, torch.tensor([0, 4]), knn(pts, 20))
    model.eval()
    pts = torch.randn(2, 3, 512)
    pts = pts / pts.norm(dim=1, keepdim=True).amax()
    cls, idx = torch.tensor([3, 4]), knn(pts, 20)
    with torch.no_grad():
        ref = reference_forward(model, pts, cls, idx)
        fast = model(pts, cls, idx)
        scripted = torch.jit.script(model)(pts, cls, idx)
    assert (fast - ref).abs().max() < 1e-4
    assert (scripted - ref).abs().max() < 1e-4
