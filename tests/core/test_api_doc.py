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


def test_api_doc_settings_table_lists_every_field():
    """The settings table names every field of every stage's settings class, and no field that
    does not exist (a field added to a dataclass must be documented where users look)."""
    import dataclasses

    import stillwave

    text = DOC.read_text(encoding="utf-8")
    rows = re.findall(r"^\| (`[A-Za-z]+Settings`(?:, `[A-Za-z]+Settings`)*) \| `?[a-z]+`? \| (.*) \|$", text, re.M)
    assert rows, "docs/API.md has no settings table"
    seen = set()
    for classes, fields_text in rows:
        documented = set(re.findall(r"`([a-z_0-9]+)`", fields_text))
        union = set()
        for cls_name in re.findall(r"`([A-Za-z]+Settings)`", classes):
            cls = getattr(stillwave, cls_name)
            fields = {f.name for f in dataclasses.fields(cls)}
            seen.add(cls_name)
            union |= fields
            assert fields <= documented, (cls_name, "undocumented", sorted(fields - documented))
        assert documented <= union, (classes, "no such field", sorted(documented - union))
    for name in ("SegmentSettings", "ReflectSettings", "FitSettings", "VideoSettings", "StillSettings",
                 "ViewerSettings", "AnimateSettings", "TimelapseSettings"):
        assert name in seen, f"{name} is missing from docs/API.md's settings table"


def test_building_the_cli_does_not_import_torch():
    """`stillwave --help` and every one-line refusal must not wait seconds for torch (review R4b)."""
    code = ("import sys; from stillwave.cli import build_parser; build_parser(); "
            "assert 'torch' not in sys.modules, 'torch imported by the CLI parser'")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
