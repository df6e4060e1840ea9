"""The network of the supplemental, layer for layer, and the loss of §3."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from stillwave.reflect.net import LAMBDA_NON_WATER, NetConfig, ReflectionUNet, ResidualBlock, masked_l1


def test_shapes_at_224():
    net = ReflectionUNet().eval()
    feats = {}
    for name in ("enc1", "enc2", "enc3", "enc4", "res_out", "dec3", "dec2"):
        getattr(net, name).register_forward_hook(lambda m, i, o, name=name: feats.__setitem__(name, tuple(o.shape)))
    with torch.no_grad():
        y = net(torch.rand(2, 3, 224, 224))
    c = net.cfg
    assert tuple(y.shape) == (2, 3, 224, 224)
    assert feats["enc1"] == (2, c.c1, 224, 224)
    assert feats["enc2"] == (2, c.c2, 112, 112)
    assert feats["enc3"] == (2, c.c3, 56, 56)
    assert feats["enc4"] == (2, c.c4, 28, 28)
    assert feats["res_out"] == (2, c.c4, 28, 28)
    assert feats["dec3"] == (2, c.c3, 56, 56)
    assert feats["dec2"] == (2, c.c2, 112, 112)


def _convs(m: nn.Module) -> list[nn.Conv2d]:
    return [x for x in m.modules() if isinstance(x, nn.Conv2d)]


def test_layers_follow_the_supplemental():
    net = ReflectionUNet()
    enc = [_convs(net.enc1)[0], _convs(net.enc2)[0], _convs(net.enc3)[0], net.enc4]
    assert [c.kernel_size[0] for c in enc] == [3, 7, 3, 3]
    assert [c.stride[0] for c in enc] == [1, 2, 2, 2]
    # each but the last encoder convolution is followed by BN and ReLU
    for block in (net.enc1, net.enc2, net.enc3):
        assert [type(x) for x in block] == [nn.Conv2d, nn.BatchNorm2d, nn.ReLU]
    assert isinstance(net.enc4, nn.Conv2d)
    assert len(net.res) == 5 and all(isinstance(b, ResidualBlock) for b in net.res)
    assert [type(x) for x in net.res_out] == [nn.BatchNorm2d, nn.ReLU]
    for block in (net.dec3, net.dec2):
        assert [type(x) for x in block] == [nn.Conv2d, nn.BatchNorm2d, nn.ReLU]
    assert [c.kernel_size[0] for c in _convs(net.dec1)] == [1, 3, 1]
    assert all(c.stride[0] == 1 for c in _convs(net.dec1) + _convs(net.dec2) + _convs(net.dec3))
    # skip connections: the decoders take the concatenated encoder features
    c = net.cfg
    assert _convs(net.dec3)[0].in_channels == c.c4 + c.c3
    assert _convs(net.dec2)[0].in_channels == c.c3 + c.c2
    assert _convs(net.dec1)[0].in_channels == c.c2 + c.c1
    assert _convs(net.dec1)[-1].out_channels == 3


def test_residual_block_is_identity_plus_branch():
    b = ResidualBlock(8).eval()
    for conv in (b.conv1, b.conv2):
        nn.init.zeros_(conv.weight)
    x = torch.randn(1, 8, 16, 16)
    assert torch.equal(b(x), x)


@pytest.mark.parametrize("shape", [(1, 4, 224, 224), (3, 224, 224), (1, 3, 100, 224)])
def test_bad_input_raises(shape):
    with pytest.raises(ValueError):
        ReflectionUNet()(torch.zeros(shape))


def test_other_sizes_and_config():
    net = ReflectionUNet(NetConfig(8, 8, 8, 8, n_res=5)).eval()
    with torch.no_grad():
        assert net(torch.zeros(1, 3, 64, 128)).shape == (1, 3, 64, 128)


def test_masked_l1_reference_values():
    assert LAMBDA_NON_WATER == 0.1
    pred = torch.zeros(1, 3, 2, 2)
    tgt = torch.ones(1, 3, 2, 2)
    m = torch.tensor([[[[1.0, 0.0], [0.5, 0.0]]]])
    # weights 1, 0.1, 0.55, 0.1 on an error of 1 -> mean 0.4375
    assert masked_l1(pred, tgt, m).item() == pytest.approx(0.4375)
    assert masked_l1(pred, tgt, torch.ones(1, 1, 2, 2)).item() == pytest.approx(1.0)
    assert masked_l1(pred, tgt, torch.zeros(1, 1, 2, 2)).item() == pytest.approx(0.1)
    with pytest.raises(ValueError):
        masked_l1(pred, tgt[:, :, :1], m)
