"""`stillwave render`: a seamless loop (.mp4 .webm .gif .webp) or a still (.png) of a scene.

Its options are the fields of stillwave.render.VideoSettings (and StillSettings' --time)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError
from ..options import add_options, from_args
from ..params import PARAM_SPECS
from ..render.settings import StillSettings, VideoSettings
from ..scene import Scene
from .common import add_param_options, chosen_params

#: {subcommand: (the settings classes whose fields are its options, its other arguments)};
#: the other arguments say what to render, where, with which parameters.
OPTIONS = {"render": ((VideoSettings, StillSettings), ("scene", "out", "no_balls", "quiet", "params", "set"))}


def register(sub) -> None:
    names = ", ".join(s.name for s in PARAM_SPECS)
    p = sub.add_parser(
        "render",
        help="render a seamless loop (.mp4/.webm/.gif/.webp) or a still (.png)",
        description=(
            "Render the scene's water. OUT ending in .mp4 (H.264, yuv420p), .webm, .gif or .webp is a loop "
            "that repeats without a seam; OUT ending in .png is one still at --time seconds."
        ),
        epilog=f"Parameter names for --set: {names}.",
    )
    p.add_argument("scene", metavar="DIR", help="scene folder")
    p.add_argument("-o", "--out", required=True, metavar="OUT", help="output file: .mp4 .webm .gif .webp or .png")
    add_options(p, VideoSettings)
    add_options(p, StillSettings, only=("time",))
    p.add_argument("--no-balls", action="store_true", help="remove the scene's balls (scene.json) before rendering")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_param_options(p, index=False)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..render import render_still, render_video
    from ..render.video import STILL_FORMATS, VIDEO_FORMATS

    out = Path(args.out)
    ext = out.suffix.lower()
    if ext not in VIDEO_FORMATS + STILL_FORMATS:
        raise InputError(f"output {out}: use .mp4, .webm, .gif, .webp (a loop) or .png (a still)")
    if not out.parent.exists():
        raise InputError(f"output folder does not exist: {out.parent}")
    if out.is_dir():
        raise InputError(f"output {out} is a folder; give a file name such as {out / 'loop.mp4'}")
    if args.balls and args.no_balls:
        raise InputError("give --ball or --no-balls, not both")
    no_balls = {"balls": ()} if args.no_balls else {}
    settings = from_args(VideoSettings, args, **no_balls)  # checks --seconds and --fps for a still too
    if ext in STILL_FORMATS:
        settings = from_args(StillSettings, args, **no_balls)
    scene = Scene.open(args.scene)
    params = chosen_params(scene, args.params, args.set, settings.index, quiet=args.quiet)
    if settings.balls is not None:
        from ..render.balls import check_balls_on_water
        from ..render.camera import Camera

        cam = Camera.from_params(params, scene.size[0] / scene.size[1])
        check_balls_on_water(settings.balls, scene.mask(), cam)
    say = None if args.quiet else (lambda m: print(m, file=sys.stderr))
    # --ball / --no-balls change scene.json only once the render has succeeded: a refused or
    # interrupted command leaves the scene as it was
    if ext in STILL_FORMATS:
        r = render_still(scene, out, settings, params=params, notify=say)
        if settings.balls is not None:
            scene.set_balls(settings.balls)
        if not args.quiet:
            print(f"wrote {out} ({r.size[0]}x{r.size[1]}, t = {settings.time:g} s) in {r.seconds:.1f} s")
        return 0
    # the even-sides note is printed even with --quiet (it says the output is not the size asked for)
    r = render_video(scene, out, settings, params=params, progress=not args.quiet,
                     notify=lambda m: print(m, file=sys.stderr) if (say or "even sides" in m) else None)
    if settings.balls is not None:
        scene.set_balls(settings.balls)
    if not args.quiet:
        print(f"wrote {out} ({r.size[0]}x{r.size[1]}, {r.frames} frames, {settings.seconds:g} s loop) in {r.seconds:.1f} s")
    return 0
