import numpy as np
import pytest

from stillwave.params import Params


TRUTH = Params(windspeed=9.0, winddir=40.0, choppiness=1.2, height=6.0, angle=82.0, fov=60.0,
               oc_r=0.08, oc_g=0.18, oc_b=0.24, sh0_r=1.3, sh0_g=1.5, sh0_b=1.8, patch_size=700.0)


@pytest.fixture(scope="session")
def synth():
    """A small synthetic scene (96 x 72) of known parameters: (SceneImages, photo, mask, reflection)."""
    from stillwave.fit.synthetic import procedural_backdrop, synthetic_scene

    return synthetic_scene(TRUTH, procedural_backdrop(96, 72, 1), grid=128)


@pytest.fixture(scope="session")
def backbone():
    from stillwave.fit.dists import load_backbone

    return load_backbone("hed")


@pytest.fixture
def scene_dir(tmp_path, synth):
    from stillwave.io import save_png
    from stillwave.scene import create_scene

    _, photo, mask, refl = synth
    save_png(tmp_path / "in.png", photo)
    save_png(tmp_path / "m.png", mask)
    save_png(tmp_path / "r.png", refl)
    create_scene(tmp_path / "in.png", tmp_path / "scene", mask_path=tmp_path / "m.png", reflection_path=tmp_path / "r.png")
    return tmp_path / "scene"


@pytest.fixture(scope="session")
def truth():
    """The parameters the ``synth`` scene was rendered with."""
    return TRUTH
