"""Dim channels revived (ReflectSettings.dim_channel): a channel whose mean over the water
is far below the brightest one's (the red of a deep blue lake) takes its structure from the
luminance instead of its own near-black noise; its mean, and every bright channel, stay."""

from __future__ import annotations

import numpy as np
import pytest

from stillwave.errors import InputError
from stillwave.reflect.infer import predict_reflection, revive_dim_channels
from stillwave.reflect.settings import ReflectSettings


def _blue_lake(h=96, w=128, seed=0):
    """A reflection's structure (bright bands of snow, dark rock) in green and blue; red is a few
    levels of noise that knows nothing of it."""
    rng = np.random.default_rng(seed)
    structure = 0.5 + 0.4 * np.sin(np.linspace(0, 6 * np.pi, w))[None, :] * np.ones((h, 1))
    tex = np.empty((h, w, 3), np.float32)
    tex[..., 0] = 0.02 + 0.02 * rng.random((h, w))
    tex[..., 1] = 0.5 * structure
    tex[..., 2] = 0.8 * structure
    water = np.zeros((h, w), bool)
    water[h // 3 :] = True
    return tex, water, structure


def _corr(a, b):
    a, b = a - a.mean(), b - b.mean()
    return float((a * b).sum() / np.sqrt((a * a).sum() * (b * b).sum()))


def test_a_dim_channel_takes_the_luminances_structure_and_keeps_its_mean():
    tex, water, structure = _blue_lake()
    out = revive_dim_channels(tex, water, 0.4)
    assert _corr(tex[..., 0][water], structure[water]) < 0.2  # before: noise
    assert _corr(out[..., 0][water], structure[water]) > 0.9  # after: the reflection's bands
    np.testing.assert_allclose(out[water].mean(axis=0), tex[water].mean(axis=0), rtol=1e-4)
    np.testing.assert_array_equal(out[..., 1:], tex[..., 1:])  # the bright channels are untouched


def test_channels_above_the_threshold_are_unchanged():
    tex, water, _ = _blue_lake()
    tex[..., 0] += 0.3  # red's mean now about 0.32 of blue's 0.4 + ...: above a threshold of 0.3
    r = tex[water].mean(axis=0)
    assert r[0] / r.max() > 0.3
    np.testing.assert_array_equal(revive_dim_channels(tex, water, 0.3), tex)
    np.testing.assert_array_equal(revive_dim_channels(tex, water, 0.0), tex)  # 0 = off


def test_the_revival_grows_as_the_channel_dims():
    """w = 1 - r / threshold: a channel just under the threshold changes a little, a black one
    becomes the luminance's structure at its own (tiny) mean."""
    tex, water, structure = _blue_lake()
    near = tex.copy()
    near[..., 0] = 0.39 * 0.8 * structure.mean() + 0.02 * np.random.default_rng(3).random(near.shape[:2])
    d_near = np.abs(revive_dim_channels(near, water, 0.4)[..., 0] - near[..., 0])[water].mean()
    d_far = np.abs(revive_dim_channels(tex, water, 0.4)[..., 0] - tex[..., 0])[water].mean()
    assert d_near < 0.1 * near[..., 0][water].mean()
    assert d_far > 0.3 * tex[..., 0][water].mean()


def test_predict_reflection_revives_the_dim_channel():
    tex, water, structure = _blue_lake(192, 256)
    photo = np.clip(np.round(tex * 255), 0, 255).astype(np.uint8)
    mask = (water * 255).astype(np.uint8)
    same = lambda t: t.copy()  # noqa: E731 (a stand-in network: its input back)
    off = predict_reflection(photo, mask, same, ReflectSettings(work_size=0, photo_share=0.0, dim_channel=0.0))
    on = predict_reflection(photo, mask, same, ReflectSettings(work_size=0, photo_share=0.0, dim_channel=0.4))
    assert _corr(off[..., 0][water].astype(float), structure[water]) < 0.2
    assert _corr(on[..., 0][water].astype(float), structure[water]) > 0.9
    assert abs(float(on[..., 0][water].mean()) - float(off[..., 0][water].mean())) < 1.0


@pytest.mark.parametrize("value", [-0.1, 1.0, 1.5])
def test_bad_thresholds_are_refused(value):
    with pytest.raises(InputError):
        ReflectSettings(dim_channel=value).validate()
    tex, water, _ = _blue_lake()
    with pytest.raises(ValueError):
        revive_dim_channels(tex, water, value)


def test_off_by_default():
    """Off by default (docs/REFLECT.md: the automatic still of the authors' glacier lake came out
    paler with it)."""
    assert ReflectSettings().dim_channel == 0.0
