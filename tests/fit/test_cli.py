import json
import os
import signal
import subprocess
import sys
import time

import pytest

from stillwave.cli import main
from stillwave.params import Params, dump_params_file
from stillwave.scene import Scene

from .conftest import TRUTH


def test_energy_command(scene_dir, tmp_path, capsys):
    pf = tmp_path / "p.json"
    dump_params_file(str(pf), TRUTH)
    assert main(["energy", str(scene_dir), "--params", str(pf)]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["variant"] == "cheap"
    assert out["energy"] == pytest.approx(out["dists"] + out["hist"] + out["detail_weight"] * out["detail"])
    assert out["detail_weight"] > 0
    # the detail term is the Energy's (the scene's images, the same variant), not a constant
    from stillwave.fit.energy import Energy
    from stillwave.fit.stage import scene_images

    terms = Energy(scene_images(Scene.open(scene_dir)), "cheap")([TRUTH])
    assert out["detail"] == pytest.approx(float(terms.detail[0]), rel=1e-4, abs=1e-6)
    calm = tmp_path / "calm.json"
    dump_params_file(str(calm), TRUTH.replace(windspeed=1.5, choppiness=0.0))
    assert main(["energy", str(scene_dir), "--params", str(calm)]) == 0
    out_calm = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert abs(out_calm["detail"] - out["detail"]) > 1e-3  # glassy water has other gradients
    assert "HED" in out["metric"]
    assert main(["energy", str(scene_dir), "--params", str(pf), "--full"]) == 0
    full = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert full["variant"] == "full" and full["metric"].startswith("DISTS")
    # no parameters in the scene yet
    assert main(["energy", str(scene_dir)]) == 2


def test_fit_writes_everything(scene_dir, capsys):
    rc = main(["fit", str(scene_dir), "--budget-seconds", "20", "--quiet", "--seed", "1"])
    assert rc == 0
    for f in ("fit.jsonl", "fit.png", "best.png", "fit_state.json"):
        assert (scene_dir / f).is_file(), f
    lines = [json.loads(l) for l in (scene_dir / "fit.jsonl").read_text().splitlines()]
    assert lines and all({"evals", "best_energy", "seconds"} <= set(l) for l in lines)
    # the best energy never rises within one energy variant (the refinement logs its own, tagged)
    for variant in {l.get("energy", "cheap") for l in lines}:
        mine = [l["best_energy"] for l in lines if l.get("energy", "cheap") == variant]
        assert all(b <= a for a, b in zip(mine, mine[1:])), variant
    sc = Scene.open(scene_dir)
    fit = sc.meta["fit"]
    from stillwave.fit.search import DEFAULT_OPTIMIZER

    assert fit["optimizer"] == DEFAULT_OPTIMIZER and fit["energy_variant"] == "full" and "HED" in fit["metric"]
    p = sc.params()[0]
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["energy"] == pytest.approx(fit["energy"])
    # the energy command agrees with the fit's own final number
    assert main(["energy", str(scene_dir), "--full"]) == 0
    e = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert e["energy"] == pytest.approx(fit["energy"], rel=1e-6)
    # resume continues the counters
    evals = fit["evals"]
    assert main(["fit", str(scene_dir), "--budget-seconds", "8", "--quiet", "--resume"]) == 0
    fit2 = Scene.open(scene_dir).meta["fit"]
    assert fit2["evals"] > evals and fit2["resumed"]
    assert fit2["energy"] <= fit["energy"] + 1e-9  # the resumed fit's start is the old best


def test_resume_without_state(scene_dir):
    assert main(["fit", str(scene_dir), "--resume", "--quiet"]) == 2


def test_interrupted_fit_keeps_best(scene_dir, tmp_path, capsys):
    # a finished fit first: an interrupted re-fit must not leave the scene looking finished
    assert main(["fit", str(scene_dir), "--max-evals", "2", "--quiet"]) == 0
    assert Scene.open(scene_dir).fit_done()
    capsys.readouterr()
    env = dict(os.environ)
    cmd = [sys.executable, "-m", "stillwave", "fit", str(scene_dir), "--budget-seconds", "120", "--quiet"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    state = scene_dir / "fit_state.json"
    state.unlink()  # the finished fit's: wait for the new fit's own
    t0 = time.time()
    while not state.is_file() and time.time() - t0 < 90:
        time.sleep(0.5)
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err.decode()
    st = json.loads(state.read_text())
    assert st["evals"] > 0 and st["energy"] < 10
    p = Scene.open(scene_dir).params()[0]
    assert p == Params.from_dict(st["best"])
    assert b"--resume" in err
    assert not Scene.open(scene_dir).fit_done()  # the previous fit's summary is gone (review B5)
    # the saved energy is the saved parameters' (a bound that can fail): the search's
    # energy of st["best"], no worse than the start's (Params(), which the search evaluates first)
    assert st["variant"] == "cheap"  # two seconds into a 120 s fit: the refinement has not begun
    pf = tmp_path / "best.json"
    dump_params_file(str(pf), Params.from_dict(st["best"]))
    assert main(["energy", str(scene_dir), "--params", str(pf)]) == 0
    again = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["energy"]
    # (rel 2%: the cheap energy's DISTS runs in bf16 where the CPU has it, and a batch of the
    # search's population rounds otherwise than a batch of one)
    assert st["energy"] == pytest.approx(again, rel=2e-2)
    dump_params_file(str(pf), Params())
    assert main(["energy", str(scene_dir), "--params", str(pf)]) == 0
    start = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["energy"]
    assert st["energy"] <= start * 1.02
