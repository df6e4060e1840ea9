"""Training: resumable, time-budgeted, exports sha256-checked weights."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from stillwave.errors import InputError
from stillwave_train.reflect import dataset as ds
from stillwave.reflect.build import load_net, save_weights
from stillwave.reflect.net import NetConfig, ReflectionUNet
from stillwave_train.reflect.train import DataPool, build_argparser, progress, train, water_l1

from .conftest import standin_render


@pytest.fixture
def tiny_data(tmp_path, skies_only):
    root = tmp_path / "data"
    for split in ("train", "heldout"):
        ds.generate(root, split=split, n_shards=1, shard_size=4, seed=0, sources=skies_only if split == "train" else skies_only, renderer=standin_render, log=None)
    return root


def _args(tmp_path, data, **over):
    argv = ["--data", str(data), "--run", str(tmp_path / "run"), "--steps", "4", "--batch", "2", "--crop", "64",
            "--eval-every", "2", "--eval-pairs", "2", "--min-pairs", "1", "--ckpt-every", "1",
            "--c1", "4", "--c2", "4", "--c3", "4", "--c4", "8"]
    for k, v in over.items():
        argv += [f"--{k.replace('_', '-')}", str(v)]
    a = build_argparser().parse_args(argv)
    a.argv = argv
    return a


def test_progress_follows_steps_or_time():
    assert progress(0, 100, 0, 10) == 0
    assert progress(50, 100, 0, 10) == 0.5
    assert progress(10, 100, 300, 10) == 0.5
    assert progress(10, 100, 10_000, 10) == 1.0
    assert progress(10, 100, 10_000, 0) == 0.1


def test_pool_batches(tiny_data):
    pool = DataPool(tiny_data, "train")
    assert pool.refresh() == 4
    x, y, m = pool.batch(np.random.default_rng(0), 3, 64)
    assert x.shape == y.shape == (3, 3, 64, 64) and m.shape == (3, 1, 64, 64)
    assert float((x - y * 0).abs().max()) <= 1 and torch.all(x <= m + 1e-6)  # the mask multiplies the input


def test_train_resume_and_export(tmp_path, tiny_data):
    res = train(_args(tmp_path, tiny_data, steps=2, budget_minutes=0))
    assert res["step"] == 2 and (tmp_path / "run" / "ckpt.pt").is_file()
    out = tmp_path / "w.safetensors"
    res = train(_args(tmp_path, tiny_data, steps=4, budget_minutes=0, export=out))
    assert res["step"] == 4 and res["finished"]
    rows = [json.loads(l) for l in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows if "loss" in r] == [1, 2, 3, 4]
    assert any("heldout_l1" in r for r in rows)
    assert (tmp_path / "run" / "curve.png").is_file() and (tmp_path / "w_training.png").is_file()
    meta = json.loads((tmp_path / "w.json").read_text())
    assert meta["command"].startswith("python -m stillwave_train.reflect.train") and meta["commit"]
    net = load_net(out)
    assert net.cfg == NetConfig(4, 4, 4, 8) and not net.training


def test_weights_are_checked_on_load(tmp_path):
    net = ReflectionUNet(NetConfig(4, 4, 4, 4))
    p = tmp_path / "w.safetensors"
    save_weights(net, p, {"command": "test"})
    again = load_net(p)
    for (k, a), b in zip(net.state_dict().items(), again.state_dict().values()):
        if a.is_floating_point():
            assert torch.equal(a, b), k
    data = bytearray(p.read_bytes())
    data[-1] ^= 1
    p.write_bytes(bytes(data))
    with pytest.raises(InputError, match="sha256"):
        load_net(p)
    (tmp_path / "w.json").unlink()
    with pytest.raises(InputError, match="sha256"):
        load_net(p)
    with pytest.raises(InputError, match="not found"):
        load_net(tmp_path / "missing.safetensors")


def test_water_l1():
    p = np.zeros((1, 2, 2, 3), np.float32)
    t = np.ones((1, 2, 2, 3), np.float32)
    m = np.array([[[1, 0], [0.6, 0.2]]], np.float32)
    assert water_l1(p, t, m) == pytest.approx(1.0)


def test_an_export_folder_that_does_not_exist_is_refused_before_training(tmp_path, tiny_data):
    from stillwave_train.reflect.train import main

    with pytest.raises(SystemExit, match="does not exist"):
        main(["--data", str(tiny_data), "--run", str(tmp_path / "run"), "--steps", "2",
              "--export", str(tmp_path / "missing" / "w.safetensors")])
    assert not (tmp_path / "run").exists()  # nothing trained, nothing written
