"""`stillwave timelapse`: one photo -> a colour time-lapse whose water reflections follow (paper §6).

Parses the options into stillwave.TimelapseSettings and calls stillwave.timelapse
(stillwave/timelapse/looks.py); docs/TIMELAPSE.md.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..errors import Interrupted
from ..options import add_options, from_args
from ..timelapse.looks import TimelapseSettings

__all__ = ["register", "run"]

#: {subcommand: (the settings classes whose fields are its options, its other arguments)};
#: the other arguments say which photo, where the scene goes.
OPTIONS = {"timelapse": ((TimelapseSettings,), ("photo", "out"))}


def register(sub) -> None:
    from ..timelapse.transfer import PRESETS

    p = sub.add_parser(
        "timelapse",
        help="colour time-lapse from one photo: recoloured looks whose water reflections follow (paper §6)",
        description=(
            "Recolour PHOTO after reference images (--ref) or built-in looks (--preset), estimate a reflection "
            "texture and the parameters for each look, give every look the median wave and camera parameters, "
            "and write a scene folder with one parameter set per look (scene.json, and timelapse.json in the "
            "authors' demo format), OUT/timelapse.mp4 cross-fading the looks while the waves move, and "
            "OUT/viewer.html with a time-lapse slider. The photo itself is the first look."
        ),
        epilog="presets: " + "; ".join(f"{k} ({v.doc})" for k, v in PRESETS.items()),
    )
    p.add_argument("photo", help="the photo")
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="scene folder to write")
    add_options(p, TimelapseSettings, skip=("resume", "force"))
    add_options(p.add_mutually_exclusive_group(), TimelapseSettings, only=("force", "resume"))
    p.set_defaults(func=run)


def run(args) -> int:
    from ..timelapse import timelapse

    settings = from_args(TimelapseSettings, args)
    try:
        res = timelapse(Path(args.photo), args.out, settings, progress=lambda m: print(m, file=sys.stderr, flush=True))
    except Interrupted:
        print(f"stillwave timelapse: interrupted; finished looks are kept in {args.out}; add --resume to continue",
              file=sys.stderr)
        return 130
    print("", file=sys.stderr)
    print(f"done in {res.seconds:.1f} s: {len(res.looks)} looks ({', '.join(lk.name for lk in res.looks)})", file=sys.stderr)
    print(f"  files in {res.out}: {', '.join(res.files)}", file=sys.stderr)
    print(json.dumps(res.summary()))
    return 0
