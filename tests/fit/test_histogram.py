import cv2
import numpy as np
import pytest

from stillwave.fit.histogram import N_BINS, hellinger, histogram_distance, hsv_histograms


def _cv_hist(img):
    hsv = cv2.cvtColor(img, cv2.COLOR_RGB2HSV)
    # OpenCV's 8-bit hue is 0-180
    return cv2.calcHist([hsv], [0, 1, 2], None, [24, 8, 8], [0, 180, 0, 256, 0, 256])


def _images(seed):
    rng = np.random.default_rng(seed)
    a = rng.integers(0, 256, (64, 80, 3), dtype=np.uint8)
    b = cv2.GaussianBlur(rng.integers(0, 256, (64, 80, 3), dtype=np.uint8), (7, 7), 2)
    return a, b


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bins_match_opencv(seed):
    a, b = _images(seed)
    for img in (a, b):
        ours = hsv_histograms(img)[0].reshape(24, 8, 8)
        np.testing.assert_array_equal(ours, _cv_hist(img))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_hellinger_matches_opencv(seed):
    a, b = _images(seed)
    ref = cv2.compareHist(_cv_hist(a), _cv_hist(b), cv2.HISTCMP_HELLINGER)
    assert histogram_distance(a, b)[0] == pytest.approx(ref, abs=1e-6)


def test_extreme_hues_use_opencv_range():
    # pure red has hue 0, magenta hue 150 (of 180): the last hue bins must be reachable
    img = np.zeros((2, 2, 3), np.uint8)
    img[0, 0] = (255, 0, 0)
    img[0, 1] = (255, 0, 255)
    img[1, 0] = (255, 0, 8)  # hue 179 in OpenCV
    img[1, 1] = (0, 0, 0)
    h = hsv_histograms(img)[0].reshape(24, 8, 8)
    np.testing.assert_array_equal(h, _cv_hist(img))
    assert h[23].sum() == 1


def test_batch_and_identity():
    a, b = _images(3)
    d = histogram_distance(np.stack([a, b, a]), a)
    assert d.shape == (3,)
    assert d[0] == pytest.approx(0.0, abs=1e-7) and d[2] == pytest.approx(0.0, abs=1e-7)
    assert 0 < d[1] <= 1
    assert hsv_histograms(a).shape == (1, N_BINS)
    assert hsv_histograms(a).sum() == 64 * 80


def test_disjoint_histograms_distance_one():
    assert hellinger(np.array([1.0, 0.0]), np.array([0.0, 3.0])) == pytest.approx(1.0)


def test_bad_input():
    with pytest.raises(ValueError):
        hsv_histograms(np.zeros((4, 4), np.uint8))
    with pytest.raises(ValueError):
        hsv_histograms(np.zeros((4, 4, 3), np.float32))
