"""The reflection-texture network: a UNet with residual blocks (paper §3; supplemental
"Details of texture image generation network").

Plain ``nn.Module``s, no I/O: construction with weights is in :mod:`.build`, the
numpy-in/numpy-out predictor in :mod:`.infer`, the loss and training loop in :mod:`.train`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

__all__ = [
    "NetConfig",
    "ReflectionUNet",
    "ResidualBlock",
    "fuse_batchnorm",
    "masked_l1",
    "water_mean",
    "normalise_pair",
    "NORM_REF",
]

#: The paper's weight of the loss on pixels outside the water (§3, "Loss evaluation").
LAMBDA_NON_WATER = 0.1


@dataclass(frozen=True)
class NetConfig:
    """Channel widths; the paper gives the layers but not their widths (chosen for 2 CPU cores)."""

    c1: int = 16
    """channels after the 3×3 stride-1 input convolution (full resolution)"""
    c2: int = 32
    """channels after the 7×7 stride-2 convolution (1/2 resolution)"""
    c3: int = 48
    """channels after the first 3×3 stride-2 convolution (1/4 resolution)"""
    c4: int = 64
    """channels of the bottleneck (1/8 resolution) and its five residual blocks"""
    n_res: int = 5
    """number of residual blocks"""
    norm_ref: float = 0.0
    """0: the input and output are sRGB in [0, 1] (the first shipped weights). > 0: colour-
    normalised: the input is the photo divided per channel by its water's mean and multiplied
    by ``norm_ref``; the output, multiplied back by mean / norm_ref, is the texture up to one
    brightness gain, with the photo's colours (:func:`normalise_pair`, docs/REFLECT.md)"""

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def _cbr(cin: int, cout: int, k: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, k, stride=stride, padding=k // 2, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    )


class ResidualBlock(nn.Module):
    """Pre-activation residual block (He et al. 2016, "Identity mappings"): BN-ReLU-conv twice, plus the input.

    Pre-activation is what makes the supplemental's order consistent: the last encoder
    convolution has no BN/ReLU of its own and the blocks are followed by one BN and ReLU.
    """

    def __init__(self, c: int) -> None:
        super().__init__()
        self.bn1 = nn.BatchNorm2d(c)
        self.conv1 = nn.Conv2d(c, c, 3, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(c)
        self.conv2 = nn.Conv2d(c, c, 3, padding=1, bias=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.conv1(F.relu(self.bn1(x)))
        y = self.conv2(F.relu(self.bn2(y)))
        return x + y


class ReflectionUNet(nn.Module):
    """(B, 3, H, W) masked water patch in [0, 1] (sRGB) -> (B, 3, H, W) reflection texture.

    H and W must be multiples of 8 (three stride-2 stages); the paper's patches are 224×224.

    Encoder: 3×3/1, 7×7/2, 3×3/2 (each + BN + ReLU), 3×3/2 (bare). Five residual blocks, then
    BN + ReLU. Decoder: three ×2 bilinear upsamplings; after the first two, concatenation
    with the encoder feature of that resolution, 3×3 convolution, BN, ReLU; after the last,
    concatenation with the full-resolution feature and 1×1, 3×3, 1×1 convolutions (BN + ReLU
    between them, which the paper leaves implicit: without a non-linearity the three would
    collapse into one linear 3×3 filter). The output is linear; callers clamp to [0, 1].
    """

    def __init__(self, cfg: NetConfig | None = None) -> None:
        super().__init__()
        cfg = cfg or NetConfig()
        self.cfg = cfg
        self.enc1 = _cbr(3, cfg.c1, 3, 1)
        self.enc2 = _cbr(cfg.c1, cfg.c2, 7, 2)
        self.enc3 = _cbr(cfg.c2, cfg.c3, 3, 2)
        self.enc4 = nn.Conv2d(cfg.c3, cfg.c4, 3, stride=2, padding=1)
        self.res = nn.Sequential(*[ResidualBlock(cfg.c4) for _ in range(cfg.n_res)])
        self.res_out = nn.Sequential(nn.BatchNorm2d(cfg.c4), nn.ReLU(inplace=True))
        self.dec3 = _cbr(cfg.c4 + cfg.c3, cfg.c3, 3)
        self.dec2 = _cbr(cfg.c3 + cfg.c2, cfg.c2, 3)
        self.dec1 = nn.Sequential(
            _cbr(cfg.c2 + cfg.c1, cfg.c1, 1),
            _cbr(cfg.c1, cfg.c1, 3),
            nn.Conv2d(cfg.c1, 3, 1),
        )

    @staticmethod
    def _up(x: torch.Tensor) -> torch.Tensor:
        return F.interpolate(x, scale_factor=2.0, mode="bilinear", align_corners=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.ndim != 4 or x.shape[1] != 3:
            raise ValueError(f"ReflectionUNet: expected (B, 3, H, W), got {tuple(x.shape)}")
        if x.shape[2] % 8 or x.shape[3] % 8:
            raise ValueError(f"ReflectionUNet: H and W must be multiples of 8, got {tuple(x.shape[2:])}")
        e1 = self.enc1(x)
        e2 = self.enc2(e1)
        e3 = self.enc3(e2)
        b = self.res_out(self.res(self.enc4(e3)))
        d3 = self.dec3(torch.cat([self._up(b), e3], 1))
        d2 = self.dec2(torch.cat([self._up(d3), e2], 1))
        return self.dec1(torch.cat([self._up(d2), e1], 1))


def fuse_batchnorm(net: ReflectionUNet) -> ReflectionUNet:
    """An inference copy of ``net`` (eval mode) with every conv→BN pair folded into one conv.

    The same function, about a quarter less time on the CPU (the full-resolution BN passes are
    memory-bound). The pre-activation BNs of the residual blocks precede a ReLU and stay.
    """
    import copy

    from torch.nn.utils.fusion import fuse_conv_bn_eval

    out = copy.deepcopy(net).eval()
    for m in out.modules():
        if isinstance(m, nn.Sequential):
            for i in range(len(m) - 1):
                if isinstance(m[i], nn.Conv2d) and isinstance(m[i + 1], nn.BatchNorm2d):
                    m[i] = fuse_conv_bn_eval(m[i], m[i + 1])
                    m[i + 1] = nn.Identity()
    return out


def masked_l1(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor, lam: float = LAMBDA_NON_WATER) -> torch.Tensor:
    """The loss of paper §3: mean over pixels of (m + λ(1 − m))·|x − y|, averaged over channels.

    pred, target: (B, 3, H, W); mask: (B, 1, H, W) in [0, 1], 1 = water.
    """
    if pred.shape != target.shape or mask.shape[0] != pred.shape[0] or mask.shape[2:] != pred.shape[2:]:
        raise ValueError(f"masked_l1: shapes differ: {tuple(pred.shape)}, {tuple(target.shape)}, {tuple(mask.shape)}")
    w = mask + lam * (1.0 - mask)
    return (w * (pred - target).abs()).mean()


#: The colour-normalised network's reference mean (input water mean per channel).
NORM_REF = 0.3


def water_mean(x: np.ndarray, m: np.ndarray, floor: float = 1.0 / 255.0) -> np.ndarray:
    """(..., 3) per-channel mean of x (..., H, W, 3) weighted by the water mask m (..., H, W),
    floored so a black patch cannot divide by zero."""
    w = m[..., None]
    num = (x * w).sum(axis=(-3, -2))
    den = np.maximum(w.sum(axis=(-3, -2)), 1e-6)
    return np.maximum(num / den, floor)


def normalise_pair(
    x: np.ndarray, y: np.ndarray, m: np.ndarray, ref: float = NORM_REF, target_gain: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The colour-normalised training pair: (input, target, input's water mean).

    x, y: (..., H, W, 3) float in [0, 1] (rendered water, texture); m: (..., H, W) water mask.
    The input is divided per channel by its water's mean (times ``ref``); the target is
    divided per channel by its own water's mean and multiplied by the ratio of the two means'
    brightness (the channel averages). So the network keeps no colour cast of its own (the
    photo's colours come back when the prediction is multiplied by the input's mean / ref) and
    learns only the structure and one brightness gain; the water colour of the fit absorbs a
    per-channel gain anyway, and no colour can be told apart from the water's from one photo.

    ``target_gain`` > 0 replaces that brightness ratio by this constant: the target's water mean
    is then ``ref * target_gain`` in every channel. The normalised input carries no brightness,
    so the ratio (the water's darkening) cannot be predicted from it; under an L1 loss its
    error has one sign over the whole patch and drowns the structure's gradient. A constant
    leaves the loss nothing to learn but the structure (the fit's water colour absorbs the gain).
    """
    mx, my = water_mean(x, m), water_mean(y, m)
    xn = x * (ref / mx)[..., None, None, :] * m[..., None]
    if target_gain > 0:
        gain = np.full(mx.shape[:-1] + (1,), float(target_gain), np.float32)
    else:
        gain = my.mean(-1, keepdims=True) / mx.mean(-1, keepdims=True)
    yn = y * (ref / my * gain)[..., None, None, :]
    return xn.astype(np.float32), yn.astype(np.float32), mx
