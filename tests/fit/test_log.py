"""fit.jsonl is written atomically (README: every file), and read_log says what it skips."""

import json
import os

import pytest

from stillwave.fit.stage import _Log, read_log


def test_log_is_renamed_into_place_at_close(tmp_path):
    p = tmp_path / "fit.jsonl"
    p.write_text('{"evals": 1}\n')
    log = _Log(p, append=False)
    log.write({"evals": 2})
    assert p.read_text() == '{"evals": 1}\n'  # the old log stands until the new one is complete
    log.close()
    assert [r["evals"] for r in read_log(p)] == [2]
    assert sorted(os.listdir(tmp_path)) == ["fit.jsonl"]  # no temporary left


def test_log_append_keeps_the_old_lines(tmp_path):
    p = tmp_path / "fit.jsonl"
    p.write_text('{"evals": 1}\n')
    log = _Log(p, append=True)
    log.write({"evals": 2})
    log.close()
    assert [r["evals"] for r in read_log(p)] == [1, 2]
    assert oct(p.stat().st_mode & 0o777) != oct(0o600)  # an ordinary file, not mkstemp's 0600


def test_read_log_warns_and_keeps_the_good_lines_after_a_bad_one(tmp_path):
    p = tmp_path / "fit.jsonl"
    p.write_text("\n".join([json.dumps({"evals": 1}), '{"evals": 2, "be', json.dumps({"evals": 3}), "[1]", ""]))
    with pytest.warns(RuntimeWarning, match=r"skipped 2 line.*line 2, 4"):
        recs = read_log(p)
    assert [r["evals"] for r in recs] == [1, 3]


def test_read_log_quiet_on_a_good_log(tmp_path, recwarn):
    p = tmp_path / "fit.jsonl"
    p.write_text(json.dumps({"evals": 1}) + "\n")
    assert read_log(p) == [{"evals": 1}]
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]
    assert read_log(tmp_path / "none.jsonl") == []
