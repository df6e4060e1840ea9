"""Which photos a batch takes and the scene folders it gives them (no animation: fast)."""

from __future__ import annotations

import pytest

from stillwave.batch import BatchSettings, find_photos, scene_names


def test_folders_are_searched_recursively_files_are_taken_as_given(tmp_path):
    d = tmp_path / "in"
    (d / "sub").mkdir(parents=True)
    (d / ".hidden").mkdir()
    for f in ("a.jpg", "b.PNG", "notes.txt", "sub/c.jpeg", ".hidden/d.jpg", ".e.jpg"):
        (d / f).write_bytes(b"x")
    (d / "out" / "scene").mkdir(parents=True)  # the batch's own folder inside the photos': skipped
    (d / "out" / "scene" / "photo.jpg").write_bytes(b"x")
    got = find_photos([d, d / "a.jpg", tmp_path / "missing.jpg"], d / "out")
    assert [p.split("/in/")[-1] if "/in/" in p else p.rsplit("/", 1)[-1] for p in got] == \
        ["a.jpg", "b.PNG", "sub/c.jpeg", "missing.jpg"]


def test_names_are_unique_safe_and_stable():
    photos = ["/x/lake.jpg", "/y/lake.jpg", "/x/Lake.png", "/x/été à l'eau.jpg", "/x/index.html.jpg", "/x/_gallery.jpg"]
    names = scene_names(photos)
    assert len({n.lower() for n in names.values()}) == len(photos)
    assert names["/x/été à l'eau.jpg"] == "ete_a_l_eau"
    assert all(n.startswith("lake-") or n.startswith("Lake-") for p, n in names.items() if "ake" in p)
    # the batch's own files and folders are no scene's name
    assert names["/x/_gallery.jpg"] != "_gallery" and names["/x/index.html.jpg"].startswith("index.html-")
    assert scene_names(photos) == names  # the same inputs, the same names
    # a rerun with one more photo keeps every name it gave (batch.json holds them)
    more = scene_names(photos + ["/z/lake.jpg", "/z/pond.jpg"], names)
    assert {p: more[p] for p in photos} == names
    assert more["/z/pond.jpg"] == "pond" and more["/z/lake.jpg"] not in names.values()


def test_a_unique_stem_is_the_name():
    assert scene_names(["/a/sea.jpg", "/b/lake.jpg"]) == {"/a/sea.jpg": "sea", "/b/lake.jpg": "lake"}


@pytest.mark.parametrize("workers, threads, cores, mem_gb, expect", [
    (0, 0, 2, 128, (2, 1)), (2, 0, 2, 128, (2, 1)), (1, 0, 2, 128, (1, 2)), (0, 0, 16, 128, (16, 1)),
    (0, 0, 16, 16, (6, 2)), (3, 0, 16, 128, (3, 5)), (4, 1, 2, 128, (4, 1)), (8, 0, 16, 128, (3, 5)),
])
def test_workers_times_threads_fit_the_cores_and_the_memory(monkeypatch, workers, threads, cores, mem_gb, expect):
    import stillwave.batch.settings as st

    monkeypatch.setattr(st, "cpu_count", lambda: cores)
    monkeypatch.setattr(st, "memory_mb", lambda: mem_gb * 1024)
    n_photos = 3 if (workers, cores) == (8, 16) else 100
    assert BatchSettings(workers=workers, threads=threads).plan(n_photos) == expect


def test_a_worker_s_libraries_take_its_thread_limit():
    import subprocess
    import sys

    code = ("from stillwave.batch.task import limit_threads; limit_threads(1); import torch, numba, cv2; "
            "print(torch.get_num_threads(), numba.get_num_threads(), numba.config.NUMBA_NUM_THREADS)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["1", "1", "1"]
