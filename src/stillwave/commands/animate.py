"""`stillwave animate`: photo -> segment -> reflect -> fit -> render (-> viewer), one command.

Parses the options into stillwave.AnimateSettings and calls stillwave.animate (stillwave/pipeline.py),
which runs each stage's function in order on one scene folder; with --resume it skips every stage
whose output is already complete.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..errors import InputError, Interrupted
from ..pipeline import EXAMPLE, example_photo

__all__ = ["register", "run", "example_photo", "EXAMPLE"]


def register(sub) -> None:
    p = sub.add_parser(
        "animate",
        help="photo to seamless water animation in one go (segment, reflect, fit, render, viewer)",
        description=(
            "Run every stage on a photo: find the water, predict the reflection texture, estimate the "
            "render parameters, render a seamless loop (OUT/loop.mp4) and write the real-time viewer "
            "(OUT/viewer.html). OUT is a scene folder that each stage's own command can reopen."
        ),
    )
    p.add_argument("photo", nargs="?", help="the photo (omit with --example)")
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="scene folder to write")
    p.add_argument("--example", action="store_true", help="use the bundled example photo (a calm lake at night, LGPL-3)")
    p.add_argument("--mask", metavar="FILE", help="your own water mask (white = water) instead of the network's")
    p.add_argument("--seed", type=int, default=0, help="seed of the search and the waves (default 0)")
    p.add_argument("--budget-seconds", type=float, default=60.0, help="time for the parameter search (default 60)")
    p.add_argument("--max-evals", type=int, default=None, help="also stop the search after this many evaluations (reproducible runs)")
    p.add_argument("--size", metavar="WxH", help="video size (default: the photo's, longest side at most 1920)")
    p.add_argument("--seconds", type=float, default=8.0, help="loop length (default 8)")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30, at most 120)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="edit a fitted parameter before rendering (repeatable)")
    p.add_argument("--ball", action="append", default=[], metavar="U,V[,RADIUS[,COLOUR]]",
                   help="a beach ball floating on the water at photo point U,V (0..1, on the water), RADIUS metres "
                        "(default 0.5), COLOUR #rrggbb or a name (default #e8312a); repeatable; stored in scene.json")
    p.add_argument("--no-viewer", action="store_true", help="do not write viewer.html")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--force", action="store_true", help="start over in an existing OUT")
    g.add_argument("--resume", action="store_true", help="continue an earlier run in OUT, skipping completed stages")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..pipeline import AnimateSettings, animate
    from ..render.balls import parse_ball
    from ..render.video import parse_size

    if args.example:
        if args.photo:
            raise InputError("give either a photo or --example, not both")
        photo = example_photo()
    elif not args.photo:
        raise InputError("no photo given: `stillwave animate PHOTO -o OUT/` (or --example)")
    else:
        photo = Path(args.photo)
    settings = AnimateSettings(
        mask=args.mask, seed=args.seed, budget_seconds=args.budget_seconds, max_evals=args.max_evals,
        size=parse_size(args.size) if args.size else None, seconds=args.seconds, fps=args.fps, sets=tuple(args.set),
        balls=tuple(parse_ball(b) for b in args.ball),
        viewer=not args.no_viewer, resume=args.resume, force=args.force,
    )
    try:
        res = animate(photo, args.out, settings, progress=lambda m: print(m, file=sys.stderr, flush=True))
    except Interrupted:
        print(f"stillwave animate: interrupted; finished stages are kept in {args.out}; `stillwave animate "
              f"{'--example' if args.example else photo} -o {args.out} --resume` continues", file=sys.stderr)
        return 130

    scene = res.scene
    fit = scene.fit
    p = scene.params()[0]
    print("", file=sys.stderr)
    print(f"done in {res.seconds:.1f} s  (" + ", ".join(f"{k} {v:.1f} s" for k, v in res.stages.items()) + ")", file=sys.stderr)
    print(f"  water: {(scene.water_fraction or 0) * 100:.1f}% of the photo", file=sys.stderr)
    if fit:
        print(f"  energy: {fit.get('energy', float('nan')):.4f} ({fit.get('optimizer', '?')}, {fit.get('evals', '?')} evaluations)", file=sys.stderr)
    print(
        f"  waves: wind {p.windspeed:.1f} m/s from {p.winddir:.0f} deg, choppiness {p.choppiness:.2f}, patch {p.patch_size:.0f} m; "
        f"camera: {p.height:.1f} m high, pitch {p.angle:.1f} deg, fov {p.fov:.1f} deg",
        file=sys.stderr,
    )
    print(f"  files in {res.out}: {', '.join(res.files)}", file=sys.stderr)
    print(json.dumps(res.summary()))
    return 0
