"""The textbook DGCNN forward on the same weights: the yardstick for the fast one.

As in the DGCNN reference code: every EdgeConv materialises the (B, 2C, N, k) edge tensor
[x_j - x_i, x_i] and convolves it, k-NN takes one top-k of the full distance matrix, and
convolution, batch norm and activation run as separate modules, in eager mode. The benchmark times it against the
served network, and the tests hold the two to the same scores.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from model.network.dgcnn import DGCNNPartSeg
from model.network.edgeconv import reference_knn
from model.network.layers import run_reference


def reference_forward(model: DGCNNPartSeg, points: Tensor, class_ids: Tensor, transform_idx: Tensor) -> Tensor:
    """(B, 3, N), (B,), (B, N, k) -> (B, 12, N) scores, computed the reference way."""
    n = points.shape[2]
    st = model.transform
    h = run_reference(st.lift, st.edge.forward_reference(points, transform_idx)).max(dim=-1)[0]
    x = torch.bmm(st.out(st.fc(h)).view(-1, 3, 3), points)
    x1 = model.edge1.forward_reference(x, reference_knn(x, model.k))
    x2 = model.edge2.forward_reference(x1, reference_knn(x1, model.k))
    x3 = model.edge3.forward_reference(x2, reference_knn(x2, model.k))
    local = torch.cat([x1, x2, x3], dim=1)
    global_feat = run_reference(model.lift, local).max(dim=-1, keepdim=True)[0]
    one_hot = nn.functional.one_hot(class_ids.long(), model.num_classes).to(points.dtype).unsqueeze(2)
    joined = torch.cat([global_feat, run_reference(model.class_embed, one_hot)], dim=1).expand(-1, -1, n)
    return run_reference(model.head, torch.cat([joined, local], dim=1))
