"""OUT/index.html: the batch's gallery, one static page that works offline (file://).

Each finished photo is a card: the photo | a still of its loop (frame 0 of loop.mp4), the still
opening the loop and a link to the real-time viewer; the photos that failed are listed with
their errors; the head says how far the batch is. The thumbnails (longest side THUMB px) lie in
OUT/_gallery, so the page stays light with thousands of photos. While the batch runs the page
reloads itself every REFRESH seconds.
"""

from __future__ import annotations

import html
import time
from pathlib import Path
from urllib.parse import quote

import numpy as np

from ..io import atomic_write_bytes, atomic_write_text
from ..scene import FIT_BEST_FILE, PHOTO_FILES, VIDEO_FILE, VIEWER_FILE

__all__ = ["GALLERY_DIR", "INDEX_FILE", "THUMB", "make_thumbs", "thumbs_exist", "write_gallery"]

GALLERY_DIR = "_gallery"
INDEX_FILE = "index.html"
THUMB = 360
REFRESH = 15


def _jpeg(img: np.ndarray, path: Path) -> None:
    import io

    from PIL import Image

    im = Image.fromarray(img)
    im.thumbnail((THUMB, THUMB), Image.LANCZOS)
    buf = io.BytesIO()
    im.save(buf, format="JPEG", quality=85)
    atomic_write_bytes(path, buf.getvalue())


def _first_frame(video: Path) -> np.ndarray | None:
    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(video))
    try:
        meta = next(gen)
        w, h = meta["size"]
        return np.frombuffer(next(gen), np.uint8).reshape(h, w, 3)
    except StopIteration:
        return None
    finally:
        gen.close()


def thumb_paths(thumbs: str | Path, name: str) -> tuple[Path, Path]:
    return Path(thumbs) / f"{name}.photo.jpg", Path(thumbs) / f"{name}.still.jpg"


def thumbs_exist(thumbs: str | Path, name: str) -> bool:
    return all(p.is_file() for p in thumb_paths(thumbs, name))


def make_thumbs(scene_dir: str | Path, thumbs: str | Path, name: str) -> None:
    """The photo's and the loop's first frame's thumbnails (the fit's best render when there is no
    loop) into ``thumbs``."""
    from PIL import Image

    scene_dir, thumbs = Path(scene_dir), Path(thumbs)
    thumbs.mkdir(parents=True, exist_ok=True)
    photo_t, still_t = thumb_paths(thumbs, name)
    for f in PHOTO_FILES:
        if (scene_dir / f).is_file():
            with Image.open(scene_dir / f) as im:
                _jpeg(np.asarray(im.convert("RGB")), photo_t)
            break
    still = _first_frame(scene_dir / VIDEO_FILE) if (scene_dir / VIDEO_FILE).is_file() else None
    if still is None and (scene_dir / FIT_BEST_FILE).is_file():
        with Image.open(scene_dir / FIT_BEST_FILE) as im:
            still = np.asarray(im.convert("RGB"))
    if still is not None:
        _jpeg(still, still_t)


def _url(*parts: str) -> str:
    return "/".join(quote(p) for p in parts)


_CSS = """
body{font:14px/1.4 system-ui,sans-serif;margin:1.2em 2em;background:#f6f7f9;color:#222}
h1{font-size:1.4em;margin:0 0 .2em} .sub{color:#666;margin-bottom:.6em}
progress{width:100%;height:14px;margin:.3em 0 1em}
.grid{display:grid;grid-template-columns:repeat(auto-fill,minmax(430px,1fr));gap:14px}
.card{background:#fff;border-radius:8px;box-shadow:0 1px 3px #0002;padding:8px}
.pair{display:grid;grid-template-columns:1fr 1fr;gap:4px}
.pair img{width:100%;aspect-ratio:3/2;object-fit:cover;border-radius:4px;background:#ddd;display:block}
.pair a{position:relative;display:block}
.pair span{position:absolute;left:4px;top:4px;background:#000a;color:#fff;font-size:11px;padding:0 5px;border-radius:3px}
.name{font-weight:600;margin-top:4px;overflow:hidden;text-overflow:ellipsis;white-space:nowrap}
.meta{color:#555;font-size:12px} .meta a{margin-right:.8em}
table{border-collapse:collapse;width:100%;background:#fff;margin-top:.4em}
td,th{border-bottom:1px solid #e4e4e4;padding:4px 8px;text-align:left;vertical-align:top;font-size:13px}
th{background:#eef0f3} .failed{color:#b00020} .locked,.interrupted,.running{color:#a15c00} .pending{color:#666}
h2{font-size:1.1em;margin:1.4em 0 .2em}
"""


