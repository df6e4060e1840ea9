"""The soft camera prior (lens fov, EXIF 35-mm equivalent, height and pitch) and the
final decision over several views of the sea."""

import math

import numpy as np
import pytest

from stillwave.fit.priors import (CAMERA_PRIOR_WEIGHT, FOV_BAND_LANDSCAPE, FOV_BAND_PORTRAIT, CameraPrior, exif_vfov,
                                  vfov_from_35mm)
from stillwave.errors import InputError
from stillwave.fit.search import GeometryProblem, camera_prior, final_view_energies
from stillwave.fit.settings import FitSettings
from stillwave.params import Params


def test_vfov_from_35mm_known_lenses():
    # a 3:2 frame is the 35-mm frame itself: 24 mm high, so 2 atan(12 / f)
    assert vfov_from_35mm(50.0, 3000, 2000) == pytest.approx(math.degrees(2 * math.atan(12 / 50)), rel=1e-9)
    # a phone's 26 mm equivalent, 4:3: 53 deg in landscape, 67 in portrait
    assert vfov_from_35mm(26.0, 4000, 3000) == pytest.approx(53.06, abs=0.05)
    assert vfov_from_35mm(26.0, 3000, 4000) == pytest.approx(67.30, abs=0.05)
    with pytest.raises(ValueError):
        vfov_from_35mm(0.0, 10, 10)


def _jpeg_with_exif(path, size, f35=None, orientation=None, focal=None):
    from PIL import Image

    im = Image.new("RGB", size, (90, 120, 150))
    ex = Image.Exif()
    if orientation is not None:
        ex[0x0112] = orientation
    sub = {}
    if f35 is not None:
        sub[0xA405] = f35
    if focal is not None:
        sub[0x920A] = focal
    if sub:
        ex.get_ifd(0x8769).update(sub)
    im.save(path, exif=ex.tobytes())
    return path


def test_exif_vfov(tmp_path):
    p = _jpeg_with_exif(tmp_path / "a.jpg", (400, 300), f35=26)
    assert exif_vfov(p) == pytest.approx(53.06, abs=0.05)
    # orientation 6 (turned by 90 deg): the upright photo is portrait
    q = _jpeg_with_exif(tmp_path / "b.jpg", (400, 300), f35=26, orientation=6)
    assert exif_vfov(q) == pytest.approx(67.30, abs=0.05)
    # FocalLength without the 35-mm equivalent says nothing about the angle; nor does no EXIF
    assert exif_vfov(_jpeg_with_exif(tmp_path / "c.jpg", (400, 300), focal=7.0)) is None
    assert exif_vfov(_jpeg_with_exif(tmp_path / "d.jpg", (400, 300))) is None
    # failure cases: not an image, a missing file
    (tmp_path / "e.jpg").write_text("not a jpeg")
    assert exif_vfov(tmp_path / "e.jpg") is None
    assert exif_vfov(tmp_path / "nope.jpg") is None


def test_exif_of_the_authors_10a():
    """The authors' 10a: iPhone XS Max, tele lens (6.0 mm = 52 mm equivalent) with a 3.14x digital
    zoom, FocalLengthIn35mmFilm 162: a 12 deg vertical view of the portrait image."""
    from pathlib import Path

    p = Path(__file__).resolve().parents[2] / ".." / "shared" / "authors-demo" / "10a" / "org1.jpg"
    if not p.is_file():
        pytest.skip("../shared/authors-demo absent")
    fov = exif_vfov(p)
    assert fov == pytest.approx(12.2, abs=0.1)
    c = CameraPrior.for_photo(3024, 4032, fov)
    assert c.fov_band == (45.0, 55.0)  # clipped to the renderer's 45, the band keeps its width
    assert c.penalty(Params(fov=46.1, height=55.2, angle=81.7)) == 0.0  # the authors' set


def test_camera_prior_bands_and_penalty():
    land, port = CameraPrior.for_photo(1000, 667), CameraPrior.for_photo(667, 1000)
    assert land.fov_band == FOV_BAND_LANDSCAPE and port.fov_band == FOV_BAND_PORTRAIT
    w = CAMERA_PRIOR_WEIGHT
    inside = Params(fov=50.0, height=40.0, angle=88.0)
    assert land.penalty(inside) == 0.0
    assert land.penalty(inside.replace(fov=70.0)) == pytest.approx(w * 1.0)
    assert port.penalty(inside.replace(fov=70.0)) == 0.0
    assert land.penalty(inside.replace(fov=84.0)) == pytest.approx(w * 2.4 ** 2)
    assert land.penalty(inside.replace(height=7.5)) == pytest.approx(w * 1.0)  # one octave below 15
    assert land.penalty(inside.replace(angle=55.0)) == pytest.approx(w * 1.0)
    assert land.penalty(inside.replace(fov=70.0, height=7.5)) == pytest.approx(2 * w)
    # monotone away from the band
    ps = [land.penalty(inside.replace(fov=f)) for f in (60, 65, 70, 80, 90)]
    assert all(a < b for a, b in zip(ps, ps[1:]))
    assert CameraPrior.for_photo(1000, 667, weight=0.0).penalty(inside.replace(fov=90.0)) == 0.0
    e = CameraPrior.for_photo(1000, 667, exif_fov=80.0)
    assert e.fov_band == (75.0, 85.0) and e.penalty(inside.replace(fov=80.0)) == 0.0 and e.penalty(inside) > 0


