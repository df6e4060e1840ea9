"""Construction of the segmentation networks and their weights (a dict of named builders).

Weights are read only from the repository (or a file the user names), with safetensors,
after checking their sha256. Nothing is ever downloaded.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch

from ..errors import InputError
from ..provenance import sha256_file as _sha256
from .mosaic import MosaicWaterNet

__all__ = ["WEIGHTS_DIR", "WATER_WEIGHTS", "build_water", "build_random_water", "BUILDERS",
           "load_water_state", "save_water_weights", "water_net_for", "ARCHITECTURES"]

#: The water networks a weights file can hold, by the prefix of its parameter names.
ARCHITECTURES = {"mosaic.": MosaicWaterNet}


def water_net_for(sd: dict, source="weights"):
    """An empty water network of the architecture whose parameter names `sd` holds."""
    for prefix, cls in ARCHITECTURES.items():
        if sd and all(k.startswith(prefix) for k in sd):
            return cls()
    raise InputError(f"segmentation {source} hold no known network (parameter names start with "
                     f"{sorted({k.split('.')[0] for k in sd})[:4]}; expected one of {sorted(ARCHITECTURES)})")

WEIGHTS_DIR = Path(__file__).resolve().parent.parent / "weights"
#: The shipped, fine-tuned water model and its provenance record (sha256, command, commit).
WATER_WEIGHTS = WEIGHTS_DIR / "segment_water.safetensors"
WATER_RECORD = WEIGHTS_DIR / "segment_water.json"


def build_random_water(seed: int = 0, arch: str = "mosaic"):
    """Random initialisation, deterministic in `seed` (tests); arch: one of ARCHITECTURES."""
    g = torch.Generator().manual_seed(seed)
    net = ARCHITECTURES[arch.rstrip(".") + "."]()
    with torch.no_grad():
        for p in net.parameters():
            fan = max(1, p[0].numel()) if p.ndim > 1 else 1
            p.copy_(torch.randn(p.shape, generator=g) * (1.0 / fan) ** 0.5 if p.ndim > 1 else torch.zeros(p.shape))
    return net.eval()


def load_water_state(path: str | Path, *, sha256: str | None = None) -> dict[str, torch.Tensor]:
    from safetensors.torch import load_file

    path = Path(path)
    if not path.is_file():
        raise InputError(f"segmentation weights not found: {path}")
    if sha256 is not None and _sha256(path) != sha256:
        raise InputError(f"segmentation weights {path} do not match their recorded sha256; the file is damaged")
    try:
        sd = load_file(str(path))
    except Exception as e:  # safetensors raises several types for a bad header
        raise InputError(f"cannot read segmentation weights {path}: {e}") from None
    return {k: v.float() for k, v in sd.items()}


def build_water(weights: str | Path | None = None):
    """The shipped water model (default) or a user's own safetensors file of one of the
    ARCHITECTURES (MosaicWaterNet), told by its names."""
    if weights is None:
        if not WATER_WEIGHTS.is_file() or not WATER_RECORD.is_file():
            raise InputError(f"the shipped segmentation weights are missing ({WATER_WEIGHTS}); reinstall stillwave or pass --mask")
        rec = json.loads(WATER_RECORD.read_text(encoding="utf-8"))
        sd = load_water_state(WATER_WEIGHTS, sha256=rec["sha256"])
    else:
        sd = load_water_state(weights)
    net = water_net_for(sd, str(weights or WATER_WEIGHTS))
    try:
        net.load_state_dict(sd)
    except RuntimeError as e:
        raise InputError(f"segmentation weights {weights or WATER_WEIGHTS} do not fit the network: {str(e)[:200]}") from None
    return net.eval()


def save_water_weights(net, path: str | Path, *, half: bool = True) -> str:
    """Write `net`'s weights as safetensors (float16 by default, to stay a few MB); -> sha256."""
    from safetensors.torch import save_file

    from ..io import atomic_path

    sd = {k: (v.detach().half() if half else v.detach().float()).contiguous() for k, v in net.state_dict().items()}
    with atomic_path(path) as tmp:
        save_file(sd, str(tmp))
    return _sha256(Path(path))


BUILDERS = {
    "water": build_water,
    "random": build_random_water,
}
