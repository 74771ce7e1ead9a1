"""The one place that turns a config's ``architecture`` into a network.

Every architecture takes the same inputs and gives (B, 12, N) scores, so training, export,
evaluation, the report and the service never branch on which network they hold.
"""

from __future__ import annotations

from torch import nn

from model.network.dgcnn import DGCNNPartSeg
from model.network.pointnet import PointNetPartSeg
from model.network.pointnet2 import PointNet2PartSeg

ARCHITECTURES: dict[str, type[nn.Module]] = {"dgcnn": DGCNNPartSeg, "pointnet": PointNetPartSeg, "pointnet2": PointNet2PartSeg}


def build_network(config: dict) -> nn.Module:
    """A fresh network for a training config (``architecture`` defaults to the DGCNN)."""
    name = config.get("architecture", "dgcnn")
    if name not in ARCHITECTURES:
        raise ValueError(f"unknown architecture {name!r} in {config.get('config_file', 'the config')}: use one of {sorted(ARCHITECTURES)}")
    return ARCHITECTURES[name](k=config["k"], dropout=config.get("dropout", 0.5), **config.get("network", {}))
