"""The stage API and the commands write the same bytes: a small scene through `stillwave ...`
(the CLI's main) and through the Python calls, with the same seed and a fit bounded by
--max-evals, compared file by file."""

from __future__ import annotations

import json

import imageio_ffmpeg
import pytest
from PIL import Image

import stillwave
from stillwave.cli import main

SEED = 3
EVALS = 8


@pytest.fixture(scope="module")
def small_photo(tmp_path_factory):
    d = tmp_path_factory.mktemp("photo")
    Image.open(stillwave.example_photo()).convert("RGB").resize((192, 120), Image.LANCZOS).save(d / "lake.png")
    return d / "lake.png"


def _frames(path):
    gen = imageio_ffmpeg.read_frames(str(path))
    next(gen)
    return [bytes(f) for f in gen]


@pytest.mark.slow
def test_cli_and_api_write_the_same_files(small_photo, tmp_path):
    a = tmp_path / "cli" / "lake"
    b = tmp_path / "api" / "lake"  # the same folder name: the viewer's title is made of it
    a.parent.mkdir()
    b.parent.mkdir()

    assert main(["scene", str(small_photo), "-o", str(a)]) == 0
    assert main(["segment", str(a), "--quiet", "--max-edge", "512"]) == 0
    assert main(["reflect", str(a), "--work-size", "224"]) == 0
    assert main(["fit", str(a), "--budget-seconds", "900", "--max-evals", str(EVALS), "--seed", str(SEED), "--quiet"]) == 0
    assert main(["render", str(a), "-o", str(a / "still.png"), "--size", "96x60", "--time", "0.5", "--quiet"]) == 0
    assert main(["render", str(a), "-o", str(a / "loop.mp4"), "--size", "96x60", "--seconds", "0.5", "--fps", "8",
                 "--seed", str(SEED), "--quiet"]) == 0
    assert main(["view", str(a), "-o", str(a / "viewer.html"), "--grid", "32"]) == 0

    from stillwave.fit import FitSettings, fit_scene
    from stillwave.reflect import ReflectSettings, reflect_scene
    from stillwave.render import StillSettings, VideoSettings, render_still, render_video
    from stillwave.segment import SegmentSettings, segment_scene
    from stillwave.viewer import ViewerSettings, build_viewer

    scene = stillwave.create_scene(small_photo, b)
    segment_scene(scene, SegmentSettings(max_edge=512))
    reflect_scene(scene, ReflectSettings(work_size=224))
    fit = fit_scene(scene, FitSettings(budget_seconds=900, max_evals=EVALS, seed=SEED))
    render_still(scene, b / "still.png", StillSettings(size=(96, 60), time=0.5))
    render_video(scene, b / "loop.mp4", VideoSettings(size=(96, 60), seconds=0.5, fps=8, seed=SEED))
    build_viewer(scene, b / "viewer.html", ViewerSettings(grid=32))

    for name in ("photo.png", "mask.png", "mask_sheet.jpg", "reflection.png", "best.png", "still.png", "viewer.html"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    assert _frames(a / "loop.mp4") == _frames(b / "loop.mp4")
    ma, mb = (json.loads((d / "scene.json").read_text()) for d in (a, b))
    assert ma["params"] == mb["params"]
    assert ma["files"] == mb["files"] and ma["water_fraction"] == mb["water_fraction"]
    fa, fb = ({k: v for k, v in m["fit"].items() if k != "seconds"} for m in (ma, mb))
    assert fa == fb and fa["evals"] >= EVALS
    assert fit.energy == ma["fit"]["energy"] and fit.params == stillwave.Scene.open(a).params()[0]
    sa, sb = (json.loads((d / "fit_state.json").read_text()) for d in (a, b))
    assert sa["best"] == sb["best"] and sa["evals"] == sb["evals"]
