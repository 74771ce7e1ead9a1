"""PointNet part segmentation (Qi et al. 2017), the paper's first baseline.

Same interface as the DGCNN so that training, export, evaluation and serving take either:
the transform-neighbour input is accepted and ignored, because PointNet has no neighbourhoods.
Sizes follow the published part-segmentation network (input and 128-d feature transforms,
per-point MLP 64-128-128-512, max-pooled global feature) except the last layer before pooling,
1024 wide rather than 2048, and the head, which is the DGCNN's so that the comparison is about
the encoders. The feature-transform orthogonality regulariser is left out (it needs a second
loss term the shared training loop does not have); it is reported to change part IoU by a few
tenths at most.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from model.classes import NUM_CLASSES, NUM_PARTS
from model.network.layers import relu_conv1d_block, segmentation_head


class TNet(nn.Module):
    """Predicts a (dim x dim) alignment of per-point features; starts as the identity."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.dim = dim
        self.features = nn.Sequential(relu_conv1d_block(dim, 64), relu_conv1d_block(64, 128), relu_conv1d_block(128, 1024))
        self.fc = nn.Sequential(
            nn.Linear(1024, 512, bias=False),
            nn.BatchNorm1d(512),
            nn.ReLU(),
            nn.Linear(512, 256, bias=False),
            nn.BatchNorm1d(256),
            nn.ReLU(),
        )
        self.out = nn.Linear(256, dim * dim)
        nn.init.zeros_(self.out.weight)
        with torch.no_grad():
            self.out.bias.copy_(torch.eye(dim).flatten())

    def forward(self, x: Tensor) -> Tensor:
        h = self.features(x).max(dim=-1).values
        return self.out(self.fc(h)).view(-1, self.dim, self.dim)


class PointNetPartSeg(nn.Module):
    """(points (B, 3, N), class ids (B,), ignored neighbours (B, N, k)) -> (B, 12, N) scores."""

    def __init__(self, k: int = 20, dropout: float = 0.5, global_channels: int = 1024) -> None:
        super().__init__()
        self.k = k
        self.num_classes = NUM_CLASSES
        self.input_transform = TNet(3)
        self.conv1 = relu_conv1d_block(3, 64)
        self.conv2 = relu_conv1d_block(64, 128)
        self.conv3 = relu_conv1d_block(128, 128)
        self.feature_transform = TNet(128)
        self.conv4 = relu_conv1d_block(128, 512)
        self.conv5 = relu_conv1d_block(512, global_channels)
        local_channels = 64 + 128 + 128 + 512 + global_channels
        self.head = segmentation_head(local_channels + global_channels + NUM_CLASSES, NUM_PARTS, dropout)

    def forward(self, points: Tensor, class_ids: Tensor, transform_idx: Tensor) -> Tensor:
        n = points.shape[2]
        x = torch.bmm(self.input_transform(points), points)
        x1 = self.conv1(x)
        x2 = self.conv2(x1)
        x3 = self.conv3(x2)
        x3t = torch.bmm(self.feature_transform(x3), x3)
        x4 = self.conv4(x3t)
        x5 = self.conv5(x4)
        global_feat = x5.max(dim=-1, keepdim=True).values
        one_hot = nn.functional.one_hot(class_ids.long(), self.num_classes).to(points.dtype).unsqueeze(2)
        joined = torch.cat([global_feat, one_hot], dim=1).expand(-1, -1, n)
        return self.head(torch.cat([x1, x2, x3t, x4, x5, joined], dim=1))
