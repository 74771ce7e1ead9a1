"""Graph building blocks of DGCNN: k-NN in feature space, neighbour gathering, EdgeConv.

EdgeConv's first layer is applied to the edge feature [x_j - x_i, x_i]. Because it is linear,
W [x_j - x_i, x_i] = W_a x_j + (W_b - W_a) x_i: we project every point once and gather the
projections, instead of materialising a (2C, N, k) edge tensor and multiplying it. The weights
keep the reference layout (one 1x1 conv over 2C channels), so checkpoints are interchangeable
with the textbook implementation, which ``reference_edge_features`` keeps for the tests.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn


def knn(x: Tensor, k: int) -> Tensor:
    """(B, C, N) features -> (B, N, k) indices of the k nearest, self included (top-k, no sort)."""
    inner = torch.matmul(x.transpose(2, 1), x)
    sq = (x * x).sum(dim=1, keepdim=True)
    neg_dist = 2.0 * inner - sq - sq.transpose(2, 1)
    return neg_dist.topk(k=k, dim=-1).indices


def gather(x: Tensor, idx: Tensor) -> Tensor:
    """(B, C, N) and (B, N, k) -> (B, C, N, k): the features of each point's neighbours."""
    b, c, n = x.shape
    k = idx.shape[2]
    flat = idx.reshape(b, 1, n * k).expand(b, c, n * k)
    return torch.gather(x, 2, flat).reshape(b, c, n, k)


def reference_edge_features(x: Tensor, idx: Tensor) -> Tensor:
    """The textbook edge tensor [x_j - x_i, x_i] of shape (B, 2C, N, k)."""
    neighbours = gather(x, idx)
    centre = x.unsqueeze(3).expand_as(neighbours)
    return torch.cat([neighbours - centre, centre], dim=1)


class EdgeConv(nn.Module):
    """EdgeConv: 1x1 convs over edge features, batch norm, LeakyReLU 0.2, max over neighbours."""

    def __init__(self, in_channels: int, channels: list[int]) -> None:
        super().__init__()
        self.first = nn.Conv2d(2 * in_channels, channels[0], kernel_size=1, bias=False)
        self.first_bn = nn.BatchNorm2d(channels[0])
        layers: list[nn.Module] = []
        prev = channels[0]
        for ch in channels[1:]:
            layers += [nn.Conv2d(prev, ch, kernel_size=1, bias=False), nn.BatchNorm2d(ch), nn.LeakyReLU(0.2)]
            prev = ch
        self.rest = nn.Sequential(*layers)
        self.in_channels = in_channels

    def forward(self, x: Tensor, idx: Tensor) -> Tensor:
        w = self.first.weight.squeeze(3).squeeze(2)
        w_neighbour = w[:, : self.in_channels]
        w_centre = w[:, self.in_channels :] - w_neighbour
        proj_neighbour = torch.matmul(w_neighbour, x)  # (B, C', N)
        proj_centre = torch.matmul(w_centre, x)
        edge = gather(proj_neighbour, idx) + proj_centre.unsqueeze(3)
        h = nn.functional.leaky_relu(self.first_bn(edge), 0.2)
        h = self.rest(h)
        return h.max(dim=-1).values

    def forward_reference(self, x: Tensor, idx: Tensor) -> Tensor:
        """The same layer computed on the materialised edge tensor (tests and benchmarks)."""
        h = nn.functional.leaky_relu(self.first_bn(self.first(reference_edge_features(x, idx))), 0.2)
        return self.rest(h).max(dim=-1).values
