"""Reading user images robustly and writing every file atomically.

Photos arrive in every form a camera or editor produces: EXIF-rotated JPEGs, 16-bit PNGs,
RGBA, palette, CMYK, grayscale. They are all turned into one thing here, an upright
(H, W, 3) uint8 sRGB array, or refused with a one-line reason.
"""

from __future__ import annotations

import io as _io
import os
import tempfile
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np
from PIL import Image, ImageOps

from .errors import InputError

__all__ = [
    "MAX_PIXELS",
    "MIN_SIDE",
    "image_header",
    "load_photo",
    "load_mask",
    "load_rgb",
    "save_png",
    "atomic_write_bytes",
    "atomic_write_text",
    "atomic_path",
    "newer",
]

#: The largest photo accepted, in pixels (16000 x 9000 fits; 8K and most stitched panoramas do).
MAX_PIXELS = 16384 * 10240
_UMASK = os.umask(0)
os.umask(_UMASK)

#: The smallest side accepted: below this there is nothing to animate.
MIN_SIDE = 16


@contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path in the same folder; on success rename it over ``path``.

    On any exception the temporary file is removed and ``path`` is left as it was.
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"output folder does not exist: {parent}")
    suffix = suffix if suffix is not None else path.suffix
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{suffix}", dir=parent)
    except PermissionError:
        raise InputError(f"cannot write to {parent}: permission denied") from None
    except OSError as e:
        raise InputError(f"cannot write to {parent}: {e.strerror}") from None
    os.close(fd)
    tmp_path = Path(tmp)
    os.chmod(tmp_path, 0o666 & ~_UMASK)  # mkstemp makes 0600; outputs are ordinary files
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    except OSError as e:
        tmp_path.unlink(missing_ok=True)
        if e.errno == 28:  # ENOSPC
            raise InputError(f"disk full while writing {path}") from None
        raise InputError(f"cannot write {path}: {e.strerror or e}") from None
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def newer(out: str | os.PathLike, *inputs: str | os.PathLike) -> bool:
    """Whether ``out`` exists and was written after every one of ``inputs`` that exists (a
    stage's output is current, as make decides)."""
    out = Path(out)
    if not out.is_file():
        return False
    t = out.stat().st_mtime_ns
    return all(t >= Path(f).stat().st_mtime_ns for f in inputs if Path(f).is_file())


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def save_png(path: str | os.PathLike, img: np.ndarray, *, compress_level: int = 3) -> None:
    """Write an (H, W) or (H, W, 3|4) uint8 array as PNG, atomically."""
    img = np.ascontiguousarray(img)
    if img.dtype != np.uint8:
        raise ValueError(f"save_png: expected uint8, got {img.dtype}")
    buf = _io.BytesIO()
    Image.fromarray(img).save(buf, format="PNG", compress_level=compress_level)
    atomic_write_bytes(path, buf.getvalue())


def _open_image(path: str | os.PathLike, what: str) -> Image.Image:
    p = Path(path)
    if not p.exists():
        raise InputError(f"{what} not found: {p}")
    if p.is_dir():
        raise InputError(f"{what} is a directory, not an image: {p}")
    if p.stat().st_size == 0:
        raise InputError(f"{what} is an empty file: {p}")
    old = Image.MAX_IMAGE_PIXELS
    Image.MAX_IMAGE_PIXELS = MAX_PIXELS
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            im = Image.open(p)
            w, h = im.size
            if w * h > MAX_PIXELS:
                raise InputError(
                    f"{what} {p} claims {w}x{h} pixels; the largest accepted is {MAX_PIXELS:,} pixels "
                    f"(e.g. 16000x9000): downscale it first"
                )
            im.load()
    except InputError:
        raise
    except (Image.DecompressionBombError, Image.DecompressionBombWarning):
        raise InputError(f"{what} {p} is too large (more than {MAX_PIXELS:,} pixels): downscale it first") from None
    except Image.UnidentifiedImageError:
        raise InputError(f"{what} is not an image file (or not a format this program reads): {p}") from None
    except OSError as e:
        raise InputError(f"{what} {p} is damaged or truncated: {e}") from None
    except (ValueError, SyntaxError) as e:  # malformed headers
        raise InputError(f"{what} {p} cannot be decoded: {e}") from None
    finally:
        Image.MAX_IMAGE_PIXELS = old
    return im


