"""OUT/index.html while a batch runs and when it is finished (made from records: fast)."""

from __future__ import annotations

from stillwave.batch.gallery import write_gallery
from stillwave.batch.report import read_records, write_reports
from stillwave.batch.task import new_record


def _records():
    done = dict(new_record("/p/lake.jpg", "lake"), status="done", seconds=60.0, energy=0.42, water_fraction=0.35)
    bad = dict(new_record("/p/<b>.jpg", "b"), status="failed", error_type="InputError", error="<script>x</script>")
    running = dict(new_record("/p/sea.jpg", "sea"), status="running")
    waiting = new_record("/p/pond.jpg", "pond")
    return [done, bad, running, waiting]


def test_a_running_batch_s_page_reloads_and_says_how_far_it_is(tmp_path):
    (tmp_path / "lake").mkdir()
    (tmp_path / "lake" / "viewer.html").write_text("<canvas>")
    page = write_gallery(tmp_path, _records(), finished=False, workers=2).read_text()
    assert 'http-equiv="refresh"' in page
    assert "1 of 4 done, 1 failed, 2 to go (1 running); about 60 s left" in page
    assert 'href="lake/viewer.html"' in page and 'href="lake/loop.mp4"' in page
    assert "<script>" not in page and "&lt;script&gt;" in page  # errors and names are escaped
    assert page.count("<tr><td>") == 3  # the failure, and the two to go


def test_a_finished_page_is_still(tmp_path):
    recs = _records()[:2]
    page = write_gallery(tmp_path, recs, finished=True).read_text()
    assert "refresh" not in page and "1 of 2 done, 1 failed" in page and "viewer.html" not in page


def test_the_reports_read_back(tmp_path):
    recs = _records()
    write_reports(tmp_path, recs, {"animate": {}})
    back = read_records(tmp_path)
    assert list(back) == [r["photo"] for r in recs] and back["/p/lake.jpg"]["energy"] == 0.42
    header = (tmp_path / "batch.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["photo", "scene", "status", "error_type"] and "seconds_fit" in header and "windspeed" in header
    (tmp_path / "batch.json").write_text("{half a file")
    assert read_records(tmp_path) == {}  # unreadable: the scene folders still resume
