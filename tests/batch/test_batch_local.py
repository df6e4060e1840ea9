"""A batch on local workers: the example, a corrupt file and a photo with no water give 1 done
and 2 clearly failed, in batch.json, batch.csv and the gallery; a rerun does no work."""

from __future__ import annotations

import csv
import json
import os
import subprocess

from .helpers import SMALL_ARGS, env, stillwave_cmd

from stillwave.scene import Scene


def _by_scene(records):
    return {r["scene"]: r for r in records}


def test_one_done_two_clearly_failed(local_batch):
    res, seconds = local_batch
    assert res.counts()["done"] == 1 and res.counts()["failed"] == 2 and res.ran == 3
    by = _by_scene(res.records)
    assert set(by) == {"lake", "broken", "grey"}
    lake = by["lake"]
    assert lake["status"] == "done" and lake["energy"] > 0 and 0.2 < lake["water_fraction"] < 0.6
    assert set(lake["stages"]) == {"scene", "segment", "reflect", "fit", "render"} and lake["params"]["windspeed"] > 0
    assert by["broken"]["status"] == "failed" and by["broken"]["error_type"] == "InputError"
    assert "damaged" in by["broken"]["error"] and by["broken"]["stage"] == "scene"
    assert by["grey"]["error_type"] == "NoWaterError" and "no water" in by["grey"]["error"]
    assert by["grey"]["stage"] == "segment"
    # the done photo's scene folder is a whole scene; the refused ones leave no folder
    out = res.out
    assert Scene.open(out / "lake").fit_done() and (out / "lake" / "loop.mp4").stat().st_size > 0
    assert not (out / "broken").exists() and not (out / "grey").exists()
    assert not any(p.name.startswith(".") for p in out.rglob("*") if p.parent != out), "lock or temporary files left"
    print(f"3-photo batch: {seconds:.1f} s")


def test_batch_json_and_csv_hold_every_photo(local_batch):
    res, _ = local_batch
    data = json.loads((res.out / "batch.json").read_text())
    assert data["schema"] == "stillwave-batch" and data["counts"]["done"] == 1 and data["counts"]["failed"] == 2
    assert data["settings"]["animate"]["max_evals"] == 6
    rows = {r["scene"]: r for r in csv.DictReader(open(res.out / "batch.csv"))}
    assert rows["lake"]["status"] == "done" and float(rows["lake"]["seconds_fit"]) > 0
    assert float(rows["lake"]["windspeed"]) > 0 and float(rows["lake"]["water_fraction"]) > 0.2
    assert rows["grey"]["error_type"] == "NoWaterError" and rows["grey"]["stage"] == "segment"
    assert rows["broken"]["status"] == "failed"


def test_the_gallery_shows_the_loop_and_lists_the_failures(local_batch):
    res, _ = local_batch
    page = (res.out / "index.html").read_text()
    assert "1 of 3 done, 2 failed" in page and "refresh" not in page  # finished: no more reloading
    assert 'href="lake/loop.mp4"' in page and 'src="_gallery/lake.still.jpg"' in page
    assert (res.out / "_gallery" / "lake.still.jpg").is_file() and (res.out / "_gallery" / "lake.photo.jpg").is_file()
    assert "NoWaterError" in page and "broken.jpg" in page and "damaged" in page


def test_a_rerun_does_no_work(local_batch, three_photos):
    res, _ = local_batch
    out = res.out
    stamp = {p: p.stat().st_mtime_ns for p in (out / "lake").iterdir()}
    r = subprocess.run(stillwave_cmd("batch", str(three_photos), "-o", str(out), *SMALL_ARGS),
                       capture_output=True, text=True, env=env(), timeout=120)
    assert r.returncode == 1, r.stderr  # some photos failed
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["ran"] == 0 and summary["done"] == 1 and summary["failed"] == 2, summary
    assert "3 finished before; 0 to do" in r.stderr
    assert {p: p.stat().st_mtime_ns for p in (out / "lake").iterdir()} == stamp
    assert "stillwave_batch" not in r.stderr and "Traceback" not in r.stderr


def test_the_package_is_callable_and_light():
    code = ("import sys, stillwave, stillwave.batch; assert callable(stillwave.batch); "
            "from stillwave.cli import build_parser; build_parser(); "
            "bad = [m for m in ('torch', 'ray') if m in sys.modules]; assert not bad, bad")
    r = subprocess.run([os.sys.executable, "-c", code], capture_output=True, text=True, env=env())
    assert r.returncode == 0, r.stderr
