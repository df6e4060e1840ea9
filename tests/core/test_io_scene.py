from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from stillwave.errors import InputError
from stillwave.io import atomic_write_bytes, load_mask, load_photo
from stillwave.scene import Scene, create_scene


def _photo(h=40, w=60):
    y, x = np.mgrid[0:h, 0:w]
    return np.stack([x * 4 % 256, y * 6 % 256, (x + y) % 256], -1).astype(np.uint8)


def test_modes_are_read_as_rgb8(tmp_path):
    a = _photo()
    cases = {
        "rgb.png": Image.fromarray(a),
        "rgba.png": Image.fromarray(np.dstack([a, np.full(a.shape[:2], 128, np.uint8)])),
        "gray.png": Image.fromarray(a[..., 0]),
        "pal.png": Image.fromarray(a).convert("P"),
        "cmyk.jpg": Image.fromarray(a).convert("CMYK"),
    }
    for name, im in cases.items():
        im.save(tmp_path / name)
        out = load_photo(tmp_path / name)
        assert out.shape == (40, 60, 3) and out.dtype == np.uint8, name
    assert np.array_equal(load_photo(tmp_path / "rgb.png"), a)
    assert np.array_equal(load_photo(tmp_path / "rgba.png"), a)
    assert np.abs(load_photo(tmp_path / "cmyk.jpg").astype(int) - a).mean() < 12


def test_16bit_png(tmp_path):
    import cv2

    a16 = (_photo().astype(np.uint16) * 257)
    cv2.imwrite(str(tmp_path / "p16.png"), a16[..., ::-1])
    out = load_photo(tmp_path / "p16.png")
    assert np.array_equal(out, _photo())
    g16 = a16[..., 0]
    cv2.imwrite(str(tmp_path / "g16.png"), g16)
    assert np.array_equal(load_photo(tmp_path / "g16.png")[..., 0], _photo()[..., 0])


def test_exif_rotation_is_applied(tmp_path):
    a = _photo(40, 60)
    im = Image.fromarray(a)
    exif = im.getexif()
    exif[0x0112] = 6  # rotate 90 CW to display
    im.save(tmp_path / "rot.jpg", exif=exif.tobytes(), quality=95)
    out = load_photo(tmp_path / "rot.jpg")
    assert out.shape == (60, 40, 3)


@pytest.mark.parametrize("kind", ["missing", "dir", "empty", "text", "truncated", "tiny", "bomb"])
def test_bad_images_are_refused(tmp_path, kind):
    p = tmp_path / "x.jpg"
    if kind == "dir":
        p = tmp_path
    elif kind == "empty":
        p.write_bytes(b"")
    elif kind == "text":
        p.write_text("hello")
    elif kind == "truncated":
        Image.fromarray(_photo(200, 200)).save(p, quality=90)
        p.write_bytes(p.read_bytes()[:600])
    elif kind == "tiny":
        Image.fromarray(_photo(8, 8)).save(p)
    elif kind == "bomb":
        # a valid PNG header claiming 100000 x 100000 pixels
        import struct
        import zlib

        def chunk(t, d):
            return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)

        p = tmp_path / "bomb.png"
        p.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 100000, 100000, 8, 2, 0, 0, 0)) + chunk(b"IEND", b""))
    with pytest.raises(InputError):
        load_photo(p)


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "f.bin"
    target.write_bytes(b"old")

    class Boom(Exception):
        pass

    from stillwave.io import atomic_path

    with pytest.raises(Boom):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"half")
            raise Boom()
    assert target.read_bytes() == b"old"
    assert sorted(os.listdir(tmp_path)) == ["f.bin"]
    atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"new"


def test_scene_folder_round_trip(tmp_path):
    a = _photo()
    Image.fromarray(a).save(tmp_path / "p.png")
    m = np.zeros(a.shape[:2], np.uint8)
    m[20:] = 255
    Image.fromarray(m).save(tmp_path / "m.png")
    s = create_scene(tmp_path / "p.png", tmp_path / "scene", mask_path=tmp_path / "m.png")
    s2 = Scene.open(tmp_path / "scene")
    assert s2.size == (60, 40)
    assert np.array_equal(s2.photo(), a) and np.array_equal(s2.mask(), m)
    meta = json.loads((tmp_path / "scene" / "scene.json").read_text())
    assert meta["schema"] == "stillwave-scene" and meta["version"] == 1
    with pytest.raises(InputError, match="already holds a scene"):
        create_scene(tmp_path / "p.png", tmp_path / "scene")
    Image.fromarray(m[:10]).save(tmp_path / "small.png")
    with pytest.raises(InputError, match="same size"):
        create_scene(tmp_path / "p.png", tmp_path / "scene2", mask_path=tmp_path / "small.png")
    assert not (tmp_path / "scene2").exists()


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "stillwave", *args], capture_output=True, text=True, cwd=cwd, timeout=300)


