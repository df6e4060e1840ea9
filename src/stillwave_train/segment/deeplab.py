"""DeepLabV3+ with a MobileNetV2 backbone (output stride 16), as in the public ADE20K model
(shared/models/deeplabv3_mnv2_ade20k_uint8.tflite, read by tflite_import).

Not the program's network (that is stillwave.segment.mosaic): the original ADE20K model is kept
here as a reference, bench/segment.py's baseline and the teacher that marks the water of the sky
photos of its held-out composites. The layer layout follows the TFLite graph exactly, with the
TF "SAME" convolutions and legacy bilinear resize of stillwave.segment.net.
"""

from __future__ import annotations

import torch
from torch import nn

from stillwave.segment.net import NUM_CLASSES, WATER_CLASSES, Conv, tf_resize_bilinear

__all__ = ["DeepLabV3MobileNetV2", "WaterNet"]

# (expansion, out channels, stride, dilation) of blocks 0..16; output stride 16, so the
# last stride-2 block of MobileNetV2 (13) runs at stride 1 and the blocks after it dilate.
_BLOCKS = (
    (1, 16, 1, 1),
    (6, 24, 2, 1), (6, 24, 1, 1),
    (6, 32, 2, 1), (6, 32, 1, 1), (6, 32, 1, 1),
    (6, 64, 2, 1), (6, 64, 1, 1), (6, 64, 1, 1), (6, 64, 1, 1),
    (6, 96, 1, 1), (6, 96, 1, 1), (6, 96, 1, 1),
    (6, 160, 1, 1), (6, 160, 1, 2), (6, 160, 1, 2),
    (6, 320, 1, 2),
)
#: Block whose depthwise output feeds the decoder (stride 4, 144 channels).
_LOW_LEVEL_BLOCK = 2


class InvertedResidual(nn.Module):
    def __init__(self, cin: int, expansion: int, cout: int, stride: int, dilation: int):
        super().__init__()
        mid = cin * expansion
        self.expand = Conv(cin, mid, 1, act="relu6") if expansion != 1 else None
        self.dw = Conv(mid, mid, 3, stride=stride, dilation=dilation, groups=mid, act="relu6")
        self.project = Conv(mid, cout, 1)
        self.residual = stride == 1 and cin == cout

    def forward(self, x: torch.Tensor, want_dw: bool = False):  # noqa: D102
        y = self.expand(x) if self.expand is not None else x
        d = self.dw(y)
        y = self.project(d)
        if self.residual:
            y = y + x
        return (y, d) if want_dw else y


class MobileNetV2(nn.Module):
    def __init__(self):
        super().__init__()
        self.stem = Conv(3, 32, 3, stride=2, act="relu6")
        blocks, cin = [], 32
        for e, c, s, d in _BLOCKS:
            blocks.append(InvertedResidual(cin, e, c, s, d))
            cin = c
        self.blocks = nn.ModuleList(blocks)

    def forward(self, x: torch.Tensor):
        """-> (stride-16 features (B, 320, H/16, W/16), low-level (B, 144, H/4, W/4))."""
        x = self.stem(x)
        low = None
        for i, b in enumerate(self.blocks):
            if i == _LOW_LEVEL_BLOCK:
                x, low = b(x, want_dw=True)
            else:
                x = b(x)
        return x, low


class ASPP(nn.Module):
    """The mobile DeepLab's ASPP: image pooling and a 1x1 branch (no atrous branches)."""

    def __init__(self):
        super().__init__()
        self.pool_conv = Conv(320, 256, 1, act="relu")
        self.conv0 = Conv(320, 256, 1, act="relu")
        self.project = Conv(512, 256, 1, act="relu")

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # noqa: D102
        p = self.pool_conv(x.mean(dim=(2, 3), keepdim=True)).expand(-1, -1, *x.shape[-2:])
        return self.project(torch.cat([p, self.conv0(x)], dim=1))


class Decoder(nn.Module):
    def __init__(self):
        super().__init__()
        self.feature_proj = Conv(144, 48, 1, act="relu")
        self.dw0 = Conv(304, 304, 3, groups=304, act="relu")
        self.pw0 = Conv(304, 256, 1, act="relu")
        self.dw1 = Conv(256, 256, 3, groups=256, act="relu")
        self.pw1 = Conv(256, 256, 1, act="relu")

    def forward(self, x: torch.Tensor, low: torch.Tensor) -> torch.Tensor:  # noqa: D102
        x = tf_resize_bilinear(x, low.shape[-2:])
        x = torch.cat([x, self.feature_proj(low)], dim=1)
        return self.pw1(self.dw1(self.pw0(self.dw0(x))))


class DeepLabV3MobileNetV2(nn.Module):
    """Input: (B, 3, H, W) float, RGB scaled as (pixel - 128) / 128. Output: class logits
    (B, 32, ceil(H/4), ceil(W/4)) at stride 4; `upsample` brings them to the input size."""

    def __init__(self, num_classes: int = NUM_CLASSES):
        super().__init__()
        self.backbone = MobileNetV2()
        self.aspp = ASPP()
        self.decoder = Decoder()
        self.classifier = Conv(256, num_classes, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # noqa: D102
        feats, low = self.backbone(x)
        return self.classifier(self.decoder(self.aspp(feats), low))

    @staticmethod
    def upsample(logits: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
        return tf_resize_bilinear(logits, size)


class WaterNet(nn.Module):
    """The water probability head on the ADE20K network: the water logit is the log-odds of
    the water classes under the 32-way softmax, logsumexp(l_water) - logsumexp(l_other).
    At initialisation this is exactly the ADE20K model's P(water or sea); fine-tuning
    trains the whole network through it. Output: (B, 1, ceil(H/4), ceil(W/4)) logits."""

    def __init__(self, water_classes: tuple[int, ...] = WATER_CLASSES):
        super().__init__()
        self.deeplab = DeepLabV3MobileNetV2()
        mask = torch.zeros(NUM_CLASSES, dtype=torch.bool)
        mask[list(water_classes)] = True
        self.register_buffer("water_mask", mask, persistent=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # noqa: D102
        logits = self.deeplab(x)
        if torch.onnx.is_in_onnx_export():
            # The same log-odds without boolean indexing (NonZero + Gather nodes in ONNX): the
            # excluded classes get -1e4 added, which exp() turns into exactly 0 in float32.
            bw = torch.where(self.water_mask, 0.0, -1e4).view(1, -1, 1, 1)
            bo = torch.where(self.water_mask, -1e4, 0.0).view(1, -1, 1, 1)
            return (logits + bw).logsumexp(1, keepdim=True) - (logits + bo).logsumexp(1, keepdim=True)
        w = logits[:, self.water_mask].logsumexp(1, keepdim=True)
        o = logits[:, ~self.water_mask].logsumexp(1, keepdim=True)
        return w - o

    def probability(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 3, H, W) normalised input -> (B, H, W) water probability at the input size."""
        return torch.sigmoid(tf_resize_bilinear(self(x), x.shape[-2:]))[:, 0]
