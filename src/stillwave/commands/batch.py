"""`stillwave batch`: many photos -> a scene folder each in OUT, a gallery, a CSV.

Parses the options into stillwave.batch.BatchSettings and stillwave.AnimateSettings (each photo's
settings: animate's options, less the ones that belong to one photo) and calls stillwave.batch
(stillwave/batch/run.py). Rerunning the same command continues where the last one stopped.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..animation import AnimateSettings
from ..batch.settings import ANIMATE_FIELDS, BatchSettings
from ..errors import InputError, Interrupted
from ..options import add_options, from_args

__all__ = ["register", "run"]

#: {subcommand: (the settings classes whose fields are its options, its other arguments)}.
OPTIONS = {"batch": ((BatchSettings, (AnimateSettings, ANIMATE_FIELDS)), ("photos", "out"))}

#: `--ray` alone: a Ray started on this machine.
LOCAL_RAY = "local"


def register(sub) -> None:
    p = sub.add_parser(
        "batch",
        help="many photos to water animations: a scene folder each, a gallery (OUT/index.html) and a CSV",
        description=(
            "Animate every photo (the files given, and the images in the folders given) into its own scene "
            "folder OUT/NAME, as `stillwave animate` does, on local worker processes or a Ray cluster. A photo "
            "that fails (corrupt, no water, too large) is recorded in OUT/batch.json and OUT/batch.csv and the "
            "others go on; OUT/index.html shows the loops. Rerun the same command to continue an interrupted "
            "batch: finished photos are skipped, interrupted ones resume. Exit status 0 when every photo is "
            "done, 1 when some failed."),
    )
    p.add_argument("photos", nargs="+", metavar="PHOTO_OR_DIR", help="photos, and folders of photos (searched recursively)")
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="the batch's folder (one scene folder per photo)")
    add_options(p, BatchSettings)
    ray = next(a for a in p._actions if a.dest == "ray")
    ray.nargs, ray.const = "?", LOCAL_RAY  # --ray alone: a Ray on this machine
    add_options(p, AnimateSettings, only=ANIMATE_FIELDS)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..batch import batch

    if args.ray and args.ray != LOCAL_RAY and Path(args.ray).exists():
        raise InputError(f"--ray took {args.ray} as the cluster's address: put --ray after the photos, or write "
                         f"--ray {LOCAL_RAY} (a Ray on this machine) or --ray ADDRESS")
    settings = from_args(BatchSettings, args)
    animate = from_args(AnimateSettings, args)
    try:
        res = batch(args.photos, args.out, settings, animate, progress=lambda m: print(m, file=sys.stderr, flush=True))
    except Interrupted:
        print(f"stillwave batch: interrupted; the finished photos and stages are kept in {args.out}; the same "
              "command continues", file=sys.stderr)
        return 130
    c = res.counts()
    print(f"{c['done']} of {c['total']} done, {c['failed']} failed, in {res.seconds:.1f} s; "
          f"{res.out / 'index.html'} shows them, {res.out / 'batch.csv'} lists them", file=sys.stderr)
    for r in res.records:
        if r["status"] == "failed":
            print(f"  failed: {r['photo']}: {r.get('error_type')}: {r.get('error')}", file=sys.stderr)
    print(json.dumps(res.summary()))
    return 0 if c["done"] == c["total"] else 1
