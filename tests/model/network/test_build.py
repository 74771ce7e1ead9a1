import pytest

from model.network.build import ARCHITECTURES, build_network
from model.network.dgcnn import DGCNNPartSeg
from model.network.pointnet2 import PointNet2PartSeg


def test_default_is_the_dgcnn_and_network_options_pass_through():
    assert isinstance(build_network({"k": 20}), DGCNNPartSeg)
    net = build_network({"k": 10, "architecture": "pointnet2", "network": {"npoints": [16, 4]}})
    assert isinstance(net, PointNet2PartSeg) and net.k == 10 and net.sa1.npoint == 16
    assert set(ARCHITECTURES) == {"dgcnn", "pointnet", "pointnet2"}


def test_unknown_architecture_says_what_exists():
    with pytest.raises(ValueError, match="pointnet2"):
        build_network({"k": 20, "architecture": "transformer"})
