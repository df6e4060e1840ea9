"""stillwave._guard.run_guard: the run guard shared by `animate` and `timelapse`."""

from __future__ import annotations

import pytest

from stillwave._guard import run_guard
from stillwave.errors import InputError, Interrupted, NoWaterError


def _write(out):
    out.mkdir(parents=True, exist_ok=True)
    (out / "scene.json").write_text("{}")


def test_a_refusal_removes_the_folder_it_created(tmp_path):
    out = tmp_path / "new"
    with pytest.raises(InputError, match="bad"):
        with run_guard(out, interrupted="stopped") as g:
            assert g.created_here
            _write(out)
            raise InputError("bad input")
    assert not out.exists()


def test_a_refusal_keeps_a_folder_that_existed(tmp_path):
    out = tmp_path / "old"
    _write(out)
    with pytest.raises(NoWaterError):
        with run_guard(out, interrupted="stopped") as g:
            assert not g.created_here
            (out / "mask.png").write_text("x")
            raise NoWaterError("no water")
    assert (out / "scene.json").is_file() and (out / "mask.png").is_file()


def test_ctrl_c_becomes_interrupted_and_keeps_the_finished_work(tmp_path):
    out = tmp_path / "new"
    with pytest.raises(Interrupted, match="kept in .*new; rerun with --resume") as e:
        with run_guard(out, interrupted=f"interrupted; kept in {out}; rerun with --resume"):
            _write(out)
            raise KeyboardInterrupt
    assert e.value.__cause__ is None and e.value.__suppress_context__
    assert (out / "scene.json").is_file()


def test_an_interruption_passes_through_unchanged_and_keeps_the_folder(tmp_path):
    out = tmp_path / "new"
    mine = Interrupted("the fit stopped")
    with pytest.raises(Interrupted) as e:
        with run_guard(out, interrupted="other message"):
            _write(out)
            raise mine
    assert e.value is mine
    assert (out / "scene.json").is_file()


def test_a_bug_leaves_the_folder_for_inspection(tmp_path):
    out = tmp_path / "new"
    with pytest.raises(ZeroDivisionError):
        with run_guard(out, interrupted="stopped"):
            _write(out)
            1 / 0
    assert (out / "scene.json").is_file()


def test_a_clean_run_keeps_everything(tmp_path):
    out = tmp_path / "new"
    with run_guard(out, interrupted="stopped"):
        _write(out)
    assert (out / "scene.json").is_file()


def test_after_keep_a_refusal_keeps_the_folder_and_says_resume(tmp_path):
    out = tmp_path / "new"
    with pytest.raises(InputError, match="late") as ei:
        with run_guard(out, interrupted="stopped") as g:
            _write(out)
            g.keep()
            raise InputError("late refusal")
    assert (out / "scene.json").is_file()
    assert any("--resume" in n for n in getattr(ei.value, "__notes__", ()))
