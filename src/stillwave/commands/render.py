"""`stillwave render`: a seamless loop (.mp4 .webm .gif .webp) or a still (.png) of a scene."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError
from ..params import PARAM_SPECS
from ..scene import Scene
from .common import add_param_options, chosen_params


def add_render_settings(p) -> None:
    g = p.add_argument_group("renderer")
    g.add_argument("--grid", type=int, default=512, help="FFT grid per side, a power of two (default 512)")
    g.add_argument("--spectrum", choices=("elfouhaily", "phillips"), default="elfouhaily", help="wave spectrum (default elfouhaily, as the authors' demo)")
    g.add_argument("--seed", type=int, default=0, help="seed of the wave phases (default 0)")
    g.add_argument("--march-steps", type=int, default=32, help="screen-space steps of the reflection march (default 32)")
    g.add_argument("--fresnel", choices=("dielectric", "schlick"), default="dielectric", help="Fresnel term (default: exact, n = 1.333)")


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
    p.add_argument("--seconds", type=float, default=8.0, help="loop length in seconds (default 8)")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30, at most 120)")
    p.add_argument("--size", metavar="WxH", help="output size (default: the photo's, longest side at most 1920); another aspect is centre-cropped")
    p.add_argument("--time", type=float, default=0.0, help="time of a .png still, in seconds (default 0)")
    p.add_argument("--ball", action="append", default=[], metavar="U,V[,RADIUS[,COLOUR]]",
                   help="a beach ball floating on the water at photo point U,V (0..1, on the water), RADIUS metres "
                        "(default 0.5), COLOUR #rrggbb or a name (default #e8312a); repeatable; replaces the "
                        "scene's balls in scene.json (which `view` shows too)")
    p.add_argument("--no-balls", action="store_true", help="remove the scene's balls (scene.json) before rendering")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_param_options(p)
    add_render_settings(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..render import StillSettings, VideoSettings, render_still, render_video
    from ..render.video import STILL_FORMATS, VIDEO_FORMATS, parse_size

    out = Path(args.out)
    ext = out.suffix.lower()
    if ext not in VIDEO_FORMATS + STILL_FORMATS:
        raise InputError(f"output {out}: use .mp4, .webm, .gif, .webp (a loop) or .png (a still)")
    if not out.parent.exists():
        raise InputError(f"output folder does not exist: {out.parent}")
    if out.is_dir():
        raise InputError(f"output {out} is a folder; give a file name such as {out / 'loop.mp4'}")
    from ..render.video import check_rate  # lazily: the renderer pulls numba
    check_rate(args.seconds, args.fps)
    scene = Scene.open(args.scene)
    params = chosen_params(scene, args.params, args.set, args.index, quiet=args.quiet)
    if args.ball and args.no_balls:
        raise InputError("give --ball or --no-balls, not both")
    if args.ball or args.no_balls:
        from ..render.balls import check_balls_on_water, parse_ball
        from ..render.camera import Camera
        from ..render.output import scene_params

        balls = tuple(parse_ball(b) for b in args.ball)
        cam = Camera.from_params(params if params is not None else scene_params(scene, args.index),
                                 scene.size[0] / scene.size[1])
        check_balls_on_water(balls, scene.mask(), cam)
    else:
        balls = None  # the scene's own
    common = dict(size=parse_size(args.size) if args.size else None, seconds=args.seconds, index=args.index,
                  grid=args.grid, spectrum=args.spectrum, seed=args.seed, march_steps=args.march_steps,
                  fresnel=args.fresnel, balls=balls)
    say = None if args.quiet else (lambda m: print(m, file=sys.stderr))
    # --ball / --no-balls change scene.json only once the render has succeeded: a refused or
    # interrupted command leaves the scene as it was
    if ext in STILL_FORMATS:
        r = render_still(scene, out, StillSettings(time=args.time, **common), params=params, notify=say)
        if balls is not None:
            scene.set_balls(balls)
        if not args.quiet:
            print(f"wrote {out} ({r.size[0]}x{r.size[1]}, t = {args.time:g} s) in {r.seconds:.1f} s")
        return 0
    # the even-sides note is printed even with --quiet (it says the output is not the size asked for)
    r = render_video(scene, out, VideoSettings(fps=args.fps, **common), params=params, progress=not args.quiet,
                     notify=lambda m: print(m, file=sys.stderr) if (say or "even sides" in m) else None)
    if balls is not None:
        scene.set_balls(balls)
    if not args.quiet:
        print(f"wrote {out} ({r.size[0]}x{r.size[1]}, {r.frames} frames, {args.seconds:g} s loop) in {r.seconds:.1f} s")
    return 0