def write_gallery(out: str | Path, records: list[dict], *, finished: bool, started: float | None = None,
                  workers: int | None = None) -> Path:
    """Write OUT/index.html from the batch's records (see the module's docstring)."""
    out = Path(out)
    n = len(records)
    done = [r for r in records if r["status"] == "done"]
    failed = [r for r in records if r["status"] == "failed"]
    other = [r for r in records if r["status"] not in ("done", "failed")]
    running = [r for r in other if r["status"] == "running"]
    now = time.strftime("%Y-%m-%d %H:%M:%S")
    head = f"{len(done)} of {n} done, {len(failed)} failed"
    if not finished:
        head += f", {len(other)} to go ({len(running)} running)"
        secs = [r["seconds"] for r in done if r.get("seconds")]
        if secs and other:
            left = sum(secs) / len(secs) * len(other) / max(1, workers or 1)
            head += f"; about {left / 60:.0f} min left" if left >= 90 else f"; about {left:.0f} s left"
    elif other:
        head += f", {len(other)} not finished (interrupted or busy: rerun the batch to finish them)"
    e = html.escape
    parts = ["<!doctype html><html lang=en><head><meta charset=utf-8>",
             f"<title>stillwave batch: {e(out.name)}</title>",
             "" if finished else f'<meta http-equiv="refresh" content="{REFRESH}">',
             f"<style>{_CSS}</style></head><body>",
             f"<h1>stillwave batch: {e(out.name)}</h1>",
             f'<div class="sub">{e(head)} &middot; {"finished" if finished else "running"}, updated {e(now)}'
             " &middot; <a href=\"batch.csv\">batch.csv</a> &middot; <a href=\"batch.json\">batch.json</a></div>",
             f'<progress max="{max(n, 1)}" value="{len(done) + len(failed)}"></progress>']
    if done:
        parts.append('<div class="grid">')
        for r in done:
            name = r["scene"]
            photo_t, still_t = (_url(GALLERY_DIR, p.name) for p in thumb_paths(out / GALLERY_DIR, name))
            loop = _url(name, VIDEO_FILE)
            photo = next((f for f in PHOTO_FILES if (out / name / f).is_file()), PHOTO_FILES[0])
            links = [f'<a href="{loop}">loop.mp4</a>']
            if (out / name / VIEWER_FILE).is_file():
                links.append(f'<a href="{_url(name, VIEWER_FILE)}">viewer</a>')
            links.append(f'<a href="{_url(name)}/">folder</a>')
            facts = []
            if r.get("water_fraction") is not None:
                facts.append(f"water {r['water_fraction'] * 100:.0f}%")
            if r.get("energy") is not None:
                facts.append(f"energy {r['energy']:.3f}")
            if r.get("seconds") is not None:
                facts.append(f"{r['seconds']:.0f} s")
            parts.append(
                f'<div class="card"><div class="pair"><a href="{_url(name, photo)}" title="the photo">'
                f'<img src="{photo_t}" alt="photo" loading="lazy"><span>photo</span></a>'
                f'<a href="{loop}" title="open the loop"><img src="{still_t}" alt="still of the loop" loading="lazy">'
                f'<span>&#9654; loop</span></a>'
                f'</div><div class="name" title="{e(r["photo"])}">{e(name)}</div>'
                f'<div class="meta">{" ".join(links)}<br>{e(", ".join(facts))}</div></div>')
        parts.append("</div>")
    if failed:
        parts.append(f"<h2>Failed ({len(failed)})</h2><table><tr><th>photo</th><th>stage</th><th>error</th></tr>")
        for r in failed:
            parts.append(f'<tr><td>{e(r["photo"])}</td><td>{e(r.get("stage") or "")}</td>'
                         f'<td class="failed">{e(r.get("error_type") or "")}: {e(r.get("error") or "")}</td></tr>')
        parts.append("</table>")
    if other:
        parts.append(f"<h2>{'Not finished' if finished else 'To go'} ({len(other)})</h2>"
                     "<table><tr><th>photo</th><th>status</th><th></th></tr>")
        for r in other:
            parts.append(f'<tr><td>{e(r["photo"])}</td><td class="{e(r["status"])}">{e(r["status"])}</td>'
                         f'<td>{e(r.get("error") or "")}</td></tr>')
        parts.append("</table>")
    parts.append("</body></html>\n")
    path = out / INDEX_FILE
    atomic_write_text(path, "\n".join(p for p in parts if p))
    return path
