"""The page's assembly, the CLI and --serve (no browser needed)."""

from __future__ import annotations

import json
import re
import threading
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from stillwave.cli import main
from stillwave.errors import InputError
from stillwave.params import PARAM_SPECS, Params
from stillwave.scene import create_scene
from stillwave.viewer.build import ViewerSettings, build_viewer_html, param_specs_js
from stillwave.viewer.cli import SERVE_HOST, make_server

from .scenes import TEST_PARAMS, synthetic_scene


def _data(html: str) -> dict:
    m = re.search(r'<script type="application/json" id="sw-data">(.*?)</script>', html, re.S)
    return json.loads(m.group(1))


def test_slider_specs_come_from_params():
    specs = param_specs_js()
    assert [s["name"] for s in specs] == [s.name for s in PARAM_SPECS]
    for js, py in zip(specs, PARAM_SPECS):
        assert (js["default"], js["lo"], js["hi"], js["unit"], js["group"]) == (py.default, py.lo, py.hi, py.unit, py.group)


def test_page_is_self_contained():
    ph, m, rf = synthetic_scene(64, 36)
    html = build_viewer_html(ph, m, rf, TEST_PARAMS, ViewerSettings(grid=16))
    d = _data(html)
    assert d["width"] == 64 and d["height"] == 36 and len(d["photos"]) == 1
    assert d["sets"] == [TEST_PARAMS.to_dict()]
    assert all(u.startswith("data:image/png;base64,") for u in d["photos"] + d["reflections"])
    # no external resource of any kind
    assert not re.search(r'(src|href)\s*=\s*"(https?:)?//', html)
    assert "http://" not in html.replace("http://www.w3.org", "") and "https://" not in html
    assert "connect-src 'none'" in html



def test_every_viewer_module_is_inlined():
    """Each js/*.js module is in build.JS_FILES (after the helpers it uses), main.js last, and in
    the page; the SW_VIEWER namespace is opened once, by core.js."""
    from stillwave.viewer import build

    pkg = Path(build.__file__).parent
    modules = sorted(f"js/{p.name}" for p in (pkg / "js").glob("*.js"))
    assert sorted(n for n in build.JS_FILES if n.startswith("js/")) == modules
    assert build.JS_FILES[-1] == "js/main.js" and build.JS_FILES.index("js/core.js") < build.JS_FILES.index("js/camera.js")
    assert len(set(build.JS_FILES)) == len(build.JS_FILES)
    ph, m, rf = synthetic_scene(64, 36)
    html = build_viewer_html(ph, m, rf, TEST_PARAMS, ViewerSettings(grid=16))
    for n in build.JS_FILES:
        first = (pkg / n).read_text().splitlines()[0]
        assert first in html, n
    assert html.count("var SW_VIEWER = {}") == 1


def test_bad_settings_are_user_errors():
    ph, m, rf = synthetic_scene(64, 36)
    with pytest.raises(InputError):
        build_viewer_html(ph, m, rf, None, ViewerSettings(grid=100))
    with pytest.raises(InputError):
        build_viewer_html(ph, m[:10], rf, None, ViewerSettings(grid=16))


def _scene(tmp_path: Path, params=(TEST_PARAMS,)) -> Path:
    from PIL import Image
    from stillwave.params import dump_params_file

    ph, m, rf = synthetic_scene(64, 36)
    Image.fromarray(ph).save(tmp_path / "p.png")
    Image.fromarray(m).save(tmp_path / "m.png")
    Image.fromarray(rf).save(tmp_path / "r.png")
    dump_params_file(str(tmp_path / "params.json"), list(params))
    out = tmp_path / "scene"
    create_scene(tmp_path / "p.png", out, mask_path=tmp_path / "m.png", reflection_path=tmp_path / "r.png",
                 params_path=tmp_path / "params.json")
    return out


