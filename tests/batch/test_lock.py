"""One writer per folder: a second batch, animate or timelapse into a folder another live run
writes is refused (FolderLocked, saying who); a lock left by a killed process is taken over."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from .helpers import corrupt, env, grey, huge, kill, small_settings, stillwave_cmd

from stillwave._guard import LOCK_FILE, FolderLock, check_out, lock_holder
from stillwave.errors import FolderLocked, InputError

HOLD = ("import sys, time; from stillwave._guard import FolderLock; FolderLock(sys.argv[1], command='the test holder')"
        ".acquire(); print('held', flush=True); time.sleep(120)")


@pytest.fixture
def holder(tmp_path):
    """A process holding the lock of tmp_path/scene."""
    folder = tmp_path / "scene"
    p = subprocess.Popen([sys.executable, "-c", HOLD, str(folder)], stdout=subprocess.PIPE, text=True, env=env())
    assert p.stdout.readline().strip() == "held"
    yield folder, p
    kill(p)


def test_a_second_lock_is_refused_even_in_one_process(tmp_path):
    with FolderLock(tmp_path / "s"):
        with pytest.raises(FolderLocked, match=f"pid {os.getpid()}"):
            FolderLock(tmp_path / "s").acquire()
    assert not (tmp_path / "s" / LOCK_FILE).exists()  # released: the file goes
    FolderLock(tmp_path / "s").acquire().release()


def test_another_process_holding_it_is_named(holder):
    folder, p = holder
    assert lock_holder(folder)["pid"] == p.pid
    with pytest.raises(FolderLocked, match=rf"in use: pid {p.pid} on .*the test holder"):
        FolderLock(folder).acquire()
    with pytest.raises(FolderLocked):  # refused before the "not empty" check
        check_out(folder, force=False, resume=False)
    assert issubclass(FolderLocked, InputError)


def test_a_killed_holder_s_lock_is_taken_over(holder):
    folder, p = holder
    kill(p)  # SIGKILL: the lock file stays, its flock goes with the process
    assert (folder / LOCK_FILE).is_file() and lock_holder(folder) is None
    check_out(folder, force=False, resume=False)  # a folder holding only a dead lock is empty
    lock = FolderLock(folder).acquire()
    assert lock.took_over["pid"] == p.pid
    lock.release()


def test_a_recycled_pid_is_no_holder(tmp_path):
    """A lock file naming a live pid that started later than the lock (the pid was reused)."""
    import json
    import socket

    (tmp_path / "s").mkdir()
    (tmp_path / "s" / LOCK_FILE).write_text(json.dumps({"pid": os.getpid(), "host": socket.gethostname(),
                                                        "start": "1", "command": "old"}))
    assert lock_holder(tmp_path / "s") is None
    with FolderLock(tmp_path / "s") as lock:
        assert lock.took_over["command"] == "old"


def test_animate_and_timelapse_refuse_a_locked_folder_and_touch_nothing(holder, tmp_path):
    import stillwave
    from stillwave.timelapse import TimelapseSettings, timelapse

    folder, p = holder
    photo = grey(tmp_path / "g.png")
    before = sorted(os.listdir(folder))
    with pytest.raises(FolderLocked, match="the test holder"):
        stillwave.animate(photo, folder, small_settings(resume=True))
    with pytest.raises(FolderLocked):
        timelapse(photo, folder, TimelapseSettings(presets=("dusk",), resume=True))
    assert sorted(os.listdir(folder)) == before


def test_the_cli_says_who_holds_it(holder, tmp_path):
    folder, p = holder
    r = subprocess.run(stillwave_cmd("animate", str(grey(tmp_path / "g.png")), "-o", str(folder), "--resume"),
                       capture_output=True, text=True, env=env(), timeout=120)
    assert r.returncode == 2, r.stderr
    assert f"is in use: pid {p.pid}" in r.stderr and "Traceback" not in r.stderr


def test_a_second_batch_into_one_out_is_refused(tmp_path):
    import stillwave

    out = tmp_path / "out"
    with FolderLock(out, command="stillwave batch"):
        with pytest.raises(FolderLocked, match="stillwave batch"):
            stillwave.batch([corrupt(tmp_path / "c.jpg")], out)


def test_a_batch_records_a_scene_another_run_holds_and_goes_on(tmp_path):
    """`animate` writing OUT/grey while a batch comes to it: the batch records it as locked (done by
    the next run) and does the others."""
    import stillwave
    from stillwave.batch import BatchSettings

    out = tmp_path / "out"
    photos = [grey(tmp_path / "in" / "grey.png"), corrupt(tmp_path / "in" / "bad.jpg"), huge(tmp_path / "in" / "huge.png"),
              tmp_path / "in" / "missing.jpg"]
    with FolderLock(out / "grey"):
        res = stillwave.batch(photos, out, BatchSettings(workers=1, threads=1), small_settings())
    by = {r["scene"]: r for r in res.records}
    assert by["grey"]["status"] == "locked" and "in use" in by["grey"]["error"]
    assert by["bad"]["status"] == "failed" and "damaged" in by["bad"]["error"]
    assert by["huge"]["status"] == "failed" and "too large" in by["huge"]["error"]
    assert by["missing"]["status"] == "failed" and "not found" in by["missing"]["error"]
    # the next run does the locked one (a grey photo: refused for its lack of water) and keeps the rest
    res = stillwave.batch(photos, out, BatchSettings(workers=1, threads=1), small_settings())
    assert res.ran == 1 and {r["scene"]: r for r in res.records}["grey"]["error_type"] == "NoWaterError"
