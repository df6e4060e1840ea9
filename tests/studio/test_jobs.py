"""What the studio reads of a job's output: the stage banners, the progress bars, the errors."""

from __future__ import annotations

import asyncio
import sys

import pytest

from stillwave.studio.jobs import Busy, Job, JobManager
from stillwave.studio.workspace import STAGES


def test_the_stage_banners_and_progress_bars_are_followed():
    j = Job(scene="s", kind="animate", argv=[], stage_names=STAGES)
    j.feed("[1/6] scene: /x/photo.jpg")
    j.feed("  kept the existing scene")
    j.feed("[2/6] segment: finding the water")
    assert j.stages["scene"]["state"] == "kept" and j.stages["segment"]["state"] == "running"
    j.feed("level 0 (320x200): segmented 1 of 1 patches")
    j.feed("[4/6] fit: estimating the parameters (5 s)")
    j.feed("fit (de) ##### 3/5 s best 0.51 (8 evals)")
    assert j.stages["segment"]["state"] == "done" and j.progress == pytest.approx(0.6)
    j.feed("render loop.mp4:  50%|#####     | 2/4 [00:00<00:00]")
    j.feed("render loop.mp4: 100%|##########| 4/4 [00:00<00:00]")
    assert j.progress == 1.0
    assert sum("render loop.mp4" in ln for ln in j.lines) == 1  # a bar's redraws: its latest only
    j.feed("stillwave animate: error: out of memory; try a smaller --size or photo")
    assert j.error == "out of memory; try a smaller --size or photo"
    v = j.view()
    assert v["stages"]["fit"]["state"] == "running" and v["stages"]["render"]["state"] == "waiting"


def _run(coro):
    """asyncio.run in a thread of its own: a worker that ran the browser tests has Playwright's
    event loop running in its main thread, where asyncio.run refuses to start another."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coro).result()


def test_one_job_per_scene_and_a_failing_job_is_reported(tmp_path):
    async def go():
        m = JobManager(tmp_path)
        j = m.start("s", tmp_path, "probe", ["--version"])
        with pytest.raises(Busy, match="busy"):
            m.start("s", tmp_path, "probe", ["--version"])
        while m.running("s"):
            await asyncio.sleep(0.05)
        assert j.state == "done" and j.rc == 0
        bad = m.start("s", tmp_path, "probe", ["segment", str(tmp_path / "nowhere")])
        while m.running("s"):
            await asyncio.sleep(0.05)
        return bad

    bad = _run(go())
    assert bad.state == "failed" and bad.rc != 0 and "nowhere" in bad.error


def test_cancel_is_sigterm_and_a_clean_interrupt(tmp_path):
    async def run():
        m = JobManager(tmp_path)
        job = m.start("s", tmp_path, "probe", [])
        job.argv[:] = [sys.executable, "-c", "import time; time.sleep(30)"]
        t0 = asyncio.get_running_loop().time()
        while job.state != "running":
            await asyncio.sleep(0.05)
        m.cancel("s")
        while m.running("s"):
            await asyncio.sleep(0.05)
        return job, asyncio.get_running_loop().time() - t0

    job, dt = _run(run())
    assert job.state == "cancelled" and dt < 10


def test_a_second_studio_on_the_same_workspace_is_refused_while_a_job_runs(tmp_path):
    async def go():
        first, second = JobManager(tmp_path), JobManager(tmp_path)
        job = first.start("s", tmp_path, "probe", [])
        job.argv[:] = [sys.executable, "-c", "import time; time.sleep(30)"]
        with pytest.raises(Busy, match="another studio"):
            second.start("s", tmp_path, "probe", ["--version"])
        first.cancel("s")
        while first.running("s"):
            await asyncio.sleep(0.05)
        again = second.start("s", tmp_path, "probe", ["--version"])  # the lock went with the job
        while second.running("s"):
            await asyncio.sleep(0.05)
        return again

    assert _run(go()).state == "done"
