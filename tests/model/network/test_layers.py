import torch

from model.network.layers import PointwiseBlock, run_reference, segmentation_head


def _trained(block, shape):
    block.train()
    with torch.no_grad():
        for _ in range(3):
            block(torch.randn(*shape) * 3 - 1)
    return block.eval()


def test_folded_block_equals_conv_bn_activation():
    torch.manual_seed(0)
    for dims, relu, shape in ((1, False, (2, 7, 50)), (2, True, (2, 7, 5, 50)), (2, False, (3, 7, 4, 9))):
        block = _trained(PointwiseBlock(7, 11, dims=dims, relu=relu), shape)
        x = torch.randn(*shape)
        out = block(x)
        assert out.shape == (shape[0], 11, *shape[2:])
        assert (out - block.forward_reference(x)).abs().max() < 1e-5


def test_checkpoint_layout_is_a_plain_sequential():
    keys = set(PointwiseBlock(3, 4).state_dict())
    assert {"0.weight", "1.weight", "1.bias", "1.running_mean", "1.running_var"} <= keys


def test_run_reference_walks_a_head():
    torch.manual_seed(1)
    head = segmentation_head(16, 12, 0.5)
    _trained(head, (2, 16, 40))
    x = torch.randn(2, 16, 40)
    assert (head(x) - run_reference(head, x)).abs().max() < 1e-5
