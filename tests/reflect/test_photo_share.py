"""The photo's share of the texture (ReflectSettings.photo_share): the network's texture
mixed with the photo de-rippled inside the water and brought to the texture's mean colour."""

from __future__ import annotations

import numpy as np
import pytest

from stillwave.errors import InputError
from stillwave.reflect.infer import mix_photo, predict_reflection
from stillwave.reflect.settings import ReflectSettings


def _scene(h=120, w=160, seed=0):
    rng = np.random.default_rng(seed)
    photo = np.zeros((h, w, 3), np.uint8)
    photo[: h // 2] = (250, 250, 250)  # bright land above
    photo[h // 2 :] = rng.integers(20, 60, (h - h // 2, w, 3))  # dark, noisy water below
    weight = np.zeros((h, w), np.float32)
    weight[h // 2 :] = 1.0
    return photo, weight, weight >= 0.5


def test_share_zero_is_the_network_alone():
    photo, weight, water = _scene()
    tex = np.random.default_rng(1).random((*water.shape, 3)).astype(np.float32)
    np.testing.assert_array_equal(mix_photo(tex, photo, weight, water, 0.0, 2.0), tex)


def test_the_photo_share_takes_the_textures_mean_colour_per_channel():
    photo, weight, water = _scene()
    tex = np.zeros((*water.shape, 3), np.float32)
    tex[...] = (0.6, 0.3, 0.9)
    out = mix_photo(tex, photo, weight, water, 1.0, 0.0)
    np.testing.assert_allclose(out[water].mean(axis=0), (0.6, 0.3, 0.9), rtol=1e-3)
    # the structure is the photo's: the water's pixel-to-pixel variation is kept (no blur asked)
    p = photo.astype(np.float32)[water] / 255.0
    np.testing.assert_allclose(out[water][:, 0] / out[water][:, 0].mean(), p[:, 0] / p[:, 0].mean(), rtol=1e-4)


def test_the_blur_stays_inside_the_water():
    """The bright land above must not bleed into the water's top rows (a plain blur would)."""
    photo, weight, water = _scene()
    tex = np.full((*water.shape, 3), 0.2, np.float32)
    out = mix_photo(tex, photo, weight, water, 1.0, 64.0)  # a wide blur: 7.5 px at 120 lines
    top, rest = out[60:62][water[60:62]].mean(), out[80:][water[80:]].mean()
    assert abs(top - rest) < 0.02 * rest
    # and the blur removes the ripples' noise
    assert out[water].std() < 0.5 * (photo.astype(np.float32)[water] / 255.0).std() * (0.2 / (photo[water].mean() / 255.0))


def test_predict_reflection_mixes_the_photo_in():
    photo, weight, water = _scene(240, 320, seed=2)
    mask = (weight * 255).astype(np.uint8)
    const = lambda t: np.full(t.shape, 0.5, np.float32)  # noqa: E731 (a stand-in network: one flat grey)
    flat = predict_reflection(photo, mask, const, ReflectSettings(work_size=0, photo_share=0.0))
    mixed = predict_reflection(photo, mask, const, ReflectSettings(work_size=0, photo_share=0.5, photo_blur=0.0))
    w = water
    assert flat[w].std() < 1.0  # the network alone: flat
    assert mixed[w].std() > 2.0  # half of the photo's own variation comes in
    assert abs(float(mixed[w].mean()) - float(flat[w].mean())) < 2.0  # at the network's brightness


@pytest.mark.parametrize("kw", [{"photo_share": -0.1}, {"photo_share": 1.5}, {"photo_blur": -1.0}])
def test_bad_settings_are_refused(kw):
    with pytest.raises(InputError):
        ReflectSettings(**kw).validate()
    photo, weight, water = _scene()
    with pytest.raises(ValueError):
        mix_photo(np.zeros((*water.shape, 3), np.float32), photo, weight, water, kw.get("photo_share", 0.5),
                  kw.get("photo_blur", 2.0))


def test_the_default_takes_half_of_the_photo():
    """The shipped default (docs/REFLECT.md): half the network, half the photo."""
    assert ReflectSettings().photo_share == 0.5
    assert ReflectSettings().photo_blur == 2.0
