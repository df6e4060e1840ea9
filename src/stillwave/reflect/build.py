"""Building the reflection network and loading its weights (sha256-checked safetensors).

The shipped weights live in ``stillwave/weights/reflect_unet_colour.safetensors`` (the
colour-normalised network, docs/REFLECT.md), with a JSON beside them (sha256, size, network
widths, and the command and commit that trained them). Nothing is ever downloaded; a user may
point to other weights with ``--weights``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..provenance import sha256_file
from .net import NetConfig, ReflectionUNet

__all__ = ["WEIGHTS_DIR", "DEFAULT_WEIGHTS", "build_net", "load_net", "save_weights", "sha256_file"]

WEIGHTS_DIR = Path(__file__).resolve().parent.parent / "weights"
#: The shipped weights: the colour-normalised network (``NetConfig.norm_ref`` > 0), which sees
#: the photo divided by its water's mean colour and gives the texture back in the photo's colours.
DEFAULT_WEIGHTS = WEIGHTS_DIR / "reflect_unet_colour.safetensors"


def build_net(cfg: NetConfig | None = None) -> ReflectionUNet:
    """A freshly initialised network (training)."""
    return ReflectionUNet(cfg or NetConfig())


def _meta_path(weights: Path) -> Path:
    return weights.with_suffix(".json")


def save_weights(net: ReflectionUNet, path: str | Path, provenance: dict[str, Any]) -> dict[str, Any]:
    """Write the network's state as safetensors (float32) and its provenance JSON beside it."""
    from safetensors.torch import save_file

    from ..io import atomic_path, atomic_write_text

    path = Path(path)
    state = {k: v.detach().float().contiguous().clone() for k, v in net.state_dict().items() if v.is_floating_point()}
    with atomic_path(path) as tmp:
        save_file(state, str(tmp), metadata={"config": json.dumps(net.cfg.to_dict()), "format": "stillwave-reflect-unet-1"})
    meta = {
        "file": path.name,
        "sha256": sha256_file(path),
        "size_bytes": path.stat().st_size,
        "config": net.cfg.to_dict(),
        **provenance,
    }
    atomic_write_text(_meta_path(path), json.dumps(meta, indent=2) + "\n")
    return meta


def load_net(path: str | Path | None = None, *, check_sha256: bool = True) -> ReflectionUNet:
    """The network in eval mode with weights from ``path`` (default: the shipped weights).

    The file's sha256 must match its JSON (the shipped weights always have one; for a user's
    file without JSON the check is skipped only when ``check_sha256`` is False).
    """
    from safetensors import safe_open

    path = Path(path) if path is not None else DEFAULT_WEIGHTS
    if not path.is_file():
        if path == DEFAULT_WEIGHTS:
            raise InputError(
                f"the reflection network's weights are missing ({path}); reinstall stillwave or train them with "
                "`python -m stillwave_train.reflect.train`"
            )
        raise InputError(f"weights file not found: {path}")
    meta_p = _meta_path(path)
    if meta_p.is_file():
        try:
            meta = json.loads(meta_p.read_text(encoding="utf-8"))
        except json.JSONDecodeError as e:
            raise InputError(f"{meta_p} is damaged: {e}") from None
        want = meta.get("sha256")
        if check_sha256 and want and sha256_file(path) != want:
            raise InputError(f"weights {path} do not match the sha256 in {meta_p.name}: the file is damaged or was replaced")
    elif check_sha256:
        raise InputError(f"weights {path} have no {meta_p.name} with their sha256; pass --no-check to use them anyway")
    try:
        with safe_open(str(path), framework="pt") as f:
            md = f.metadata() or {}
            state = {k: f.get_tensor(k) for k in f.keys()}
    except Exception as e:  # safetensors raises its own error types
        raise InputError(f"cannot read weights {path}: {e}") from None
    try:
        cfg = NetConfig(**json.loads(md.get("config", "{}")))
    except (TypeError, json.JSONDecodeError) as e:
        raise InputError(f"weights {path} carry a network configuration this program does not know: {e}") from None
    net = ReflectionUNet(cfg)
    own = net.state_dict()
    for k, v in own.items():  # BatchNorm's integer counters are not stored
        if not v.is_floating_point() and k not in state:
            state[k] = v
    try:
        net.load_state_dict(state, strict=True)
    except RuntimeError as e:
        raise InputError(f"weights {path} do not fit the reflection network: {str(e).splitlines()[0]}") from None
    return net.eval()
