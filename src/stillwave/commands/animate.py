"""`stillwave animate`: photo -> segment -> reflect -> fit -> render (-> viewer), one command.

Parses the options into stillwave.AnimateSettings and calls stillwave.animate (stillwave/animation.py),
which runs each stage's function in order on one scene folder; with --resume it skips every stage
whose output is already complete.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..errors import InputError, Interrupted
from ..options import add_options, from_args
from ..animation import EXAMPLE, AnimateSettings, example_photo

__all__ = ["register", "run", "example_photo", "EXAMPLE"]

#: {subcommand: (the settings classes whose fields are its options, its other arguments)};
#: the other arguments say which photo, where the scene goes.
OPTIONS = {"animate": ((AnimateSettings,), ("photo", "out", "example"))}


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
    add_options(p, AnimateSettings, skip=("resume", "force"))
    add_options(p.add_mutually_exclusive_group(), AnimateSettings, only=("force", "resume"))
    p.set_defaults(func=run)


def run(args) -> int:
    from ..animation import animate

    if args.example:
        if args.photo:
            raise InputError("give either a photo or --example, not both")
        photo = example_photo()
    elif not args.photo:
        raise InputError("no photo given: `stillwave animate PHOTO -o OUT/` (or --example)")
    else:
        photo = Path(args.photo)
    settings = from_args(AnimateSettings, args)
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
