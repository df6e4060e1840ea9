"""A whole studio session in Debian's headless chromium, on the bundled example, small settings:
open the photo, watch the stages finish (a second tab is refused a second run), click land and
see the mask change there, move a slider and see the water change, place a ball, export an MP4
and check the file; bad uploads get clear messages; the page asks nothing of any other address.
"""

from __future__ import annotations

import base64
import json

import numpy as np
import pytest
from PIL import Image

from stillwave.animation import example_photo

pytestmark = [pytest.mark.browser, pytest.mark.slow]

#: a point of the example's far hills, which the mask takes for water (README, limitation 1):
#: a land click there dries them (photo pixels)
LAND = (600, 527)


def wait_until(page, js: str, timeout: float = 30_000) -> None:
    """Poll a JS expression until it is true (the page's CSP forbids the eval that
    page.wait_for_function uses)."""
    import time

    t0 = time.time()
    while not page.evaluate(f"() => !!({js})"):
        if (time.time() - t0) * 1000 > timeout:
            raise AssertionError(f"not true after {timeout / 1000:.0f} s: {js}")
        page.wait_for_timeout(200)


def _mask(server, name: str) -> np.ndarray:
    return np.asarray(Image.open(server.workspace / name / "mask.png"))


def _frame(page) -> np.ndarray:
    raw = page.evaluate("() => { const sw = document.getElementById('viewer').contentWindow.SW;"
                        " sw.renderAt(0.5); return sw.readPixels(); }")
    return np.frombuffer(base64.b64decode(raw), np.uint8)


def test_bad_uploads_get_clear_messages_in_the_page(open_studio):
    s = open_studio()
    s.page.set_input_files("#file", files=[{"name": "big.jpg", "mimeType": "image/jpeg", "buffer": b"\xff" * 700_000}])
    msg = s.page.locator("#upload-msg.error")
    msg.wait_for(timeout=10_000)
    assert "too large" in msg.inner_text() and "up to 0.5 MB" in msg.inner_text()
    s.shot("01_oversized_upload")
    s.page.set_input_files("#file", files=[{"name": "notes.jpg", "mimeType": "image/jpeg", "buffer": b"just some text"}])
    wait_until(s.page, "document.getElementById('upload-msg').textContent.includes('notes.jpg is')"
                             " || document.getElementById('upload-msg').textContent.includes('not an image')")
    assert "not an image" in s.page.inner_text("#upload-msg")
    s.shot("02_corrupt_upload")
    assert not s.outside and not s.errors


