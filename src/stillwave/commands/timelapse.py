"""`stillwave timelapse`: one photo -> a colour time-lapse whose water reflections follow (paper §6).

Parses the options into stillwave.TimelapseSettings and calls stillwave.timelapse
(stillwave/timelapse/pipeline.py); docs/TIMELAPSE.md.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..errors import Interrupted

__all__ = ["register", "run"]


def register(sub) -> None:
    from ..timelapse.transfer import PRESETS, TRANSFER_METHODS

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
    p.add_argument("--ref", action="append", default=[], metavar="IMAGE",
                   help="a look: the photo recoloured after this image's colours (any size; repeatable)")
    p.add_argument("--preset", action="append", default=[], metavar="NAME",
                   help=f"a built-in look ({', '.join(PRESETS)}; repeatable)")
    p.add_argument("--transfer", default="linear", choices=TRANSFER_METHODS,
                   help="colour transfer for --ref looks (default linear: POT's Gaussian optimal-transport map)")
    p.add_argument("--seconds-per-look", type=float, default=4.0, help="video seconds per look (default 4)")
    p.add_argument("--hold", type=float, default=1.0, help="seconds a look is shown before fading to the next (default 1)")
    p.add_argument("--size", metavar="WxH", help="video size (default: the photo's, longest side at most 1920)")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30, at most 120)")
    p.add_argument("--budget-seconds", type=float, default=30.0, help="parameter search time per look (default 30)")
    p.add_argument("--max-evals", type=int, default=None, help="also stop each search after this many evaluations (reproducible runs)")
    p.add_argument("--seed", type=int, default=0, help="seed of the searches, the transfer's samples and the waves (default 0)")
    p.add_argument("--textures", default="map", choices=("map", "network"),
                   help="each look's reflection texture: map (default: the photo's texture through the look's colour "
                        "map, one network run, the same reflections in every look) or network (the network on each "
                        "look's recoloured photo, as the paper; one run per look)")
    p.add_argument("--mask", metavar="FILE", help="your own water mask (white = water) instead of the network's")
    p.add_argument("--no-video", action="store_true", help="do not render timelapse.mp4")
    p.add_argument("--no-viewer", action="store_true", help="do not write viewer.html")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--force", action="store_true", help="start over in an existing OUT")
    g.add_argument("--resume", action="store_true", help="continue an earlier run in OUT, keeping finished looks")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..render.video import parse_size
    from ..timelapse import TimelapseSettings, timelapse

    settings = TimelapseSettings(
        refs=tuple(args.ref), presets=tuple(args.preset), transfer=args.transfer,
        seconds_per_look=args.seconds_per_look, hold=args.hold, size=parse_size(args.size) if args.size else None,
        fps=args.fps, budget_seconds=args.budget_seconds, max_evals=args.max_evals, seed=args.seed, mask=args.mask,
        textures=args.textures,
        video=not args.no_video, viewer=not args.no_viewer, resume=args.resume, force=args.force,
    )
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