def image_header(path: str | os.PathLike) -> tuple[str | None, int, str]:
    """(format, EXIF orientation (1 when absent), mode) of an image file that :func:`_open_image`
    accepted, read from its header under the same pixel limit (no decompression-bomb warning for a
    photo the loader took)."""
    old = Image.MAX_IMAGE_PIXELS
    Image.MAX_IMAGE_PIXELS = MAX_PIXELS
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path) as im:
                try:
                    orientation = int(im.getexif().get(0x0112, 1) or 1)
                except Exception:
                    orientation = 1
                return im.format, orientation, im.mode
    finally:
        Image.MAX_IMAGE_PIXELS = old


def _orient(a: np.ndarray, orientation: int) -> np.ndarray:
    """Apply an EXIF orientation to an array as ``ImageOps.exif_transpose`` does to an image."""
    t = (1, 0) + tuple(range(2, a.ndim))
    ops = {
        2: lambda x: x[:, ::-1],  # FLIP_LEFT_RIGHT
        3: lambda x: x[::-1, ::-1],  # ROTATE_180
        4: lambda x: x[::-1],  # FLIP_TOP_BOTTOM
        5: lambda x: x.transpose(t),  # TRANSPOSE
        6: lambda x: np.rot90(x, -1),  # ROTATE_270 (90 degrees clockwise)
        7: lambda x: x[::-1, ::-1].transpose(t),  # TRANSVERSE
        8: lambda x: np.rot90(x, 1),  # ROTATE_90
    }
    return np.ascontiguousarray(ops[orientation](a)) if orientation in ops else a


def _to_rgb8(im: Image.Image) -> np.ndarray:
    """Any PIL mode -> (H, W, 3) uint8 sRGB (alpha composited over black is wrong for photos; it is dropped)."""
    mode = im.mode
    if mode in ("I;16", "I;16B", "I;16L", "I;16N", "I"):
        a = np.asarray(im, dtype=np.float64)
        top = 65535.0 if mode.startswith("I;16") or a.max() > 255 else 255.0
        g = np.clip(np.round(a * (255.0 / top)), 0, 255).astype(np.uint8)
        return np.repeat(g[..., None], 3, axis=2)
    if mode == "F":
        a = np.asarray(im, dtype=np.float64)
        top = 1.0 if a.max() <= 1.0 else 255.0
        g = np.clip(np.round(a * (255.0 / top)), 0, 255).astype(np.uint8)
        return np.repeat(g[..., None], 3, axis=2)
    if mode in ("RGB",):
        return np.asarray(im, dtype=np.uint8)
    if mode == "CMYK":
        # Adobe-style inverted CMYK JPEGs decode correctly through PIL's converter.
        return np.asarray(im.convert("RGB"), dtype=np.uint8)
    if mode in ("RGBA", "LA", "PA", "RGBa", "La"):
        return np.asarray(im.convert("RGBA"), dtype=np.uint8)[..., :3].copy()
    if mode in ("P", "L", "1", "YCbCr", "LAB", "HSV"):
        if mode == "P" and "transparency" in im.info:
            return np.asarray(im.convert("RGBA"), dtype=np.uint8)[..., :3].copy()
        return np.asarray(im.convert("RGB"), dtype=np.uint8)
    if mode.startswith("RGB") or mode.startswith("BGR"):
        return np.asarray(im.convert("RGB"), dtype=np.uint8)
    try:
        return np.asarray(im.convert("RGB"), dtype=np.uint8)
    except Exception as e:  # pragma: no cover - exotic modes
        raise InputError(f"unsupported image mode {mode}: {e}") from None


