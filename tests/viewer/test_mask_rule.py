"""The page's water rule is stillwave.masks.is_water: its JS (SW_VIEWER.isWater) and its GLSL
(MASK_WATER) are evaluated on every mask value 0..255 and compared with the Python rule.

The JS runs in node when it is installed (no browser needed), and in the headless chromium of
conftest.py when that is; each engine's case is skipped where it is missing.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from stillwave.masks import WATER_THRESHOLD, is_water
from stillwave.viewer.build import ViewerSettings, build_viewer_html

from .scenes import TEST_PARAMS, synthetic_scene

VIEWER = Path(__file__).resolve().parents[2] / "src" / "stillwave" / "viewer"
VALUES = np.arange(256)

#: Evaluated after the page's code: the JS rule on 0..255, and the assembled GLSL's MASK_WATER.
PROBE = """JSON.stringify({
  wet: Array.from({ length: 256 }, (_, v) => SW_VIEWER.isWater(v)),
  wetBytes: Array.from(new Uint8Array(Array.from({ length: 256 }, (_, v) => v)), (v) => SW_VIEWER.isWater(v)),
  glsl: (SW_GLSL.defineConstants(DATA.constants, DATA.int_constants), SW_GLSL.source("water")),
})"""

#: node: run the page's code in a fresh context without a DOM (main.js, the wiring, stops at the
#: missing document; everything before it has defined its part of SW_VIEWER), then the probe.
NODE_SCRIPT = """
const vm = require("vm");
const input = JSON.parse(require("fs").readFileSync(0, "utf8"));
const ctx = vm.createContext({ DATA: input.data });
let error = null;
try { vm.runInContext(input.code, ctx); } catch (e) { error = String(e); }
if (error !== null && !/document is not defined/.test(error)) {
  console.error("the page's code failed before its wiring: " + error);
  process.exit(1);
}
if (typeof ctx.SW_VIEWER === "undefined" || typeof ctx.SW_VIEWER.isWater !== "function") {
  console.error("the page's code did not define SW_VIEWER.isWater: " + error);
  process.exit(1);
}
process.stdout.write(vm.runInContext(input.probe, ctx));
"""


@pytest.fixture(scope="module")
def page():
    ph, m, rf = synthetic_scene(64, 48)
    html = build_viewer_html(ph, m, rf, TEST_PARAMS, ViewerSettings(grid=16))
    data = json.loads(re.search(r'<script type="application/json" id="sw-data">(.*?)</script>', html, re.S).group(1))
    code = re.search(r"<script>\n(.*)</script>", html, re.S).group(1).replace("<\\/script", "</script")
    return {"data": data, "code": code}


def _run_node(page) -> dict:
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed")
    out = subprocess.run([node, "-e", NODE_SCRIPT], input=json.dumps({**page, "probe": PROBE}),
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def _run_chromium(page, request) -> dict:
    browser = request.getfixturevalue("browser")  # skips where chromium or playwright is missing
    p = browser.new_page()
    try:
        p.add_script_tag(content="var DATA = " + json.dumps(page["data"]) + ";")
        # main.js (the wiring) fails without the page's DOM: a page error, after the modules ran
        p.add_script_tag(content=page["code"])
        return json.loads(p.evaluate(PROBE))
    finally:
        p.close()


@pytest.fixture(params=["node", "chromium"])
def probed(request, page) -> dict:
    return _run_node(page) if request.param == "node" else _run_chromium(page, request)


def test_the_pages_js_rule_is_masks_is_water(probed):
    want = is_water(VALUES).tolist()
    assert probed["wet"] == want
    assert probed["wetBytes"] == want  # as the page reads the mask: a Uint8Array's elements


def test_the_pages_glsl_rule_is_masks_is_water(probed):
    # the shaders' MASK_WATER: defined once, in the generated constants, and value / 255 (what an
    # R8 texel reads, in float32) >= it exactly where is_water
    defs = re.findall(r"const float MASK_WATER = ([^;]+);", probed["glsl"])
    assert len(defs) == 1, defs
    mw = np.float32(float(defs[0]))
    assert np.array_equal((VALUES / 255.0).astype(np.float32) >= mw, is_water(VALUES))
    assert re.search(r">= MASK_WATER", probed["glsl"])


def test_no_viewer_file_writes_the_threshold_by_hand():
    # the threshold reaches the page only from Python: no 128 (or 127.5) in the JS or GLSL, and
    # the JS tests a mask value only through SW_VIEWER.isWater (core.js, its one definition)
    files = sorted(VIEWER.glob("*.js")) + sorted(VIEWER.glob("js/*.js")) + sorted(VIEWER.glob("glsl/*.js"))
    assert len(files) > 20
    for f in files:
        text = f.read_text()
        assert not re.search(rf"\b{WATER_THRESHOLD}\b|\b{re.escape(str(WATER_THRESHOLD - 0.5))}\b", text), f
        assert "const float MASK_WATER" not in text, f
        if f.name != "core.js":
            assert "MASK_THRESHOLD" not in text, f
