"""A photo that shows no water (a portrait, a room) is refused before any fit, and nothing is
left behind; a water photo of the same small size is not (the segmenter's scene classes,
segment/scenecheck.py)."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from stillwave.cli import main
from stillwave.errors import NoWaterError

skimage_data = pytest.importorskip("skimage.data", reason="scikit-image (the dev extra) holds the no-water photos")


@pytest.mark.parametrize("name", ["astronaut", "retina"])
def test_a_photo_without_water_is_refused_before_the_fit(tmp_path, capsys, name):
    photo = tmp_path / f"{name}.png"
    Image.fromarray(getattr(skimage_data, name)()).save(photo)
    out = tmp_path / "run"
    rc = main(["animate", str(photo), "-o", str(out), "--budget-seconds", "5", "--max-evals", "4", "--no-viewer"])
    err = capsys.readouterr().err
    assert rc == NoWaterError.exit_code, err
    assert "does not look like a photo of water" in err and "--mask" in err
    assert "[4/" not in err, "the fit started"  # [4/6] is the fit's banner
    assert not out.exists(), "a refused run left its folder behind"


def test_the_check_leaves_water_photos_alone(tmp_path):
    from stillwave.animation import example_photo
    from stillwave.io import load_photo
    from stillwave.segment.build import build_water
    from stillwave.segment.infer import segment_water
    from stillwave.segment.scenecheck import INDOOR_CLASSES, NOT_WATER_SCENE, check_water_scene, class_shares

    photo = load_photo(example_photo())
    small = np.asarray(Image.fromarray(photo).resize((512, 320)))
    net = build_water()
    mask = segment_water(small, net=net).mask
    check_water_scene(small, mask, net)  # no error
    shares = class_shares(small, net)
    assert sum(shares.get(c, 0) for c in INDOOR_CLASSES) < NOT_WATER_SCENE / 2
    assert shares["sky"] > 0.3 and shares.get("water", 0) + shares.get("sea", 0) > 0.2