def test_camera_prior_in_the_problem(synth):
    images = synth[0]

    class _Cov:  # an energy stand-in: full coverage
        def coverage(self, p):
            return 1.0

    cam = camera_prior(images, FitSettings(camera_prior=CAMERA_PRIOR_WEIGHT))
    assert cam is not None and cam.weight == CAMERA_PRIOR_WEIGHT
    assert camera_prior(images, FitSettings()) is None  # off by default
    assert camera_prior(images, FitSettings(camera_prior=0.0)) is None
    g = GeometryProblem(_Cov(), Params(), camera=cam)
    wide = Params(fov=85.0, height=40.0, angle=88.0)
    assert g.prior(wide) == pytest.approx(cam.penalty(wide)) and g.prior(wide) > 0.2
    assert GeometryProblem(_Cov(), Params()).prior(wide) == 0.0
    with pytest.raises(InputError):
        FitSettings(camera_prior=-1.0)
    with pytest.raises(InputError):
        FitSettings(final_views=0)


def test_final_views(synth, backbone, truth):
    from stillwave.fit.energy import Energy

    images = synth[0]
    final = Energy(images, "tiny", backbone=backbone)
    assert final_view_energies(images, FitSettings(), final, backbone) == [final]
    vs = final_view_energies(images, FitSettings(final_energy="tiny", final_views=3), final, backbone)
    assert len(vs) == 3 and vs[0] is final and [v.time for v in vs] == pytest.approx([0.0, 8 / 3, 16 / 3])
    g = final_view_energies(images, FitSettings(final_energy="tiny", final_views=2, final_grid=256), final, backbone)
    assert len(g) == 2 and all(v.variant.grid == 256 for v in g) and g[0] is not final
    # the views are other seas: a parameter set scores differently in each; the decision takes the mean
    from stillwave.fit.search import _view_energy

    e = [float(v([truth]).energy[0]) for v in vs]
    assert len(set(np.round(e, 6))) == 3
    assert _view_energy(vs, final, truth, final([truth])) == pytest.approx(np.mean(e), abs=1e-6)
    assert _view_energy([final], final, truth, final([truth])) == pytest.approx(e[0], abs=1e-6)


def test_bf16_only_where_native(monkeypatch):
    """oneDNN accepts bf16 on plain AVX-512 but emulates it (6x slower than float32 there): the CPU's
    flags decide; without readable flags a timing does."""
    import torch

    from stillwave.fit import dists

    if not (torch.backends.mkldnn.is_available() and torch.ops.mkldnn._is_mkldnn_bf16_supported()):
        pytest.skip("oneDNN has no bf16 on this CPU at all")
    for flags, want in (({"avx512f", "avx2"}, False), ({"avx512f", "avx512_bf16"}, True), ({"amx_bf16"}, True)):
        dists.bf16_supported.cache_clear()
        monkeypatch.setattr(dists, "_cpu_flags", lambda f=flags: f)
        assert dists.bf16_supported() is want
    dists.bf16_supported.cache_clear()
    monkeypatch.setattr(dists, "_cpu_flags", lambda: None)
    monkeypatch.setattr(dists, "_bf16_faster", lambda: False)
    assert dists.bf16_supported() is False
    dists.bf16_supported.cache_clear()


def test_process_age():
    from stillwave.fit.stage import process_age

    a = process_age()
    assert 0.0 < a < 3600.0  # this test process started before the test, and not an hour ago


def test_refinement_does_not_start_a_batch_past_the_budget(synth, backbone, monkeypatch):
    """The refinement's Evaluator is new: it gets the measured cost of a full evaluation, so its first
    batch (the whole population) is not started when it would overrun the time left."""
    from stillwave.fit import search

    seen = {}
    real = search._refine

    def spy(*a, **k):
        seen["per_eval"] = k.get("per_eval")
        return real(*a, **k)

    images = synth[0]
    # first a short fit of the same shape, unbudgeted: a fresh checkout compiles its numba kernels
    # here (25 s in CI's clean clone), which no budget bounds and this test is not about
    search.estimate_params(images, FitSettings(max_evals=24, energy="tiny", refine="cheap",
                                             final_energy="cheap", screen=8), backbone=backbone)
    monkeypatch.setattr(search, "_refine", spy)
    cfg = FitSettings(budget_seconds=12.0, energy="tiny", refine="cheap", final_energy="cheap", screen=8)
    r = search.estimate_params(images, cfg, backbone=backbone)
    assert seen["per_eval"] is not None and seen["per_eval"] > 0
    assert r.seconds <= 12.0 + 2.0


def test_best_ranks_with_the_prior_and_reports_the_energy_without_it():
    """The search ranks energy + penalties; the state file and on_best get the metric's own energy
    (what `stillwave energy` prints for the saved set), not the penalised one."""
    from types import SimpleNamespace

    class _E:
        def coverage(self, p):
            return 1.0

        def score(self, frames, fine=None):
            return SimpleNamespace(energy=np.asarray(frames, float))

    cam = CameraPrior.for_photo(1000, 667)
    g = GeometryProblem(_E(), Params(), camera=cam)
    wide, normal = Params(fov=85.0, height=40.0, angle=88.0), Params(fov=50.0, height=40.0, angle=88.0)
    e = g.score(([0.30, 0.40], [wide, normal], np.zeros((2, 8)), None))
    assert e[0] == pytest.approx(0.30 + cam.penalty(wide)) and e[1] == pytest.approx(0.40)
    assert g.best[0][2] is normal  # 0.40 beats 0.30 + 0.31
    assert g.raw_energy(g.best[0]) == pytest.approx(0.40) and g.raw_energy(g.best[1]) == pytest.approx(0.30)
