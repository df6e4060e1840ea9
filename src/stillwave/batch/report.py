"""OUT/batch.json and OUT/batch.csv: every photo's record, written atomically after each one.

batch.json: {"schema": "stillwave-batch", "version", "updated", "settings", "counts", "photos":
[record, ...]}; a record (task.new_record) holds the photo, its scene folder's name, its status
(done, failed, interrupted, locked, running, pending), the error (its type, message and the
stage it happened in), the seconds of each stage and in all, the fit's energy, the water
fraction and the fitted parameters. batch.csv has one row per photo with the same fields, a
column per stage and per parameter.
"""

from __future__ import annotations

import csv
import io
import json
import time
from pathlib import Path

from ..io import atomic_write_text

__all__ = ["JSON_FILE", "CSV_FILE", "SCHEMA", "STATUSES", "read_records", "write_reports", "counts"]

JSON_FILE = "batch.json"
CSV_FILE = "batch.csv"
SCHEMA = "stillwave-batch"
VERSION = 1
STATUSES = ("done", "failed", "interrupted", "locked", "running", "pending")
_STAGES = ("scene", "segment", "reflect", "fit", "render", "view")


def read_records(out: str | Path) -> dict[str, dict]:
    """{photo (its absolute path): record} from an earlier run's batch.json ({} when there is none,
    or it cannot be read: the scene folders still resume)."""
    path = Path(out) / JSON_FILE
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        return {}
    return {r["photo"]: r for r in data.get("photos", []) if isinstance(r, dict) and "photo" in r and "scene" in r}


def counts(records: list[dict]) -> dict[str, int]:
    c = {s: 0 for s in STATUSES}
    for r in records:
        c[r["status"]] = c.get(r["status"], 0) + 1
    c["total"] = len(records)
    return c


def _csv(records: list[dict]) -> str:
    from ..params import PARAM_NAMES

    cols = (["photo", "scene", "status", "error_type", "error", "stage", "seconds"]
            + [f"seconds_{s}" for s in _STAGES] + ["energy", "water_fraction", "attempts", "host"] + list(PARAM_NAMES))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in records:
        stages = r.get("stages") or {}
        params = r.get("params") or {}
        row = [r.get("photo"), r.get("scene"), r.get("status"), r.get("error_type"), r.get("error"), r.get("stage"),
               r.get("seconds")] + [stages.get(s) for s in _STAGES] + [
            r.get("energy"), r.get("water_fraction"), r.get("attempts"), r.get("host")] + [params.get(n) for n in PARAM_NAMES]
        w.writerow(["" if v is None else v for v in row])
    return buf.getvalue()


def write_reports(out: str | Path, records: list[dict], settings: dict) -> None:
    """Write batch.json and batch.csv (each atomically: a reader never sees half of one)."""
    out = Path(out)
    data = {"schema": SCHEMA, "version": VERSION, "updated": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "settings": settings, "counts": counts(records), "photos": records}
    atomic_write_text(out / JSON_FILE, json.dumps(data, indent=1, default=str) + "\n")
    atomic_write_text(out / CSV_FILE, _csv(records))