def test_a_whole_session(open_studio, server):
    s = open_studio(query="&vw=320&vpaused=1")
    page = s.page
    page.set_input_files("#file", str(example_photo()))
    wait_until(page, "window.STUDIO.snap && window.STUDIO.snap.job && window.STUDIO.snap.job.kind === 'animate'",
                           timeout=30_000)
    name = page.evaluate("window.STUDIO.name")
    assert (server.workspace / name / "scene.json").is_file()

    # a second tab on the same scene: its run is refused with a clear message, nothing breaks
    other = open_studio(f"#scene={name}")
    wait_until(other.page, "window.STUDIO.snap && window.STUDIO.snap.job", timeout=20_000)
    # (as a tab that has not yet heard of the run would: its button still enabled)
    other.page.evaluate("() => { const b = document.getElementById('run'); b.disabled = false; b.click(); }")
    wait_until(other.page, "!document.getElementById('message').hidden", timeout=10_000)
    assert "busy" in other.page.inner_text("#message")
    assert not other.outside and not other.errors
    other.close()  # (its live viewer would animate on the CPU for the rest of the test)

    page.wait_for_selector("#stages tr[data-stage='fit'][data-state='running']", timeout=120_000)
    s.shot("03_fit_running")
    job = s.wait_job("animate", timeout=180)
    assert all(v["state"] in ("done", "kept") for v in job["stages"].values()), job["stages"]
    page.wait_for_selector("#stages tr[data-stage='view'][data-state='done']")
    page.wait_for_selector("#best:not([hidden])")
    assert page.evaluate("window.STUDIO.snap.curve.length") >= 1
    page.wait_for_selector("#edit:not([hidden])", timeout=60_000)
    s.shot("04_finished")

    # a land click where the mask says water: the mask changes there, and the overlay reloads
    before = _mask(server, name)
    assert before[LAND[1], LAND[0]] >= 128
    overlay_src = page.get_attribute("#overlay", "src")
    page.check("input[name='tool'][value='land']")
    box = page.locator("#brush").bounding_box()
    w, h = Image.open(server.workspace / name / "photo.jpg").size
    page.mouse.click(box["x"] + (LAND[0] + 0.5) / w * box["width"], box["y"] + (LAND[1] + 0.5) / h * box["height"])
    s.wait_job("segment", timeout=60)
    after = _mask(server, name)
    assert after[LAND[1], LAND[0]] < 128
    assert (after != before).sum() > 100
    wait_until(page, f"document.getElementById('overlay').getAttribute('src') !== {json.dumps(overlay_src)}", timeout=10_000)
    assert "Update the animation" in page.inner_text("#mask-info")
    s.shot("05_land_click")

    # "Update the animation": only the stages after the mask run again (animate --resume)
    jid = s.job_id()
    page.click("#rerun")
    job = s.wait_job("animate", timeout=150, after=jid)
    assert job["id"] > 1 and job["stages"]["segment"]["state"] == "kept", job["stages"]
    assert all(job["stages"][k]["state"] == "done" for k in ("reflect", "fit", "render", "view")), job["stages"]
    assert _mask(server, name)[LAND[1], LAND[0]] < 128
    page.wait_for_selector("#stages tr[data-stage='view'][data-state='done']")
    s.shot("05b_updated")

    # the viewer reloads on the new mask; move a slider: the parameter and the water change
    wait_until(page, "window.STUDIO.viewerReady && window.STUDIO.viewerKey.startsWith(String(window.STUDIO.snap.scene.files['mask.png']))",
                           timeout=60_000)
    page.evaluate("document.getElementById('viewer').contentWindow.SW.pause()")
    f0 = _frame(page)
    wind0 = page.evaluate("document.getElementById('viewer').contentWindow.SW.getParams().windspeed")
    new_wind = 3.0 if wind0 > 6 else 20.0
    page.locator("#c-wind").evaluate(f"(el) => {{ el.value = '{new_wind}'; el.dispatchEvent(new Event('input'));"
                                     " el.dispatchEvent(new Event('change')); }")
    assert page.evaluate("document.getElementById('viewer').contentWindow.SW.getParams().windspeed") == pytest.approx(new_wind)
    f1 = _frame(page)
    assert np.abs(f1.astype(int) - f0.astype(int)).mean() > 0.5, "the water did not change"
    assert not page.is_disabled("#undo")

    # place a ball by clicking the water in the viewer
    page.check("#place-ball")
    fb = page.locator("#viewer").bounding_box()
    canvas = page.frame_locator("#viewer").locator("#view").bounding_box()
    page.mouse.click(canvas["x"] + 0.5 * canvas["width"], canvas["y"] + 0.92 * canvas["height"])
    assert fb and page.evaluate("document.getElementById('viewer').contentWindow.SW.state.balls.length") == 1
    s.shot("06_live_edit")

    # export the MP4: a download and a file in the scene folder, with the edits and the ball
    page.fill("#x-size", "160x100")
    page.fill("#x-seconds", "1")
    page.fill("#x-fps", "4")
    with page.expect_download(timeout=90_000) as dl:
        page.click("#x-video")
    s.wait_job("export video", timeout=90)
    out = server.workspace / name / "export_loop.mp4"
    assert out.is_file() and out.stat().st_size > 1000
    assert dl.value.suggested_filename.endswith("export_loop.mp4")
    import imageio

    rd = imageio.get_reader(str(out))
    meta = rd.get_meta_data()
    n = sum(1 for _ in rd)
    rd.close()
    assert tuple(meta["size"]) == (160, 100) and n == 4
    params = json.loads((server.workspace / name / "export_params.json").read_text())
    assert params["sets"][0]["windspeed"] == pytest.approx(new_wind)
    assert len(params["balls"]) == 1
    s.shot("07_exported")

    # the parameters (instantly) and a still: downloads and files too
    with page.expect_download(timeout=30_000) as dl:
        page.click("#x-params")
    assert dl.value.suggested_filename.endswith("export_params.json")
    page.fill("#x-time", "0.5")
    with page.expect_download(timeout=90_000):
        page.click("#x-still")
    s.wait_job("export still", timeout=90)
    assert Image.open(server.workspace / name / "export_still.png").size == (160, 100)

    # a failing stage shows its error in the page, and the studio goes on: a ball off the water
    # (pushed past the viewer's own check) makes `stillwave render` refuse the still
    page.evaluate("() => { const sw = document.getElementById('viewer').contentWindow.SW;"
                  " sw.state.balls.push({u: 0.5, v: 0.05, x: 0, z: 0, radius: 0.5, color: '#e8312a'}); }")
    jid = s.job_id()
    page.click("#x-still")
    s.wait_job("export still", timeout=90, states=("failed",), after=jid)
    wait_until(page, "!document.getElementById('message').hidden")
    assert "export still failed" in page.inner_text("#message") and "water" in page.inner_text("#message")
    s.shot("07b_failed_stage")
    page.evaluate("document.getElementById('viewer').contentWindow.SW.state.balls.pop()")

    # the brush: paint "not water" over a strip of the water and apply it
    page.check("input[name='tool'][value='brush-land']")
    box = page.locator("#brush").bounding_box()
    page.mouse.move(box["x"] + 0.05 * box["width"], box["y"] + 0.9 * box["height"])
    page.mouse.down()
    page.mouse.move(box["x"] + 0.3 * box["width"], box["y"] + 0.9 * box["height"], steps=8)
    page.mouse.up()
    before = _mask(server, name)
    jid = s.job_id()
    page.click("#brush-apply")
    s.wait_job("segment", timeout=60, after=jid)
    assert (server.workspace / name / "studio_scribble.png").is_file()
    after = _mask(server, name)
    assert after[int(0.9 * h), int(0.15 * w)] < 128 and (after != before).sum() > 100
    s.shot("07c_brush")

    # the page asked nothing of any other address, and logged no error
    assert not s.outside, s.outside
    assert all(u.startswith(server.base + "/") or u.startswith(("data:", "blob:")) for u in s.requests)
    assert not s.errors, s.errors


