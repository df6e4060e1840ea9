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
