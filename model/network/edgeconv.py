"""Graph building blocks of DGCNN: k-NN in feature space, neighbour gathering, EdgeConv.

Written for a two-core CPU, where the textbook DGCNN spends most of its time moving memory
rather than multiplying (see reports/performance.md, produced by bench/performance.py):

- EdgeConv's first layer is linear in the edge feature [x_j - x_i, x_i], so
  W [x_j - x_i, x_i] = W_a x_j + (W_b - W_a) x_i: every point is projected once and the
  projections are gathered, instead of materialising and multiplying a (2C, N, k) tensor.
  In eval mode the batch norm after it is folded into the two projections as well.
- In eval mode the projected features are point-major (B, N, C), so gathering a neighbour
  copies one contiguous row, and the max over neighbours is an element-wise max of contiguous
  (N, C) slices (``amax``, which also skips the arg-max indices). Training keeps the
  channel-major (B, C, k, N) edge tensor that batch norm over edges needs.
- k-NN ranks j by 2 x_i.x_j - |x_j|^2 (the -|x_i|^2 term is the same along a row) in one
  matrix product of augmented features, and takes each row's k largest with the block-pruned
  selection of ``model.network.topk`` instead of ``torch.topk``, which partially sorts every row.

The weights keep the reference layout (one 1x1 conv over 2C channels), so checkpoints are
interchangeable with the textbook implementation, which ``forward_reference`` and
``reference_knn`` keep for the tests and the benchmark.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from model.network import topk as _topk  # noqa: F401  (registers torch.ops.graspseg.topk_indices)
from model.network.layers import PointwiseBlock, fold_batch_norm, run_reference


def knn_scores(x: Tensor) -> Tensor:
    """(B, C, N) features -> (B, N, N) scores whose row-wise order is nearest first.

    Ranks j by 2 x_i.x_j - |x_j|^2 (the -|x_i|^2 term is the same along a row), computed as one
    matrix product of augmented features [2 x_i, -1] . [x_j, |x_j|^2], so the (N, N) score
    matrix is written once and never read back for a broadcast subtraction.
    """
    sq = (x * x).sum(dim=1, keepdim=True)  # (B, 1, N)
    rows = torch.cat([2.0 * x, -torch.ones_like(sq)], dim=1).transpose(1, 2)  # (B, N, C + 1)
    cols = torch.cat([x, sq], dim=1)  # (B, C + 1, N)
    return torch.bmm(rows, cols)


def knn(x: Tensor, k: int) -> Tensor:
    """(B, C, N) features -> (B, N, k) indices of the k nearest, nearest (self) first."""
    return torch.ops.graspseg.topk_indices(knn_scores(x), k)


def gather(x: Tensor, idx: Tensor) -> Tensor:
    """(B, C, N) and (B, N, k) -> (B, C, k, N): each point's neighbours' features, neighbour-major."""
    b, c, n = x.shape
    k = idx.shape[2]
    flat = idx.transpose(1, 2).reshape(b, 1, k * n).expand(b, c, k * n)
    return torch.gather(x, 2, flat).view(b, c, k, n)


def reference_knn(x: Tensor, k: int) -> Tensor:
    """k-NN as the DGCNN reference code computes it: full pairwise distances, one top-k."""
    inner = -2.0 * torch.matmul(x.transpose(2, 1), x)
    xx = (x * x).sum(dim=1, keepdim=True)
    return (-xx - inner - xx.transpose(2, 1)).topk(k=k, dim=-1).indices


def reference_edge_features(x: Tensor, idx: Tensor) -> Tensor:
    """The textbook edge tensor [x_j - x_i, x_i] of shape (B, 2C, N, k), built as the reference
    code builds it: flat row indexing of point-major features, then a permuted copy."""
    b, c, n = x.shape
    k = idx.shape[2]
    flat = (idx + torch.arange(b).view(-1, 1, 1) * n).view(-1)
    points = x.transpose(2, 1).contiguous()
    neighbours = points.view(b * n, c)[flat, :].view(b, n, k, c)
    centre = points.view(b, n, 1, c).repeat(1, 1, k, 1)
    return torch.cat([neighbours - centre, centre], dim=3).permute(0, 3, 1, 2).contiguous()


NEIGHBOUR_CHUNK = 5  # neighbour slots per step of the eval-mode EdgeConv


def _slot_rows(idx: Tensor) -> Tensor:
    """(B, N, k) neighbour indices -> (B, k, N) rows of the flattened (B x N, C) point-major
    features: slot-major, so a chunk of slots is one contiguous run of row numbers."""
    b, n, _ = idx.shape
    offsets = (torch.arange(b, device=idx.device) * n).view(b, 1, 1)
    return (idx + offsets).transpose(1, 2).contiguous()


def max_gathered(x: Tensor, idx: Tensor, chunk: int = NEIGHBOUR_CHUNK) -> Tensor:
    """(B, N, C) point-major features, (B, N, k) -> (B, N, C): the max of each point's neighbours'.

    Point-major, so gathering a neighbour copies one contiguous row of C floats (``index_select``)
    where the channel-major ``torch.gather`` reads C scattered floats, one per channel; and
    ``NEIGHBOUR_CHUNK`` slots at a time with a running max, so a chunk's rows stay in cache where
    the whole (B, k, N, C) tensor would not. The blocks are bound by memory rather than
    arithmetic, most of all on one core, which is what each of two forwards side by side gets
    (bench/performance.py times the whole network both ways)."""
    b, n, c = x.shape
    rows, flat = _slot_rows(idx), x.reshape(b * n, c)
    out = torch.empty(0)
    for start in range(0, idx.shape[2], chunk):
        width = min(chunk, idx.shape[2] - start)
        y = flat.index_select(0, rows[:, start : start + width].reshape(-1)).view(b, width, n, c).amax(dim=1)
        out = y if start == 0 else torch.maximum(out, y)
    return out


def max_edge_layer(neighbour: Tensor, centre: Tensor, idx: Tensor, weight: Tensor, chunk: int = NEIGHBOUR_CHUNK) -> Tensor:
    """max over neighbours j of ``leaky_relu(neighbour_j + centre) @ weight.T``, point-major
    (B, N, C) in and (B, N, O) out: EdgeConv's second layer before its bias and activation (both
    commute with the max), gathered and chunked as ``max_gathered``."""
    b, n, c = neighbour.shape
    rows, flat, wt = _slot_rows(idx), neighbour.reshape(b * n, c), weight.t()
    out = torch.empty(0)
    for start in range(0, idx.shape[2], chunk):
        width = min(chunk, idx.shape[2] - start)
        h = flat.index_select(0, rows[:, start : start + width].reshape(-1)).view(b, width, n, c).add_(centre.unsqueeze(1))
        h = nn.functional.leaky_relu(h, 0.2, inplace=True)
        y = torch.matmul(h.view(b, width * n, c), wt).view(b, width, n, weight.shape[0]).amax(dim=1)
        out = y if start == 0 else torch.maximum(out, y)
    return out


class EdgeConv(nn.Module):
    """EdgeConv: 1x1 convs over edge features, batch norm, LeakyReLU 0.2, max over neighbours."""

    # a constant to TorchScript, so a one-layer block never compiles the second layer's branch
    __constants__ = ["single_layer"]

    def __init__(self, in_channels: int, channels: list[int]) -> None:
        super().__init__()
        self.first = nn.Conv2d(2 * in_channels, channels[0], kernel_size=1, bias=False)
        self.first_bn = nn.BatchNorm2d(channels[0])
        if len(channels) > 2:
            raise ValueError("EdgeConv here has one or two layers (all DGCNN blocks do)")
        # stored as ``rest`` (a Sequential of conv, bn, act) for the reference checkpoint layout
        self.rest: nn.Module = PointwiseBlock(channels[0], channels[1], dims=2) if len(channels) == 2 else nn.Identity()
        self.in_channels = in_channels
        self.eps = float(self.first_bn.eps)
        self.single_layer = len(channels) == 1

    def forward(self, x: Tensor, idx: Tensor) -> Tensor:
        w = self.first.weight.squeeze(3).squeeze(2)
        w_neighbour = w[:, : self.in_channels]
        w_centre = w[:, self.in_channels :] - w_neighbour
        if self.training:
            edge = gather(torch.matmul(w_neighbour, x), idx) + torch.matmul(w_centre, x).unsqueeze(2)
            h = nn.functional.leaky_relu(self.first_bn(edge), 0.2)
            return self.rest(h).amax(dim=2)
        bn = self.first_bn
        scale, shift = fold_batch_norm(bn.weight, bn.bias, bn.running_mean, bn.running_var, self.eps)
        # point-major (B, N, C') projections: see ``max_gathered``
        points = x.transpose(1, 2)
        proj_neighbour = torch.matmul(points, (w_neighbour * scale.unsqueeze(1)).t())
        proj_centre = torch.matmul(points, (w_centre * scale.unsqueeze(1)).t()).add_(shift)
        # LeakyReLU is increasing, so the max over neighbours is taken before the last activation.
        if self.single_layer:
            out = max_gathered(proj_neighbour, idx).add_(proj_centre)
        else:
            w2, b2 = self.rest.folded()
            out = max_edge_layer(proj_neighbour, proj_centre, idx, w2).add_(b2.squeeze(1))
        return nn.functional.leaky_relu(out, 0.2, inplace=True).transpose(1, 2).contiguous()

    def forward_reference(self, x: Tensor, idx: Tensor) -> Tensor:
        """The same layer computed on the materialised edge tensor (tests and benchmarks)."""
        h = nn.functional.leaky_relu(self.first_bn(self.first(reference_edge_features(x, idx))), 0.2)
        return run_reference(self.rest, h).max(dim=-1)[0]
