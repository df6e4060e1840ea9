"""A batch stopped mid-way (SIGTERM, SIGKILL of the batch, a worker killed) and started again
completes and loses nothing: finished photos are kept byte for byte, the interrupted one resumes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import threading
import time

from .helpers import SMALL_ARGS, env, kill, lake, small_settings, stillwave_cmd, wait_for

from stillwave._guard import LOCK_FILE, lock_holder


def _records(out):
    try:
        return {r["scene"]: r for r in json.loads((out / "batch.json").read_text())["photos"]}
    except (OSError, ValueError, KeyError):
        return {}


def _status(out, scene):
    return _records(out).get(scene, {}).get("status")


def _pid_gone(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def _stamps(folder):
    return {p.name: (p.stat().st_mtime_ns, p.stat().st_size) for p in folder.iterdir()}


def test_stopped_twice_then_completes(tmp_path):
    photos = tmp_path / "in"
    for name in ("a", "b", "c"):
        lake(photos / f"{name}.jpg")
    out = tmp_path / "out"
    cmd = stillwave_cmd("batch", str(photos), "-o", str(out), "--workers", "1", "--threads", "1", *SMALL_ARGS)

    # 1: SIGTERM while b is worked on: exit 130, a done, b interrupted with its finished stages kept
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env())
    wait_for(lambda: _status(out, "b") == "running" and (out / "b" / "scene.json").is_file(), 120, "b to start", p)
    os.kill(p.pid, signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    rec = _records(out)
    assert rec["a"]["status"] == "done" and rec["b"]["status"] == "interrupted" and rec["c"]["status"] == "interrupted"
    assert not (out / LOCK_FILE).exists() and not (out / "b" / LOCK_FILE).exists()
    a_files = _stamps(out / "a")

    # 2: SIGKILL of the batch while c is worked on: its worker stops by itself (no orphan keeps writing)
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env())
    wait_for(lambda: _status(out, "c") == "running" and lock_holder(out / "c") is not None, 120, "c to start", p)
    worker = lock_holder(out / "c")["pid"]
    kill(p)
    wait_for(lambda: _pid_gone(worker), 30, "the orphaned worker to stop")
    assert _records(out)["b"]["status"] == "done"
    b_files = _stamps(out / "b")

    # 3: completes, redoing nothing that was finished
    r = subprocess.run(cmd, capture_output=True, text=True, env=env(), timeout=240)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["done"] == 3 and summary["ran"] == 1, summary
    assert _stamps(out / "a") == a_files and _stamps(out / "b") == b_files
    rec = _records(out)
    assert all(rec[n]["status"] == "done" and rec[n]["energy"] > 0 for n in "abc")
    leftovers = [p for p in out.rglob(".*")]
    assert leftovers == [], leftovers  # no lock, no temporary file
    # every scene is whole: the interrupted ones too (the same photo: the same mask and texture)
    from stillwave.render.output import video_is_current

    for n in "abc":
        assert video_is_current(out / n / "loop.mp4", 4, (96, 64))
    assert (out / "a" / "mask.png").read_bytes() == (out / "b" / "mask.png").read_bytes() == \
        (out / "c" / "mask.png").read_bytes()


def test_a_killed_worker_s_photo_is_tried_again(tmp_path):
    import stillwave
    from stillwave.batch import BatchSettings

    out = tmp_path / "out"
    photo = lake(tmp_path / "in" / "lake.jpg")
    result = {}
    t = threading.Thread(target=lambda: result.setdefault("res", stillwave.batch(
        [photo], out, BatchSettings(workers=1, threads=1, retries=1), small_settings())))
    t.start()
    wait_for(lambda: lock_holder(out / "lake") is not None, 120, "the worker to take the scene")
    os.kill(lock_holder(out / "lake")["pid"], signal.SIGKILL)  # as the kernel's out-of-memory killer does
    t.join(timeout=240)
    (rec,) = result["res"].records
    assert rec["status"] == "done" and rec["attempts"] == 2, rec
