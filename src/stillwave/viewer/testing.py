"""What the viewer's checks and benchmark share: the headless-chromium launch settings and a
synthetic scene.

The browser is Debian's chromium (``STILLWAVE_CHROMIUM``, default /usr/bin/chromium) driven by
Python Playwright; WebGL2 runs on SwiftShader, i.e. on the CPU. The scene is a sky, a shore with
trees and a white building, and water below the shoreline, with the photo mirrored about the
shore as its reflection texture: every part of the viewer has something to show, with no photo
or network needed.

    from stillwave.viewer.testing import BROWSER_ARGS, CHROMIUM, TEST_PARAMS, synthetic_scene
    browser = playwright.chromium.launch(executable_path=CHROMIUM, headless=True, args=BROWSER_ARGS)
    photo, mask, reflection = synthetic_scene(1280, 720)
"""

from __future__ import annotations

import os

import numpy as np

from ..params import Params

__all__ = ["BROWSER_ARGS", "CHROMIUM", "TEST_PARAMS", "synthetic_scene"]

#: the chromium executable (Debian's; nothing is downloaded)
CHROMIUM = os.environ.get("STILLWAVE_CHROMIUM", "/usr/bin/chromium")
#: headless launch options: WebGL2 on SwiftShader, no background traffic
BROWSER_ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-gpu-driver-bug-workarounds",
]

#: Parameters that show the reflections clearly on a small frame.
TEST_PARAMS = Params(windspeed=5.0, winddir=60.0, choppiness=1.0, height=6.0, angle=86.0, fov=55.0,
                     patch_size=256.0)


def synthetic_scene(w: int = 192, h: int = 108, shore: float = 0.55, seed: int = 1):
    """(photo, mask, reflection) uint8 arrays: the reflection is the photo mirrored about the shore."""
    rng = np.random.default_rng(seed)
    v = (np.arange(h)[:, None] + 0.5) / h
    u = (np.arange(w)[None, :] + 0.5) / w
    photo = np.zeros((h, w, 3), np.float64)
    sky = np.stack([0.45 + 0.3 * v, 0.6 + 0.25 * v, 0.95 - 0.1 * v], -1) * np.ones((1, w, 1))
    photo[:] = sky
    sy = int(round(shore * h))
    # trees of varying height along the shore, and a white building
    tops = sy - (6 + 10 * np.abs(np.sin(u[0] * 17.0)) + 4 * rng.random(w)).astype(int)
    for x in range(w):
        photo[max(tops[x], 0):sy, x] = [0.12, 0.35 + 0.1 * np.sin(x * 0.7), 0.1]
    bx0, bx1 = int(0.62 * w), int(0.72 * w)
    photo[sy - int(0.3 * h):sy, bx0:bx1] = [0.9, 0.85, 0.8]
    photo[sy - int(0.3 * h):sy - int(0.25 * h), bx0:bx1] = [0.7, 0.2, 0.15]
    # the water in the photo: a dark blue-green with some texture
    photo[sy:] = np.array([0.1, 0.25, 0.3]) + 0.05 * rng.random((h - sy, w, 1))
    photo8 = np.clip(photo * 255 + 0.5, 0, 255).astype(np.uint8)
    mask = np.zeros((h, w), np.uint8)
    mask[sy:] = 255
    refl = photo8.copy()
    for y in range(sy, h):
        src = 2 * sy - 1 - y
        refl[y] = photo8[max(src, 0)]
    return photo8, mask, refl