def test_cli_bad_input_is_one_line_no_traceback(tmp_path):
    a = _photo()
    Image.fromarray(a).save(tmp_path / "p.png")
    m = np.zeros(a.shape[:2], np.uint8)
    m[20:] = 255
    Image.fromarray(m).save(tmp_path / "m.png")
    Image.fromarray(m[:, :30]).save(tmp_path / "m_small.png")
    (tmp_path / "broken.json").write_text('{"windspeed": ')
    (tmp_path / "range.json").write_text(json.dumps({"format": "stillwave-params", "version": 1, "sets": [{"windspeed": 99}]}))
    cases = [
        ("scene", str(tmp_path / "nope.jpg"), "-o", str(tmp_path / "s0")),
        ("scene", str(tmp_path / "p.png"), "-o", str(tmp_path / "s1"), "--mask", str(tmp_path / "m_small.png")),
        ("scene", str(tmp_path / "p.png"), "-o", str(tmp_path / "s2"), "--params", str(tmp_path / "broken.json")),
        ("scene", str(tmp_path / "p.png"), "-o", str(tmp_path / "s3"), "--params", str(tmp_path / "range.json")),
    ]
    for c in cases:
        r = _cli(*c)
        assert r.returncode != 0, c
        assert "Traceback" not in r.stderr, r.stderr
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and "error" in lines[0], r.stderr
    r = _cli("scene", str(tmp_path / "p.png"), "-o", str(tmp_path / "ok"), "--mask", str(tmp_path / "m.png"))
    assert r.returncode == 0, r.stderr
    r = _cli("render", str(tmp_path / "ok"), "-o", str(tmp_path / "x.png"), "--set", "windspeed=99")
    assert r.returncode == 2 and "windspeed" in r.stderr and "[1.5, 30]" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("orientation", [2, 3, 4, 5, 6, 7, 8])
def test_16bit_png_with_exif_orientation_is_rotated_like_8bit(tmp_path, orientation):
    # the 16-bit path reads pixels with OpenCV (which ignores EXIF): it must rotate them as PIL does
    from PIL import ImageOps

    g8 = _photo(40, 60)[..., 0]
    im16 = Image.fromarray((g8.astype(np.uint16) * 257).astype(np.uint16))
    assert im16.mode.startswith("I;16")
    exif = Image.Exif()
    exif[0x0112] = orientation
    im16.save(tmp_path / "g16.png", exif=exif.tobytes())
    assert Image.open(tmp_path / "g16.png").getexif().get(0x0112) == orientation
    Image.fromarray(g8).save(tmp_path / "g8.png", exif=exif.tobytes())
    want = np.asarray(ImageOps.exif_transpose(Image.open(tmp_path / "g8.png")))
    got = load_photo(tmp_path / "g16.png")
    assert got.shape[:2] == want.shape[:2]
    assert np.array_equal(got[..., 0], want)


def test_label_mask_0_1_is_water_255(tmp_path):
    m = np.zeros((40, 60), np.uint8)
    m[20:] = 1
    Image.fromarray(m).save(tmp_path / "m01.png")
    out = load_mask(tmp_path / "m01.png", shape=(40, 60))
    assert out[25, 5] == 255 and out[5, 5] == 0


def test_image_header_of_a_large_photo_warns_nothing(tmp_path):
    import struct
    import warnings
    import zlib

    from stillwave.io import image_header

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    # a PNG header claiming 12000 x 9000 (over PIL's default bomb limit, under ours)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 12000, 9000, 8, 2, 0, 0, 0)) + \
        chunk(b"IEND", b"")
    (tmp_path / "big.png").write_bytes(png)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert image_header(tmp_path / "big.png") == ("PNG", 1, "RGB")


def test_scene_force_removes_the_replaced_scenes_outputs(tmp_path):
    from stillwave.scene import FIT_STATE_FILE, LOOKS_DIR, MASK_FILE, VIDEO_FILE, VIEWER_FILE

    Image.fromarray(_photo()).save(tmp_path / "a.png")
    Image.fromarray(_photo()[::-1].copy()).save(tmp_path / "b.png")
    d = tmp_path / "s"
    create_scene(tmp_path / "a.png", d)
    for name in (MASK_FILE, FIT_STATE_FILE, VIDEO_FILE, VIEWER_FILE):
        (d / name).write_bytes(b"old")
    (d / LOOKS_DIR / "look_1").mkdir(parents=True)
    (d / "notes.txt").write_text("mine")  # not ours: kept
    create_scene(tmp_path / "b.png", d, force=True)
    left = sorted(p.name for p in d.iterdir())
    assert left == ["notes.txt", "photo.png", "scene.json"], left
