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
from stillwave.commands.viewer import SERVE_HOST, make_server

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


def test_png_files_travel_as_their_bytes_only_when_they_hold_the_pixels(tmp_path):
    """viewer.build.png_file_uri: a plain 8-bit PNG whose pixels are the array goes into the page
    as its own bytes; one with a gamma chunk (a browser would apply it), of other pixels, another
    size or channel count, or not a PNG, is refused (the caller encodes the array)."""
    import base64
    import io as _io

    from PIL import Image

    from stillwave.io import save_png
    from stillwave.viewer.build import png_file_uri

    ph, m, _ = synthetic_scene(64, 36)
    save_png(tmp_path / "p.png", ph)
    save_png(tmp_path / "m.png", m)
    uri = png_file_uri(tmp_path / "p.png", ph)
    assert uri == "data:image/png;base64," + base64.b64encode((tmp_path / "p.png").read_bytes()).decode("ascii")
    back = np.asarray(Image.open(_io.BytesIO(base64.b64decode(uri.split(",", 1)[1]))))
    assert np.array_equal(back, ph)
    assert png_file_uri(tmp_path / "m.png", m) is not None
    other = ph.copy()
    other[3, 5, 1] ^= 1
    assert png_file_uri(tmp_path / "p.png", other) is None  # one pixel differs
    assert png_file_uri(tmp_path / "p.png", ph[:, :32].copy()) is None  # another size
    assert png_file_uri(tmp_path / "m.png", ph) is None  # grey file, colour array
    import struct
    import zlib

    raw = (tmp_path / "p.png").read_bytes()
    gama = b"gAMA" + struct.pack(">I", 45455)
    chunk = struct.pack(">I", 4) + gama + struct.pack(">I", zlib.crc32(gama))
    (tmp_path / "g.png").write_bytes(raw[:33] + chunk + raw[33:])  # after the signature and IHDR
    assert np.array_equal(np.asarray(Image.open(tmp_path / "g.png")), ph)  # the same pixels, but a gamma
    assert png_file_uri(tmp_path / "g.png", ph) is None
    Image.fromarray(ph).save(tmp_path / "j.jpg")
    assert png_file_uri(tmp_path / "j.jpg", ph) is None
    assert png_file_uri(None, ph) is None


def test_time_lapse_page_shows_the_scene_files_pixels(tmp_path):
    """The page of a time-lapse scene: every image decodes to the scene's arrays, whether it
    travelled as the file's own bytes or was encoded."""
    import base64
    import io as _io

    from PIL import Image

    from stillwave.io import save_png
    from stillwave.scene import Scene
    from stillwave.viewer.build import build_viewer_from_scene

    root = _scene(tmp_path, params=(TEST_PARAMS, TEST_PARAMS.replace(oc_r=0.5)))
    scene = Scene.open(root)
    ph, _, rf = synthetic_scene(64, 36)
    scene.set_look(1, photo=ph[::-1].copy(), reflection=rf[:, ::-1].copy(), source="test")
    d = _data(build_viewer_from_scene(root, ViewerSettings(grid=16)))

    def img(uri):
        return np.asarray(Image.open(_io.BytesIO(base64.b64decode(uri.split(",", 1)[1]))).convert("RGB"))

    scene = Scene.open(root)
    for i in range(2):
        assert np.array_equal(img(d["photos"][i]), scene.look_photo(i))
        assert np.array_equal(img(d["reflections"][i]), scene.look_reflection(i))
    assert np.array_equal(np.asarray(Image.open(_io.BytesIO(base64.b64decode(d["mask"].split(",", 1)[1])))), scene.mask())
    # the look's PNG files travel as they are
    assert d["photos"][1].endswith(base64.b64encode(scene.path("photo.1").read_bytes()).decode("ascii")[-40:])
