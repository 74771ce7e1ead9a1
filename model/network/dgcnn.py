"""DGCNN part segmentation with the paper's spatial transform on given (mesh) neighbours.

The transform block's neighbour indices are an input: the service and the data loader compute
them outside the network (mesh rings or k-NN), which keeps the exported graph pure tensor code.
The three EdgeConv blocks rebuild their graph in feature space with k-NN, as in DGCNN.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from model.classes import NUM_CLASSES, NUM_PARTS
from model.network.edgeconv import EdgeConv, knn
from model.network.layers import conv1d_block as _conv1d
from model.network.layers import segmentation_head


class SpatialTransform(nn.Module):
    """Predicts a 3x3 alignment from edge features of the raw points; starts as the identity."""

    def __init__(self) -> None:
        super().__init__()
        self.edge = EdgeConv(3, [64, 128])
        self.lift = _conv1d(128, 1024)
        self.fc = nn.Sequential(
            nn.Linear(1024, 512, bias=False),
            nn.BatchNorm1d(512),
            nn.LeakyReLU(0.2),
            nn.Linear(512, 256, bias=False),
            nn.BatchNorm1d(256),
            nn.LeakyReLU(0.2),
        )
        self.out = nn.Linear(256, 9)
        nn.init.zeros_(self.out.weight)
        with torch.no_grad():
            self.out.bias.copy_(torch.eye(3).flatten())

    def forward(self, points: Tensor, idx: Tensor) -> Tensor:
        h = self.edge(points, idx)
        h = self.lift(h).amax(dim=-1)
        return self.out(self.fc(h)).view(-1, 3, 3)


class DGCNNPartSeg(nn.Module):
    """(points (B, 3, N), class ids (B,), transform neighbours (B, N, k)) -> (B, 12, N) scores."""

    def __init__(self, k: int = 20, dropout: float = 0.5) -> None:
        super().__init__()
        self.k = k
        self.num_classes = NUM_CLASSES
        self.transform = SpatialTransform()
        self.edge1 = EdgeConv(3, [64, 64])
        self.edge2 = EdgeConv(64, [64, 64])
        self.edge3 = EdgeConv(64, [64])
        self.lift = _conv1d(192, 1024)
        self.class_embed = _conv1d(NUM_CLASSES, 64)
        self.head = segmentation_head(1024 + 64 + 192, NUM_PARTS, dropout)

    def forward(self, points: Tensor, class_ids: Tensor, transform_idx: Tensor) -> Tensor:
        n = points.shape[2]
        t = self.transform(points, transform_idx)
        x = torch.bmm(t, points)  # rotate the cloud: (B, 3, 3) x (B, 3, N)
        x1 = self.edge1(x, knn(x, self.k))
        x2 = self.edge2(x1, knn(x1, self.k))
        x3 = self.edge3(x2, knn(x2, self.k))
        local = torch.cat([x1, x2, x3], dim=1)
        global_feat = self.lift(local).amax(dim=-1, keepdim=True)
        one_hot = nn.functional.one_hot(class_ids.long(), self.num_classes).to(points.dtype).unsqueeze(2)
        joined = torch.cat([global_feat, self.class_embed(one_hot)], dim=1)  # (B, 1088, 1), the same for every point
        if self.training:
            return self.head(torch.cat([joined.expand(-1, -1, n), local], dim=1))
        # The head's first layer over [joined, local] splits into W_j joined + W_l local: the
        # 1,088 shape-wide channels are multiplied once per shape instead of once per point.
        first = self.head[0]
        w, b = first.folded()
        split = joined.shape[1]
        h = torch.baddbmm(torch.matmul(w[:, :split], joined) + b, w[:, split:].unsqueeze(0).expand(local.shape[0], -1, -1), local)
        h = first[2](h)
        return self.head[5](self.head[4](self.head[3](self.head[2](self.head[1](h)))))


def class_part_scores(scores: Tensor, class_ids: Tensor) -> Tensor:
    """(B, 12, N) -> (B, 2, N): the non-graspable and graspable scores of each shape's class.

    Prediction and loss only ever compare the two parts of the given class, so a mug point can
    never be labelled 'knife handle'.
    """
    b, _, n = scores.shape
    base = (2 * class_ids.long()).view(b, 1, 1)
    idx = torch.cat([base, base + 1], dim=1).expand(b, 2, n)
    return torch.gather(scores, 1, idx)


__all__ = ["DGCNNPartSeg", "SpatialTransform", "class_part_scores"]
