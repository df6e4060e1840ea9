"""DISTS as implemented here against the published code (DISTS-pytorch's DISTS_pt.py), run with a
stand-in torchvision that hands it the same VGG16 layers."""

import importlib.util
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import torch

from stillwave.fit import dists as dm
from stillwave.fit.dists import DISTS, IMAGENET_VGG16_FILE, load_backbone

torch.set_num_threads(2)


@pytest.fixture(scope="module")
def hed():
    return load_backbone("hed")


def _features_module(backbone):
    """torchvision's vgg16().features layout (conv/relu/maxpool) holding the backbone's layers.

    For HED (BGR input) the first conv's input channels are flipped, so it reads RGB.
    """
    layers, i = [], 0
    for s, n in enumerate(dm._STAGE_CONVS):
        if s:
            layers.append(torch.nn.MaxPool2d(2))
        for _ in range(n):
            w, b = backbone.weights[i]
            conv = torch.nn.Conv2d(w.shape[1], w.shape[0], 3, padding=1)
            conv.weight.data, conv.bias.data = w.clone(), b.clone()
            if i == 0 and backbone.name == "hed":
                conv.weight.data = w.flip(1).clone()
            layers += [conv, torch.nn.ReLU(inplace=True)]
            i += 1
    layers.append(torch.nn.MaxPool2d(2))
    return torch.nn.Sequential(*layers)


def _reference_dists(backbone):
    """Load DISTS_pt.py from the installed package with a stub torchvision; return a callable."""
    spec = importlib.util.find_spec("DISTS_pytorch")
    src = Path(list(spec.submodule_search_locations)[0]) / "DISTS_pt.py"
    tv = types.ModuleType("torchvision")
    tv.models = types.SimpleNamespace(vgg16=lambda pretrained=True: types.SimpleNamespace(features=_features_module(backbone)))
    tv.transforms = types.SimpleNamespace()
    saved = sys.modules.get("torchvision")
    sys.modules["torchvision"] = tv
    try:
        mod = types.ModuleType("dists_reference")
        exec(compile(src.read_text(), str(src), "exec"), mod.__dict__)
    finally:
        if saved is None:
            del sys.modules["torchvision"]
        else:
            sys.modules["torchvision"] = saved
    model = mod.DISTS(load_weights=False)
    alpha, beta = dm.dists_alpha_beta()
    model.alpha.data = alpha.view(1, -1, 1, 1)
    model.beta.data = beta.view(1, -1, 1, 1)

    if backbone.name == "hed":
        # HED's Caffe normalisation, 255 x - mean, written as the reference's (x - mean) / std
        model.mean.data = torch.tensor(dm._CAFFE_MEAN_BGR[::-1]).view(1, 3, 1, 1) / 255.0
        model.std.data = torch.full((1, 3, 1, 1), 1.0 / 255.0)

    def run(x_uint8, y_uint8):
        x = torch.from_numpy(x_uint8).permute(0, 3, 1, 2).float() / 255
        y = torch.from_numpy(y_uint8).permute(0, 3, 1, 2).float() / 255
        return model(x, y).detach().numpy()

    return run


def _pair(seed, n=2, size=64):
    rng = np.random.default_rng(seed)
    a = rng.integers(0, 256, (1, size, size, 3), dtype=np.uint8)
    b = np.clip(a.astype(int) + rng.integers(-60, 60, (n, size, size, 3)), 0, 255).astype(np.uint8)
    return a, b


def test_matches_published_code_on_hed_layers(hed):
    ref_img, cands = _pair(0)
    ours = DISTS(ref_img[0], hed)(cands)
    # the published code scores (x, y) per pair; its first feature set is the raw image, which we
    # keep in [0, 1] as it does, so only the VGG input differs and is made equal above
    ref = _reference_dists(hed)
    theirs = np.array([ref(c[None], ref_img)[()] for c in cands]).ravel()
    np.testing.assert_allclose(ours, theirs, rtol=1e-4, atol=1e-5)


def test_identity_zero_and_batch(hed):
    ref_img, cands = _pair(1, n=3, size=48)
    d = DISTS(ref_img[0], hed)
    assert abs(d(ref_img)[0]) < 1e-5
    one = np.array([d(c[None])[0] for c in cands])
    np.testing.assert_allclose(d(cands, batch=2), one, rtol=1e-5, atol=1e-6)
    assert np.all(one > 0.01)


def test_fewer_stages_and_size(hed):
    ref_img, cands = _pair(2, n=2, size=64)
    d = DISTS(ref_img[0], hed, stages=3, size=32)
    v = d(cands)
    assert v.shape == (2,) and np.all(np.isfinite(v))
    assert "stages 1-3" in d.name and "HED" in d.name
    with pytest.raises(ValueError):
        DISTS(ref_img[0], hed, stages=0)


def test_true_dists_path_uses_local_imagenet_file(hed, tmp_path, monkeypatch):
    # a torchvision-layout state dict that we build ourselves (HED's layers under torchvision's keys)
    sd = {}
    for i, (w, b) in zip(dm._TV_CONV_INDEX, hed.weights):
        sd[f"features.{i}.weight"], sd[f"features.{i}.bias"] = w.half(), b.half()
    f = tmp_path / IMAGENET_VGG16_FILE
    torch.save(sd, f)
    monkeypatch.setenv("STILLWAVE_VGG16", str(f))
    bb = load_backbone("auto")
    assert bb.name == "imagenet" and bb.source == str(f)
    ref_img, cands = _pair(3, n=2, size=48)
    d = DISTS(ref_img[0], bb)
    assert d.name == "DISTS"
    ref = _reference_dists(bb)
    theirs = np.array([ref(c[None], ref_img)[()] for c in cands]).ravel()
    np.testing.assert_allclose(d(cands), theirs, rtol=1e-4, atol=1e-5)


def test_imagenet_forced_without_file(monkeypatch, tmp_path):
    from stillwave.errors import StillwaveError

    monkeypatch.delenv("STILLWAVE_VGG16", raising=False)
    monkeypatch.setenv("TORCH_HOME", str(tmp_path))
    with pytest.raises(StillwaveError, match="ImageNet VGG16"):
        load_backbone("imagenet")
    assert load_backbone("auto").name == "hed"


def test_bad_checkpoint(tmp_path):
    f = tmp_path / "x.pth"
    torch.save({"features.0.weight": torch.zeros(1)}, f)
    with pytest.raises(ValueError, match="VGG16"):
        dm._load_imagenet(f)


def test_bf16_is_close_to_fp32(hed):
    from stillwave.fit.dists import bf16_supported

    ref_img, cands = _pair(4, n=3, size=64)
    exact = DISTS(ref_img[0], hed)(cands)
    d = DISTS(ref_img[0], hed, precision="bf16")
    assert d.precision == "bf16" and d.name.endswith("[bf16]")
    np.testing.assert_allclose(d(cands), exact, atol=3e-3)
    assert abs(d(ref_img)[0]) < 1e-4
    auto = DISTS(ref_img[0], hed, precision="auto")
    assert auto.precision == ("bf16" if bf16_supported() else "fp32")
    with pytest.raises(ValueError):
        DISTS(ref_img[0], hed, precision="fp16")
