"""PointNet++ part segmentation, single-scale grouping (Qi et al. 2017), the second baseline.

Pure PyTorch so that it runs on the CPU and exports to TorchScript without compiled
extensions: farthest-point sampling is a loop of tensor ops, ball query takes the first
``nsample`` points inside the radius in index order (as the CUDA kernel does) by a top-k over
masked indices. Layer sizes are the published SSG part-segmentation ones (SA 512/0.2/32,
128/0.4/64, group-all; FP 256-256, 256-128, 128-128-128 with the one-hot class and the
coordinates joined at the last stage); the head is the shared one. Radii are in the
unit-sphere frame every cloud is normalised to. The transform-neighbour input is ignored.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from model.classes import NUM_CLASSES, NUM_PARTS
from model.network.layers import conv2d_block, relu_conv1d_block, segmentation_head


def square_distance(a: Tensor, b: Tensor) -> Tensor:
    """(B, S, 3) and (B, N, 3) -> (B, S, N) squared distances."""
    return (a * a).sum(-1, keepdim=True) - 2.0 * torch.matmul(a, b.transpose(1, 2)) + (b * b).sum(-1).unsqueeze(1)


def farthest_point_sample(xyz: Tensor, npoint: int) -> Tensor:
    """(B, N, 3) -> (B, npoint) indices, starting from point 0 so that answers are repeatable."""
    b, n, _ = xyz.shape
    centroids = torch.zeros(b, npoint, dtype=torch.long, device=xyz.device)
    distance = torch.full((b, n), 1e10, dtype=xyz.dtype, device=xyz.device)
    farthest = torch.zeros(b, dtype=torch.long, device=xyz.device)
    batch = torch.arange(b, device=xyz.device)
    for i in range(npoint):
        centroids[:, i] = farthest
        centre = xyz[batch, farthest].unsqueeze(1)
        distance = torch.minimum(distance, ((xyz - centre) ** 2).sum(-1))
        farthest = distance.argmax(-1)
    return centroids


def ball_query(radius: float, nsample: int, xyz: Tensor, centres: Tensor) -> Tensor:
    """(B, N, 3), (B, S, 3) -> (B, S, nsample): the first points within ``radius``, padded
    with the first one found (the centre itself is always within)."""
    n = xyz.shape[1]
    d = square_distance(centres, xyz)
    idx = torch.arange(n, device=xyz.device).view(1, 1, n).expand_as(d)
    idx = torch.where(d > radius * radius, torch.full_like(idx, n), idx)
    idx = idx.topk(nsample, dim=-1, largest=False).values
    return torch.where(idx == n, idx[:, :, :1].expand_as(idx), idx)


def index_points(points: Tensor, idx: Tensor) -> Tensor:
    """(B, N, C) gathered by (B, S) or (B, S, K) indices -> (B, S, C) or (B, S, K, C)."""
    b = points.shape[0]
    flat = idx.reshape(b, -1)
    out = torch.gather(points, 1, flat.unsqueeze(-1).expand(-1, -1, points.shape[2]))
    return out.reshape(list(idx.shape) + [points.shape[2]])


class SetAbstraction(nn.Module):
    """Sample centres, group their ball neighbourhoods (coordinates relative to the centre),
    run a shared MLP and max-pool each group. ``npoint`` 0 groups the whole cloud."""

    def __init__(self, npoint: int, radius: float, nsample: int, in_channels: int, mlp: list[int]) -> None:
        super().__init__()
        self.npoint, self.radius, self.nsample = npoint, radius, nsample
        layers: list[nn.Module] = []
        prev = in_channels + 3
        for ch in mlp:
            layers.append(conv2d_block(prev, ch))
            prev = ch
        self.mlp = nn.Sequential(*layers)

    def forward(self, xyz: Tensor, features: Tensor) -> tuple[Tensor, Tensor]:
        """(B, N, 3), (B, N, C) -> centres (B, S, 3), their features (B, S, C')."""
        if self.npoint == 0:
            centres = torch.zeros_like(xyz[:, :1])
            grouped = torch.cat([xyz, features], dim=-1).unsqueeze(1)  # (B, 1, N, 3 + C)
        else:
            npoint = min(self.npoint, xyz.shape[1])
            centres = index_points(xyz, farthest_point_sample(xyz, npoint))
            idx = ball_query(self.radius, min(self.nsample, xyz.shape[1]), xyz, centres)
            rel = index_points(xyz, idx) - centres.unsqueeze(2)
            grouped = torch.cat([rel, index_points(features, idx)], dim=-1)  # (B, S, K, 3 + C)
        h = self.mlp(grouped.permute(0, 3, 1, 2))  # (B, C', S, K)
        return centres, h.max(dim=-1).values.transpose(1, 2)


class FeaturePropagation(nn.Module):
    """Interpolate coarse features to the finer points (inverse-distance over the 3 nearest),
    join the finer level's own features, and run a per-point MLP."""

    def __init__(self, in_channels: int, mlp: list[int]) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        prev = in_channels
        for ch in mlp:
            layers.append(relu_conv1d_block(prev, ch))
            prev = ch
        self.mlp = nn.Sequential(*layers)

    def forward(self, fine_xyz: Tensor, coarse_xyz: Tensor, fine_features: Tensor, coarse_features: Tensor) -> Tensor:
        """-> (B, N_fine, C') features."""
        n = fine_xyz.shape[1]
        if coarse_xyz.shape[1] == 1:
            interpolated = coarse_features.expand(-1, n, -1)
        else:
            d = square_distance(fine_xyz, coarse_xyz)
            nearest = min(3, coarse_xyz.shape[1])
            dist, idx = d.topk(nearest, dim=-1, largest=False)
            w = 1.0 / (dist.clamp_min(0.0) + 1e-8)
            w = w / w.sum(-1, keepdim=True)
            interpolated = (index_points(coarse_features, idx) * w.unsqueeze(-1)).sum(2)
        h = torch.cat([fine_features, interpolated], dim=-1).transpose(1, 2)
        return self.mlp(h).transpose(1, 2)


class PointNet2PartSeg(nn.Module):
    """(points (B, 3, N), class ids (B,), ignored neighbours (B, N, k)) -> (B, 12, N) scores."""

    def __init__(
        self,
        k: int = 20,
        dropout: float = 0.5,
        npoints: tuple[int, int] = (512, 128),
        radii: tuple[float, float] = (0.2, 0.4),
        nsamples: tuple[int, int] = (32, 64),
    ) -> None:
        super().__init__()
        self.k = k
        self.num_classes = NUM_CLASSES
        self.sa1 = SetAbstraction(npoints[0], radii[0], nsamples[0], 3, [64, 64, 128])
        self.sa2 = SetAbstraction(npoints[1], radii[1], nsamples[1], 128, [128, 128, 256])
        self.sa3 = SetAbstraction(0, 0.0, 0, 256, [256, 512, 1024])
        self.fp3 = FeaturePropagation(256 + 1024, [256, 256])
        self.fp2 = FeaturePropagation(128 + 256, [256, 128])
        self.fp1 = FeaturePropagation(NUM_CLASSES + 3 + 3 + 128, [128, 128, 128])
        self.head = segmentation_head(128, NUM_PARTS, dropout)

    def forward(self, points: Tensor, class_ids: Tensor, transform_idx: Tensor) -> Tensor:
        xyz = points.transpose(1, 2).contiguous()  # (B, N, 3)
        n = xyz.shape[1]
        xyz1, f1 = self.sa1(xyz, xyz)
        xyz2, f2 = self.sa2(xyz1, f1)
        xyz3, f3 = self.sa3(xyz2, f2)
        f2 = self.fp3(xyz2, xyz3, f2, f3)
        f1 = self.fp2(xyz1, xyz2, f1, f2)
        one_hot = nn.functional.one_hot(class_ids.long(), self.num_classes).to(points.dtype).unsqueeze(1).expand(-1, n, -1)
        f0 = self.fp1(xyz, xyz1, torch.cat([one_hot, xyz, xyz], dim=-1), f1)
        return self.head(f0.transpose(1, 2))
