"""`stillwave.batch`: many photos -> one scene folder each in OUT, on local workers or Ray.

    import stillwave
    from stillwave.batch import BatchSettings
    res = stillwave.batch(["shoot/"], "loops", BatchSettings(workers=2),
                          stillwave.AnimateSettings(budget_seconds=30))
    print(res.counts())          # {"done": 41, "failed": 1, ...}

- every photo (the files given, and the images in the folders given, recursively) gets the
  scene folder OUT/NAME: NAME is the file's stem (made safe), with a hash of its path added when
  two photos share a stem; the names are kept in OUT/batch.json, so a rerun (with more photos,
  too) gives each photo the same folder;
- a rerun resumes: the photos done with the same settings are skipped, those refused before are
  kept as failed (unless the photo changed, or ``retry_failed``), the others run `animate` with
  ``resume=True`` (an interrupted photo continues from its finished stages);
- one photo's failure (corrupt, no water, too large, a worker killed) is recorded in its record
  (OUT/batch.json, OUT/batch.csv) and the others go on; OUT/index.html shows them all;
- the batch holds OUT's lock, and each photo's `animate` its scene folder's: a second batch into
  OUT, or an `animate` into one of its folders, is refused (FolderLocked).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
import time
import unicodedata
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Sequence

from .._guard import FolderLock
from ..animation import AnimateSettings
from ..errors import InputError, Interrupted
from ..scene import VIDEO_FILE, VIEWER_FILE, Scene
from .gallery import GALLERY_DIR, INDEX_FILE, make_thumbs, thumbs_exist, write_gallery
from .report import CSV_FILE, JSON_FILE, counts, read_records, write_reports
from .settings import ANIMATE_FIELDS, BatchSettings, cpu_count
from .task import new_record, photo_stat

__all__ = ["batch", "BatchOutput", "find_photos", "scene_names", "IMAGE_SUFFIXES"]

#: The files a folder given to the batch contributes (any other file given by name is tried too).
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".tif", ".tiff", ".webp", ".bmp")
_RESERVED = {GALLERY_DIR.lower(), INDEX_FILE, JSON_FILE, CSV_FILE}
#: Seconds between two writes of the reports while the batch runs, or N / 1000 for N photos when
#: longer (10,000 photos' reports and gallery are about 25 MB).
_WRITE_EVERY = 2.0


@dataclass(frozen=True)
class BatchOutput:
    """What a batch did: every photo's record (batch.json's), what this run worked on."""

    out: Path
    records: tuple[dict, ...]
    seconds: float
    ran: int
    """photos this run worked on (the others were finished or refused before)"""
    workers: int
    threads: int

    def counts(self) -> dict[str, int]:
        return counts(list(self.records))

    def summary(self) -> dict:
        """The JSON line `stillwave batch` prints."""
        c = self.counts()
        return {"out": str(self.out), **{k: v for k, v in c.items() if v or k in ("done", "failed", "total")},
                "ran": self.ran, "seconds": round(self.seconds, 2), "workers": self.workers, "threads": self.threads}


def find_photos(inputs: Iterable[str | Path], out: str | Path) -> list[str]:
    """The photos of ``inputs`` as absolute paths, in order, each once: a file as given (even a
    missing one: it is recorded as failed), a folder's images (IMAGE_SUFFIXES) recursively, in
    name order, less hidden files and anything inside ``out``."""
    out = Path(out).resolve()
    found: dict[str, None] = {}
    for given in inputs:
        p = Path(given).expanduser()
        if p.is_dir():
            for f in sorted(p.rglob("*")):
                rel = f.relative_to(p).parts
                if (f.is_file() and f.suffix.lower() in IMAGE_SUFFIXES and not any(s.startswith(".") for s in rel)
                        and not f.resolve().is_relative_to(out)):
                    found[str(f.resolve())] = None
        else:
            found[str(p.resolve())] = None
    return list(found)


def _clean(stem: str) -> str:
    s = unicodedata.normalize("NFKD", stem).encode("ascii", "ignore").decode()
    s = re.sub(r"[^A-Za-z0-9._-]+", "_", s).strip("._-")[:80]
    return s or "photo"


def scene_names(photos: Sequence[str], previous: dict[str, str] | None = None) -> dict[str, str]:
    """{photo: its scene folder's name}: the name it had (``previous``), else its stem made safe,
    with the first hex digits of its path's SHA-1 when another photo has the same stem (or the name
    is taken); unique without regard to case (macOS and Windows file systems)."""
    previous = previous or {}
    names: dict[str, str] = {}
    taken = set(_RESERVED)
    for p, n in previous.items():
        taken.add(n.lower())
        if p in photos:
            names[p] = n
    new = [p for p in photos if p not in names]
    stems = Counter(_clean(Path(p).stem).lower() for p in new)
    for p in new:
        base = _clean(Path(p).stem)
        name = base
        digest = hashlib.sha1(p.encode()).hexdigest()
        k = 6
        while stems[base.lower()] > 1 and name == base or name.lower() in taken:
            name = f"{base}-{digest[:k]}"
            k += 2
        names[p] = name
        taken.add(name.lower())
    return names


def _settings_key(s: AnimateSettings) -> dict:
    """The animate settings that decide a scene's files (a finished scene made with others is redone
    with `resume`: only what they change)."""
    return json.loads(json.dumps({k: getattr(s, k) for k in ANIMATE_FIELDS if k != "force"}, default=str))


def _check_animate(s: AnimateSettings) -> None:
    """Refuse, once and before any photo, what animate would refuse for every photo."""
    if s.mask is not None or s.balls:
        raise InputError("a batch takes no --mask or --ball: they belong to one photo (run `stillwave animate` on it)")
    s.validate()


def _finished(rec: dict, key: dict, out: Path, s: AnimateSettings, retry_failed: bool) -> bool:
    """Whether an earlier run's record stands: a scene done with these settings whose files are there,
    or a photo refused with these settings that has not changed since."""
    if s.force or rec.get("settings") != key:
        return False
    if rec["status"] == "done":
        scene = out / rec["scene"]
        return (scene / VIDEO_FILE).is_file() and (not s.viewer or (scene / VIEWER_FILE).is_file())
    if rec["status"] == "failed" and not retry_failed:
        return rec.get("photo_stat") == photo_stat(rec["photo"])
    return False


def batch(photos: Iterable[str | Path], out: str | Path, settings: BatchSettings = BatchSettings(),
          animate: AnimateSettings = AnimateSettings(), *, progress: Callable[[str], None] | None = None) -> BatchOutput:
    """Animate every photo of ``photos`` (files and folders) into a scene folder in ``out``.

    ``animate``: each photo's settings (its mask, balls and resume are the batch's to decide);
    ``progress``: called with a line per photo finished; a progress bar (tqdm, stderr) is shown when
    it is given. Raises InputError for what no photo could run with (bad settings, no photos, OUT
    locked by another batch) and Interrupted (Ctrl-C, SIGTERM: the photos being worked on keep their
    finished stages; rerun to continue). A photo's own failure is in its record, not raised."""
    say = progress or (lambda _m: None)
    out = Path(out)
    _check_animate(animate)
    if out.exists() and not out.is_dir():
        raise InputError(f"output {out} exists and is not a folder")
    if Scene.is_scene(out):
        raise InputError(f"{out} is a scene folder (of `stillwave animate`); give the batch a folder of its own")
    photos = find_photos(photos, out)
    if not photos:
        raise InputError("no photos found (give image files, or folders holding .jpg/.png/.tif/.webp files)")
    t0 = time.perf_counter()
    with FolderLock(out, command="stillwave batch"):
        previous = read_records(out)
        names = scene_names(photos, {p: r["scene"] for p, r in previous.items()})
        key = _settings_key(animate)
        per_photo = dataclasses.replace(animate, resume=not animate.force)
        records: dict[str, dict] = dict(previous)
        for p in photos:
            if p not in records:
                records[p] = new_record(p, names[p])
        todo = [p for p in photos if not _finished(records[p], key, out, animate, settings.retry_failed)]
        thumbs = out / GALLERY_DIR if settings.gallery else None
        if thumbs is not None:
            for p in photos:
                r = records[p]
                if p not in todo and r["status"] == "done" and not thumbs_exist(thumbs, r["scene"]):
                    try:
                        make_thumbs(out / r["scene"], thumbs, r["scene"])
                    except Exception:
                        pass
        use_ray = settings.ray is not None
        if use_ray:
            workers, threads = 0, settings.threads or 1
        else:
            workers, threads = settings.plan(len(todo))
        tasks = []
        for p in todo:
            rec = dict(records[p], status="pending", settings=key, attempts=0)
            records[p] = rec
            if not Path(p).is_file():  # recorded now: a worker is no use
                records[p] = dict(rec, status="failed", error_type="InputError",
                                  error=f"photo not found: {p}" if not Path(p).exists() else f"not a file: {p}",
                                  photo_stat=photo_stat(p), finished=time.time())
                continue
            tasks.append({"photo": p, "out": str(out / rec["scene"]), "settings": per_photo, "threads": threads,
                          "thumbs": str(thumbs) if thumbs else None, "record": rec, "command": "stillwave batch"})
        meta = {"batch": dataclasses.asdict(settings), "animate": key, "workers": workers, "threads": threads}
        last_write = [0.0]
        dirty = [False]
        started = time.time()

        def flush(final: bool = False) -> None:
            now = time.monotonic()
            if not final and now - last_write[0] < max(_WRITE_EVERY, len(records) / 1000):
                dirty[0] = True  # written by a later flush or tick
                return
            last_write[0], dirty[0] = now, False
            recs = list(records.values())
            write_reports(out, recs, meta)
            if settings.gallery:
                write_gallery(out, recs, finished=final, started=started, workers=workers or None)

        bar = None
        if progress is not None:
            from tqdm.auto import tqdm

            bar = tqdm(total=len(photos), initial=len(photos) - len(tasks), unit="photo", desc="batch", dynamic_ncols=True)

            def say(line: str) -> None:
                with bar.external_write_mode():
                    progress(line)

        def postfix() -> None:
            if bar is not None:
                c = counts([records[p] for p in photos])
                bar.set_postfix(done=c["done"], failed=c["failed"], refresh=False)

        def tick() -> None:
            if dirty[0]:
                flush()

        def on_start(task: dict) -> None:
            records[task["photo"]] = dict(task["record"], status="running")
            flush()

        def on_record(rec: dict) -> None:
            records[rec["photo"]] = rec
            if rec["status"] == "done":
                say(f"done   {rec['scene']} ({rec['seconds']:.1f} s, energy {rec['energy']:.3f})"
                    if rec.get("energy") is not None else f"done   {rec['scene']}")
            else:
                say(f"{rec['status']:<6} {rec['scene']}: {rec.get('error_type')}: {rec.get('error')}")
            postfix()
            if bar is not None and rec["status"] in ("done", "failed"):
                bar.update(1)
            flush()

        flush(final=not tasks)
        postfix()
        say(f"{len(photos)} photos, {len(photos) - len(tasks)} finished before; {len(tasks)} to do on "
            + (f"Ray ({threads} CPUs a photo)" if use_ray else f"{workers} worker(s) x {threads} thread(s)"))
        if not use_ray and tasks and workers * threads > cpu_count():
            say(f"note: {workers} workers x {threads} threads is more than the {cpu_count()} cores: they will "
                "slow each other down (leave --threads at 0 to share the cores out)")
        try:
            if tasks and use_ray:
                from .ray_pool import run_ray

                run_ray(tasks, address=settings.ray, threads=threads, retries=settings.retries, on_start=on_start,
                        on_record=on_record, tick=tick)
            elif tasks:
                from .local import run_local

                run_local(tasks, workers=workers, threads=threads, retries=settings.retries, on_start=on_start,
                          on_record=on_record, say=say, tick=tick)
        except KeyboardInterrupt:
            for p in photos:
                if records[p]["status"] in ("running", "pending") and p in todo:
                    records[p] = dict(records[p], status="interrupted", error_type="Interrupted",
                                      error="the batch was stopped before this photo finished")
            flush(final=True)
            raise Interrupted(f"interrupted; finished photos and stages are kept in {out}; rerun the same "
                              "command to continue") from None
        finally:
            if bar is not None:
                bar.close()
        flush(final=True)
    return BatchOutput(out=out, records=tuple(records.values()), seconds=time.perf_counter() - t0, ran=len(tasks),
                       workers=workers, threads=threads)
