"""Training script helpers: stochastic weight averaging at export, starting checkpoints."""

from __future__ import annotations

import json

import torch

from stillwave.segment.build import build_random_water, load_water_state


def _ckpt(seed: int, step: int) -> dict:
    return {"net": build_random_water(seed).state_dict(), "step": step}


def test_swa_export_is_the_mean_of_the_snapshots_from_a_step_on(tmp_path):
    from stillwave_train.segment.train import export

    (tmp_path / "snapshots").mkdir()
    torch.save(_ckpt(1, 10), tmp_path / "snapshots" / "step00010.pt")  # before swa_from: left out
    torch.save(_ckpt(2, 20), tmp_path / "snapshots" / "step00020.pt")
    final = _ckpt(3, 30)
    torch.save(final, tmp_path / "checkpoint.pt")
    torch.save(final, tmp_path / "snapshots" / "step00030.pt")  # the final save, counted once
    out = tmp_path / "w.safetensors"
    export(tmp_path, out, ["--stage", "export"], {"swa_from": 15, "commit": ("abc", False)})
    rec = json.loads(out.with_suffix(".json").read_text())
    assert rec["swa"]["steps"] == [20, 30] and rec["steps"] == 30
    got = load_water_state(out, sha256=rec["sha256"])
    a, b = _ckpt(2, 20)["net"], final["net"]
    for k, v in got.items():
        if v.is_floating_point():
            torch.testing.assert_close(v, (0.5 * a[k].float() + 0.5 * b[k].float()).half().float())


def test_init_checkpoint_averages_the_weights_and_keeps_the_step(tmp_path):
    from stillwave_train.segment.train import _init_checkpoint

    torch.save(_ckpt(1, 771), tmp_path / "a.pt")
    torch.save(_ckpt(2, 1271), tmp_path / "b.pt")
    _init_checkpoint(tmp_path / "c.pt", tmp_path / "a.pt", tmp_path / "b.pt", 0.3)
    st = torch.load(tmp_path / "c.pt", weights_only=False)
    a, b = _ckpt(1, 0)["net"], _ckpt(2, 0)["net"]
    assert st["step"] == 771 and st["init"]["average_weight"] == 0.3
    k = next(k for k, v in a.items() if v.is_floating_point() and v.abs().sum() > 0)
    torch.testing.assert_close(st["net"][k], 0.7 * a[k] + 0.3 * b[k])


def test_init_checkpoint_from_exported_weights_takes_their_step_and_no_optimiser(tmp_path):
    from stillwave.segment.build import save_water_weights
    from stillwave_train.segment.train import _init_checkpoint

    net = build_random_water(4)
    save_water_weights(net, tmp_path / "w.safetensors")
    (tmp_path / "w.json").write_text(json.dumps({"steps": 900}))
    _init_checkpoint(tmp_path / "c.pt", tmp_path / "w.safetensors", None, 0.5)
    st = torch.load(tmp_path / "c.pt", weights_only=False)
    assert st["step"] == 900 and "opt" not in st and st["rng"] is None
    fresh = build_random_water(0)
    fresh.load_state_dict(st["net"])  # the same names and shapes as the network's own
    ref = net.state_dict()
    for k, v in st["net"].items():
        if v.is_floating_point():
            assert v.dtype == torch.float32
            torch.testing.assert_close(v, ref[k].float().half().float())