def test_cli_writes_the_page(tmp_path, capsys):
    scene = _scene(tmp_path)
    out = tmp_path / "viewer.html"
    assert main(["view", str(scene), "-o", str(out), "--grid", "32"]) == 0
    d = _data(out.read_text())
    assert d["settings"]["grid"] == 32 and d["sets"][0] == TEST_PARAMS.to_dict()
    assert main(["view", str(scene), "--grid", "30"]) == 2  # a user error, one line, no traceback
    assert "power of two" in capsys.readouterr().err


def test_cli_missing_scene_is_a_user_error(tmp_path, capsys):
    assert main(["view", str(tmp_path / "nope"), "-o", str(tmp_path / "v.html")]) == 2
    assert "not found" in capsys.readouterr().err


def test_serve_binds_localhost_only():
    body = b"<html>viewer</html>"
    srv = make_server(body, 0)
    try:
        host, port = srv.server_address[:2]
        assert host == SERVE_HOST == "127.0.0.1"
        threading.Thread(target=srv.serve_forever, daemon=True).start()
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/") as r:
            assert r.read() == body
        with pytest.raises(urllib.error.HTTPError):
            urllib.request.urlopen(f"http://127.0.0.1:{port}/other")
    finally:
        srv.shutdown()
        srv.server_close()


def test_large_scenes_are_downscaled():
    ph, m, rf = synthetic_scene(256, 144)
    d = _data(build_viewer_html(ph, m, rf, None, ViewerSettings(grid=16, max_size=128)))
    assert (d["width"], d["height"]) == (128, 72)
    assert d["sets"] == [Params().to_dict()]  # no fitted parameters yet: the defaults


def test_time_lapse_scene_textures(tmp_path):
    from stillwave.io import save_png
    from stillwave.scene import Scene
    from stillwave.viewer.build import build_viewer_from_scene

    dusk = TEST_PARAMS.replace(oc_r=0.5)
    root = _scene(tmp_path, params=(TEST_PARAMS, dusk, TEST_PARAMS))
    scene = Scene.open(root)
    _, _, rf = synthetic_scene(64, 36)
    save_png(root / "reflection.1.png", rf[::-1].copy())
    scene.meta["files"]["reflection.1"] = "reflection.1.png"
    scene.save()
    d = _data(build_viewer_from_scene(root, ViewerSettings(grid=16)))
    assert len(d["sets"]) == 3 and len(d["photos"]) == 3 and len(d["reflections"]) == 3
    assert d["reflections"][1] != d["reflections"][0] == d["reflections"][2]
    assert d["photos"][0] == d["photos"][1]


def test_view_serve_subprocess(tmp_path):
    """`stillwave view DIR --serve --port 0` prints its 127.0.0.1 URL and serves the page there."""
    import os
    import subprocess
    import sys

    scene = _scene(tmp_path)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "stillwave", "view", str(scene), "--serve", "--port", "0", "--grid", "16"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = proc.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        assert m, line + proc.stderr.read() if proc.poll() is not None else line
        with urllib.request.urlopen(m.group(0), timeout=10) as r:
            page = r.read().decode()
        assert '<canvas id="view">' in page and '"grid":16' in page
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_cli_params_set_and_missing_reflection(tmp_path, capsys):
    from stillwave.params import dump_params_file
    from stillwave.scene import Scene

    scene = _scene(tmp_path)
    meta = Scene.open(scene)
    (scene / meta.meta["files"].pop("reflection")).unlink()
    meta.save()
    other = TEST_PARAMS.replace(windspeed=11.0)
    dump_params_file(str(tmp_path / "other.json"), other, demo=True)
    out = tmp_path / "v.html"
    assert main(["view", str(scene), "-o", str(out), "--grid", "16", "--params", str(tmp_path / "other.json"),
                 "--set", "fov=70"]) == 0
    assert "mirrored" in capsys.readouterr().err
    d = _data(out.read_text())
    assert d["sets"] == [other.replace(fov=70.0).to_dict()]
    assert main(["view", str(scene), "-o", str(out), "--set", "nonsense=1"]) == 2
