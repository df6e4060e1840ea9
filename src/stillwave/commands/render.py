"""`stillwave render`: a seamless loop (.mp4 .webm .gif .webp) or a still (.png) of a scene."""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

from ..errors import InputError
from ..params import PARAM_SPECS
from ..render import RenderSettings, render_frame
from ..render.video import (
    STILL_FORMATS,
    VIDEO_FORMATS,
    default_size,
    fit_window,
    images_for_output,
    iter_loop_frames,
    loop_times,
    parse_size,
    write_still,
    write_video,
)
from ..scene import Scene
from .common import add_param_options, chosen_params, scene_images


def add_render_settings(p) -> None:
    g = p.add_argument_group("renderer")
    g.add_argument("--grid", type=int, default=512, help="FFT grid per side, a power of two (default 512)")
    g.add_argument("--spectrum", choices=("elfouhaily", "phillips"), default="elfouhaily", help="wave spectrum (default elfouhaily, as the authors' demo)")
    g.add_argument("--seed", type=int, default=0, help="seed of the wave phases (default 0)")
    g.add_argument("--march-steps", type=int, default=32, help="screen-space steps of the reflection march (default 32)")
    g.add_argument("--fresnel", choices=("dielectric", "schlick"), default="dielectric", help="Fresnel term (default: exact, n = 1.333)")


def settings_from_args(args, loop_seconds: float) -> RenderSettings:
    try:
        return RenderSettings(
            grid=args.grid, spectrum=args.spectrum, seed=args.seed, loop_seconds=loop_seconds,
            march_steps=args.march_steps, fresnel=args.fresnel,
        )
    except ValueError as e:
        raise InputError(str(e)) from None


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
    p.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    p.add_argument("--size", metavar="WxH", help="output size (default: the photo's, longest side at most 1920); another aspect is centre-cropped")
    p.add_argument("--time", type=float, default=0.0, help="time of a .png still, in seconds (default 0)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_param_options(p)
    add_render_settings(p)
    p.set_defaults(func=run)


def run(args) -> int:
    out = Path(args.out)
    ext = out.suffix.lower()
    if ext not in VIDEO_FORMATS + STILL_FORMATS:
        raise InputError(f"output {out}: use .mp4, .webm, .gif, .webp (a loop) or .png (a still)")
    if not out.parent.exists():
        raise InputError(f"output folder does not exist: {out.parent}")
    if out.is_dir():
        raise InputError(f"output {out} is a folder; give a file name such as {out / 'loop.mp4'}")
    if not (args.seconds > 0 and args.fps > 0):
        raise InputError("--seconds and --fps must be positive")
    scene = Scene.open(args.scene)
    params = chosen_params(scene, args.params, args.set, args.index, quiet=args.quiet)
    size = parse_size(args.size) if args.size else default_size(scene.size)
    settings = settings_from_args(args, loop_seconds=args.seconds)
    window = fit_window(scene.size, size)
    need = (int(size[0] / (window[2] - window[0]) + 1), int(size[1] / (window[3] - window[1]) + 1))
    images = scene_images(scene, max_size=need, quiet=args.quiet)
    t0 = time.perf_counter()
    if ext in STILL_FORMATS:
        window = fit_window(images.size, size)
        imgs = images_for_output(images, size, window)
        frame = render_frame(imgs, params, args.time, size=size, window=window, settings=settings)
        write_still(out, frame)
        if not args.quiet:
            print(f"wrote {out} ({size[0]}x{size[1]}, t = {args.time:g} s) in {time.perf_counter() - t0:.1f} s")
        return 0
    if ext in (".mp4", ".webm") and (size[0] % 2 or size[1] % 2):
        size = (size[0] - size[0] % 2, size[1] - size[1] % 2)
        print(f"note: {ext} needs even sides; rendering {size[0]}x{size[1]}", file=sys.stderr)
    n = len(loop_times(args.seconds, args.fps))
    frames = iter_loop_frames(images, params, seconds=args.seconds, fps=args.fps, size=size, settings=settings)
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=n, unit="frame", desc=f"render {out.name}", file=sys.stderr)
    try:
        write_video(out, frames, size=size, fps=args.fps, n_frames=n, progress=(lambda i: bar.update(1)) if bar else None)
    finally:
        if bar:
            bar.close()
    if not args.quiet:
        print(f"wrote {out} ({size[0]}x{size[1]}, {n} frames, {args.seconds:g} s loop) in {time.perf_counter() - t0:.1f} s")
    return 0
