"""`stillwave reflect DIR` writes reflection.png into the scene."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from stillwave.cli import main
from stillwave.reflect.build import save_weights
from stillwave.reflect.net import NetConfig, ReflectionUNet
from stillwave.scene import Scene, create_scene


@pytest.fixture
def scene_dir(tmp_path):
    rng = np.random.default_rng(0)
    photo = rng.integers(0, 255, (200, 320, 3), dtype=np.uint8)
    mask = np.zeros((200, 320), np.uint8)
    mask[110:] = 255
    Image.fromarray(photo).save(tmp_path / "p.png")
    Image.fromarray(mask).save(tmp_path / "m.png")
    create_scene(tmp_path / "p.png", tmp_path / "scene", mask_path=tmp_path / "m.png")
    return tmp_path / "scene"


@pytest.fixture
def small_weights(tmp_path):
    torch = pytest.importorskip("torch")
    torch.manual_seed(0)
    p = tmp_path / "w.safetensors"
    save_weights(ReflectionUNet(NetConfig(4, 4, 4, 4)).eval(), p, {"command": "test"})
    return p


def test_reflect_writes_the_texture(scene_dir, small_weights, capsys):
    assert main(["reflect", str(scene_dir), "--weights", str(small_weights), "--threads", "1"]) == 0
    s = Scene.open(scene_dir)
    tex = s.reflection()
    assert tex.shape == (200, 320, 3)
    assert s.meta["provenance"]["reflection"]["source"] == "network"
    assert "reflection.png" in capsys.readouterr().out


def test_reflect_user_errors(scene_dir, small_weights, tmp_path, capsys):
    assert main(["reflect", str(tmp_path / "nope")]) != 0
    assert main(["reflect", str(scene_dir), "--weights", str(tmp_path / "missing.safetensors")]) != 0
    assert main(["reflect", str(scene_dir), "--work-size", "100"]) != 0
    err = capsys.readouterr().err
    assert "not found" in err and "--work-size" in err
    s = Scene.open(scene_dir)
    s.set_mask(np.zeros((200, 320), np.uint8))
    assert main(["reflect", str(scene_dir), "--weights", str(small_weights)]) == 3  # no water


def test_reflect_needs_a_mask(tmp_path, small_weights, capsys):
    Image.fromarray(np.zeros((64, 64, 3), np.uint8)).save(tmp_path / "p.png")
    create_scene(tmp_path / "p.png", tmp_path / "s")
    assert main(["reflect", str(tmp_path / "s"), "--weights", str(small_weights)]) == 2
    assert "mask" in capsys.readouterr().err
