"""Shared per-point (and per-edge) MLP blocks: every network here is built from them.

``PointwiseBlock`` is a 1x1 convolution, batch norm and activation, stored exactly as
``nn.Sequential(conv, bn, act)`` so checkpoints keep the usual layout. In eval mode it folds
the batch norm into the weights and multiplies with ``matmul``: on two CPU cores the oneDNN
1x1 convolution is up to five times slower than the same product as a plain matrix multiply
for the (C, k x N) edge tensors (bench/performance.py measures the whole network).
"""

from __future__ import annotations

import torch
from torch import Tensor, nn


def fold_batch_norm(weight: Tensor, bias: Tensor, mean: Tensor | None, var: Tensor | None, eps: float) -> tuple[Tensor, Tensor]:
    """(scale, shift) of an eval-mode batch norm, y = scale * x + shift, per channel."""
    assert mean is not None and var is not None
    scale = weight / torch.sqrt(var + eps)
    return scale, bias - mean * scale


class PointwiseBlock(nn.Sequential):
    """1x1 conv (1-d over points or 2-d over edges), batch norm, activation."""

    def __init__(self, cin: int, cout: int, dims: int = 1, relu: bool = False) -> None:
        conv = (nn.Conv1d if dims == 1 else nn.Conv2d)(cin, cout, 1, bias=False)
        bn = nn.BatchNorm1d(cout) if dims == 1 else nn.BatchNorm2d(cout)
        super().__init__(conv, bn, nn.ReLU() if relu else nn.LeakyReLU(0.2))
        self.eps = float(bn.eps)
        self.negative_slope = 0.0 if relu else 0.2

    def folded(self) -> tuple[Tensor, Tensor]:
        """(cout, cin) weight and (cout, 1) bias of conv followed by eval-mode batch norm."""
        conv, bn = self[0], self[1]
        scale, shift = fold_batch_norm(bn.weight, bn.bias, bn.running_mean, bn.running_var, self.eps)
        return conv.weight.reshape(conv.weight.shape[0], -1) * scale.unsqueeze(1), shift.unsqueeze(1)

    def forward(self, x: Tensor) -> Tensor:
        if self.training:
            return self[2](self[1](self[0](x)))
        w, b = self.folded()
        shape = x.shape
        y = torch.matmul(w, x.reshape(shape[0], shape[1], -1)).add_(b)
        y = nn.functional.leaky_relu(y, self.negative_slope, inplace=True)
        return y.view([shape[0], w.shape[0]] + list(shape[2:]))

    def forward_reference(self, x: Tensor) -> Tensor:
        """Convolution, batch norm, activation as three separate modules (tests, benchmark)."""
        return self[2](self[1](self[0](x)))


def conv1d_block(cin: int, cout: int) -> PointwiseBlock:
    """Per-point layer with LeakyReLU 0.2 (the DGCNN reference's activation)."""
    return PointwiseBlock(cin, cout)


def conv2d_block(cin: int, cout: int) -> PointwiseBlock:
    """The same over grouped (B, C, S, K) tensors: PointNet++ local regions (ReLU)."""
    return PointwiseBlock(cin, cout, dims=2, relu=True)


def relu_conv1d_block(cin: int, cout: int) -> PointwiseBlock:
    """Per-point layer with ReLU, as PointNet and PointNet++ were published."""
    return PointwiseBlock(cin, cout, relu=True)


def segmentation_head(cin: int, parts: int, dropout: float) -> nn.Sequential:
    """256 - 256 - 128 - parts with dropout on the two 256 layers: one head for every method."""
    return nn.Sequential(
        conv1d_block(cin, 256),
        nn.Dropout(dropout),
        conv1d_block(256, 256),
        nn.Dropout(dropout),
        conv1d_block(256, 128),
        nn.Conv1d(128, parts, 1),
    )


def run_reference(module: nn.Module, x: Tensor) -> Tensor:
    """Run a block or a Sequential of blocks the unfused way (eager only)."""
    if isinstance(module, PointwiseBlock):
        return module.forward_reference(x)
    if isinstance(module, nn.Sequential):
        for layer in module:
            x = run_reference(layer, x)
        return x
    return module(x)
