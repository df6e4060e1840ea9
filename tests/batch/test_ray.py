"""The same batch through a local Ray cluster (ray.init(num_cpus=2)) gives the same files as the
local workers, for the same seeds."""

from __future__ import annotations

import json

import pytest

from .helpers import small_settings

ray = pytest.importorskip("ray", reason='Ray is not installed (pip install "stillwave[ray]")')

#: The files a scene's run makes that hold no timing or date.
SAME = ("photo.jpg", "mask.png", "reflection.png", "best.png", "loop.mp4")


def test_ray_gives_the_local_workers_files(local_batch, three_photos, tmp_path):
    import stillwave
    from stillwave.batch import BatchSettings

    local, _ = local_batch
    ray.init(num_cpus=2, include_dashboard=False, logging_level="warning", log_to_driver=False)
    try:
        res = stillwave.batch([three_photos], tmp_path / "out", BatchSettings(ray="local", threads=1), small_settings())
    finally:
        ray.shutdown()
    assert res.counts()["done"] == 1 and res.counts()["failed"] == 2
    by = {r["scene"]: r for r in res.records}
    assert by["grey"]["error_type"] == "NoWaterError" and by["broken"]["error_type"] == "InputError"
    a, b = local.out / "lake", res.out / "lake"
    sa, sb = (json.loads((d / "scene.json").read_text()) for d in (a, b))
    # the fit is seeded and stops after max_evals; the same evaluations give the same parameters,
    # and from them the same video, byte for byte
    assert sa["fit"]["evals"] == sb["fit"]["evals"] and sa["params"] == sb["params"]
    for name in SAME:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    assert (res.out / "index.html").is_file() and (res.out / "_gallery" / "lake.still.jpg").is_file()