def test_cancel_leaves_a_folder_that_continues(open_studio, server):
    s = open_studio()
    page = s.page
    page.set_input_files("#file", files=[{"name": "second lake.jpg", "mimeType": "image/jpeg",
                                          "buffer": example_photo().read_bytes()}])
    page.wait_for_selector("#stages tr[data-stage='segment'][data-state='running']", timeout=60_000)
    page.click("#cancel")
    job = s.wait_job("animate", timeout=60, states=("cancelled",))
    assert job["stages"]["segment"]["state"] == "cancelled"
    page.wait_for_selector("#stages tr[data-stage='segment'][data-state='cancelled']")
    s.shot("08_cancelled")
    name = page.evaluate("window.STUDIO.name")
    assert name.startswith("second-lake")
    d = server.workspace / name
    assert (d / "scene.json").is_file() and not list(d.glob("*.tmp*")) and not list(d.glob(".*.tmp*"))
    # the gallery shows every scene of the workspace, this one among them (the whole session's
    # too when it ran in this worker before)
    scenes = [p for p in server.workspace.iterdir() if (p / "scene.json").is_file()]
    assert name in [p.name for p in scenes]
    page.wait_for_function(f"document.querySelectorAll('#gallery .card').length === {len(scenes)}", timeout=20_000)