def _load_16bit_png_rgb(path: Path) -> np.ndarray | None:
    """PIL reduces 16-bit RGB PNGs to 8 bits itself but maps 16-bit grayscale oddly; OpenCV reads both exactly."""
    import cv2

    a = cv2.imread(str(path), cv2.IMREAD_UNCHANGED | cv2.IMREAD_IGNORE_ORIENTATION)
    if a is None or a.dtype != np.uint16:
        return None
    a = np.round(a.astype(np.float64) / 257.0).astype(np.uint8)
    if a.ndim == 2:
        return np.repeat(a[..., None], 3, axis=2)
    if a.shape[2] == 4:
        a = a[..., :3]
    return np.ascontiguousarray(a[..., ::-1])


def load_photo(path: str | os.PathLike, *, what: str = "photo") -> np.ndarray:
    """Read a photo as an upright (H, W, 3) uint8 sRGB array (EXIF orientation applied)."""
    im = _open_image(path, what)
    fmt = im.format
    try:
        orientation = int(im.getexif().get(0x0112, 1) or 1)
    except Exception:
        orientation = 1
    try:
        im = ImageOps.exif_transpose(im)
    except Exception:
        orientation = 1  # a broken EXIF block is no reason to refuse the pixels
    arr = None
    if fmt == "PNG" and im.mode.startswith("I;16") or (fmt == "PNG" and im.mode in ("RGB", "RGBA") and _png_bit_depth(path) == 16):
        arr = _load_16bit_png_rgb(Path(path))
        if arr is not None:  # OpenCV read the stored (unrotated) pixels: rotate them as PIL did
            arr = _orient(arr, orientation)
    if arr is None:
        arr = _to_rgb8(im)
    h, w = arr.shape[:2]
    if min(h, w) < MIN_SIDE:
        raise InputError(f"{what} {path} is only {w}x{h} pixels; at least {MIN_SIDE}x{MIN_SIDE} is needed")
    return np.ascontiguousarray(arr)


def _png_bit_depth(path: str | os.PathLike) -> int:
    try:
        with open(path, "rb") as f:
            head = f.read(33)
        if head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR":
            return head[24]
    except OSError:
        pass
    return 8


def load_rgb(path: str | os.PathLike, *, what: str = "image") -> np.ndarray:
    """Like :func:`load_photo` for textures: (H, W, 3) uint8."""
    return load_photo(path, what=what)


def load_mask(path: str | os.PathLike, *, shape: tuple[int, int] | None = None, what: str = "mask") -> np.ndarray:
    """Read a water mask as (H, W) uint8, 255 = water. Colour masks are reduced to luminance;
    an alpha channel, when present and not constant, is taken as the mask."""
    im = _open_image(path, what)
    try:
        im = ImageOps.exif_transpose(im)
    except Exception:
        pass
    if im.mode in ("RGBA", "LA", "PA"):
        a = np.asarray(im.convert("RGBA"))[..., 3]
        m = a if a.min() != a.max() else np.asarray(im.convert("L"))
    elif im.mode.startswith("I;16") or im.mode == "I":
        a = np.asarray(im, dtype=np.float64)
        m = np.clip(np.round(a * 255.0 / max(a.max(), 1.0)), 0, 255).astype(np.uint8) if a.max() > 255 else a.astype(np.uint8)
    else:
        m = np.asarray(im.convert("L"))
    m = np.ascontiguousarray(m, dtype=np.uint8)
    if m.max() == 1:
        # a label mask (0 = land, 1 = water), as labelling tools write: water is white here
        m = m * np.uint8(255)
    if shape is not None and m.shape != tuple(shape):
        raise InputError(
            f"{what} {path} is {m.shape[1]}x{m.shape[0]} but the photo is {shape[1]}x{shape[0]}: they must be the same size"
        )
    return m
