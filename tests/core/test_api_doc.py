"""docs/API.md's snippet runs as written (read from the file, so the doc cannot drift), and the
package fronts expose exactly their public names without importing torch or numba."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[2] / "docs" / "API.md"


def _snippet() -> str:
    m = re.search(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)
    assert m, "docs/API.md has no python snippet"
    return m.group(1)


@pytest.mark.slow
def test_api_doc_snippet_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    exec(compile(_snippet(), str(DOC), "exec"), {"__name__": "api_doc"})
    out = tmp_path / "lake"
    for name in ("scene.json", "mask.png", "mask_sheet.jpg", "reflection.png", "fit.jsonl", "fit.png", "best.png",
                 "loop.mp4", "still.png", "viewer.html"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    assert "energy" in capsys.readouterr().out


def test_import_stillwave_is_light():
    code = ("import sys, stillwave, stillwave.segment, stillwave.reflect, stillwave.fit, stillwave.render, "
            "stillwave.viewer; bad = [m for m in ('torch', 'numba') if m in sys.modules]; assert not bad, bad")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_facades_expose_their_names():
    import stillwave
    import stillwave.fit
    import stillwave.reflect
    import stillwave.render
    import stillwave.segment
    import stillwave.viewer

    for mod in (stillwave, stillwave.segment, stillwave.reflect, stillwave.fit, stillwave.render, stillwave.viewer):
        assert sorted(mod.__all__) == sorted(set(mod.__all__)), mod.__name__
        for name in mod.__all__:
            assert getattr(mod, name) is not None, (mod.__name__, name)
    for name in ("animate", "Scene", "create_scene", "StillwaveError", "AnimateSettings", "SegmentSettings",
                 "ReflectSettings", "FitSettings", "VideoSettings", "StillSettings", "ViewerSettings"):
        assert name in stillwave.__all__
