"""`stillwave animate`: photo -> segment -> reflect -> fit -> render (-> viewer), one command.

Each stage is the same command a user can run alone; this one runs them in order on one scene
folder, times them, and with --resume skips every stage whose output is already complete.
Every stage writes atomically, so an interrupted run leaves only complete files behind.
"""

from __future__ import annotations

import importlib.resources
import importlib.util
import json
import shutil
import sys
import time
from pathlib import Path

from ..errors import InputError, NoWaterError, StillwaveError
from ..scene import Scene, create_scene

EXAMPLE = "lake.jpg"
#: Less water than this (fraction of the photo) is refused: there is nothing to animate.
MIN_WATER_FRACTION = 0.005


def example_photo() -> Path:
    p = importlib.resources.files("stillwave") / "examples" / EXAMPLE
    with importlib.resources.as_file(p) as f:
        return Path(f)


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
    p.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="edit a fitted parameter before rendering (repeatable)")
    p.add_argument("--no-viewer", action="store_true", help="do not write viewer.html")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--force", action="store_true", help="start over in an existing OUT")
    g.add_argument("--resume", action="store_true", help="continue an earlier run in OUT, skipping completed stages")
    p.set_defaults(func=run)


def _stage_cmd(argv: list[str]) -> int:
    from ..cli import build_parser

    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


def _video_ok(path: Path, n_frames: int, size: tuple[int, int] | None) -> bool:
    """A complete loop: it opens, has the expected number of frames and size."""
    if not path.is_file() or path.stat().st_size == 0:
        return False
    try:
        import imageio_ffmpeg

        gen = imageio_ffmpeg.read_frames(str(path))
        meta = gen.__next__()
        n = sum(1 for _ in gen)
        if size is not None and tuple(meta["size"]) != tuple(size):
            return False
        return n == n_frames
    except Exception:
        return False


def run(args) -> int:
    if args.example:
        if args.photo:
            raise InputError("give either a photo or --example, not both")
        photo = example_photo()
    elif not args.photo:
        raise InputError("no photo given: `stillwave animate PHOTO -o OUT/` (or --example)")
    else:
        photo = Path(args.photo)
    out = Path(args.out)
    if args.mask and not Path(args.mask).is_file():
        raise InputError(f"mask not found: {args.mask}")
    if out.exists() and not out.is_dir():
        raise InputError(f"output {out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (args.force or args.resume):
        raise InputError(f"{out} is not empty; pass --resume to continue the run there or --force to start over")
    if not (args.seconds > 0 and args.fps > 0 and args.budget_seconds > 0):
        raise InputError("--seconds, --fps and --budget-seconds must be positive")
    from ..render.video import default_size, loop_times, parse_size

    size = parse_size(args.size) if args.size else None
    seed = ["--seed", str(args.seed)]
    times: dict[str, float] = {}
    stages = ["scene", "segment", "reflect", "fit", "render"] + ([] if args.no_viewer else ["view"])
    created_here = not out.exists()

    def banner(i: int, name: str, what: str) -> None:
        print(f"[{i}/{len(stages)}] {name}: {what}", file=sys.stderr, flush=True)

    t_all = time.perf_counter()
    try:
        # 1. the scene folder
        banner(1, "scene", str(photo))
        t = time.perf_counter()
        if args.resume and Scene.is_scene(out):
            scene = Scene.open(out)
            print("  kept the existing scene", file=sys.stderr)
        else:
            if args.force and out.is_dir():
                for name in ("mask.png", "reflection.png", "fit.jsonl", "fit.png", "best.png", "loop.mp4", "viewer.html", "fit_state.json"):
                    (out / name).unlink(missing_ok=True)
            scene = create_scene(photo, out, force=True)
        times["scene"] = time.perf_counter() - t
        size = size or default_size(scene.size)
        n_frames = len(loop_times(args.seconds, args.fps))

        # 2. water mask
        banner(2, "segment", "finding the water" if not args.mask else f"your mask {args.mask}")
        t = time.perf_counter()
        if args.resume and scene.has("mask") and not args.mask:
            print("  kept mask.png", file=sys.stderr)
        else:
            _stage_cmd(["segment", str(out)] + (["--mask", str(args.mask)] if args.mask else []))
        times["segment"] = time.perf_counter() - t
        scene = Scene.open(out)
        frac = float((scene.mask() >= 128).mean())
        if frac < MIN_WATER_FRACTION:
            raise NoWaterError(
                f"{'your mask' if args.mask else 'the photo'} has almost no water ({frac * 100:.2f}% of the photo; "
                f"at least {MIN_WATER_FRACTION * 100:.1f}% is needed)"
                + ("" if args.mask else "; if it does show water, pass a mask with --mask FILE (white = water)")
            )

        # 3. reflection texture
        banner(3, "reflect", "predicting the reflection texture")
        t = time.perf_counter()
        if args.resume and scene.has("reflection"):
            print("  kept reflection.png", file=sys.stderr)
        else:
            _stage_cmd(["reflect", str(out)])
        times["reflect"] = time.perf_counter() - t
        scene = Scene.open(out)

        # 4. parameters
        banner(4, "fit", f"estimating the parameters ({args.budget_seconds:g} s)")
        t = time.perf_counter()
        fit_done = bool(scene.meta.get("fit")) and bool(scene.params())
        if args.resume and fit_done:
            print("  kept the fitted parameters", file=sys.stderr)
        else:
            resume = ["--resume"] if args.resume and (out / "fit.jsonl").is_file() else []
            evals = ["--max-evals", str(args.max_evals)] if args.max_evals else []
            rc = _stage_cmd(["fit", str(out), "--budget-seconds", str(args.budget_seconds), "--quiet"] + seed + resume + evals)
            if rc != 0:
                raise StillwaveError("the parameter search was interrupted; rerun with --resume to finish it")
        times["fit"] = time.perf_counter() - t
        scene = Scene.open(out)

        # 5. the loop
        video = out / "loop.mp4"
        banner(5, "render", f"{size[0]}x{size[1]}, {n_frames} frames -> {video}")
        t = time.perf_counter()
        if args.resume and not args.set and _video_ok(video, n_frames, size):
            print("  kept loop.mp4", file=sys.stderr)
        else:
            sets = [x for s in args.set for x in ("--set", s)]
            _stage_cmd(["render", str(out), "-o", str(video), "--seconds", str(args.seconds), "--fps", str(args.fps),
                        "--size", f"{size[0]}x{size[1]}"] + sets + seed)
        times["render"] = time.perf_counter() - t

        # 6. the viewer
        if not args.no_viewer:
            banner(6, "view", f"writing {out / 'viewer.html'}")
            t = time.perf_counter()
            if importlib.util.find_spec("stillwave.viewer.cli") is None:
                print("  the viewer is not part of this build; skipped", file=sys.stderr)
            else:
                _stage_cmd(["view", str(out), "-o", str(out / "viewer.html")])
            times["view"] = time.perf_counter() - t
    except KeyboardInterrupt:
        print(f"stillwave animate: interrupted; finished stages are kept in {out}; `stillwave animate "
              f"{'--example' if args.example else photo} -o {out} --resume` continues", file=sys.stderr)
        return 130
    except StillwaveError:
        if created_here and out.is_dir():
            shutil.rmtree(out, ignore_errors=True)  # a refused run leaves nothing behind
        raise

    scene = Scene.open(out)
    total = time.perf_counter() - t_all
    fit = scene.meta.get("fit", {})
    p = scene.params()[0]
    print("", file=sys.stderr)
    print(f"done in {total:.1f} s  (" + ", ".join(f"{k} {v:.1f} s" for k, v in times.items()) + ")", file=sys.stderr)
    print(f"  water: {scene.meta.get('water_fraction', 0) * 100:.1f}% of the photo", file=sys.stderr)
    if fit:
        print(f"  energy: {fit.get('energy', float('nan')):.4f} ({fit.get('optimizer', '?')}, {fit.get('evals', '?')} evaluations)", file=sys.stderr)
    print(
        f"  waves: wind {p.windspeed:.1f} m/s from {p.winddir:.0f} deg, choppiness {p.choppiness:.2f}, patch {p.patch_size:.0f} m; "
        f"camera: {p.height:.1f} m high, pitch {p.angle:.1f} deg, fov {p.fov:.1f} deg",
        file=sys.stderr,
    )
    files = [f for f in ("scene.json", scene.meta["files"]["photo"], "mask.png", "reflection.png", "fit.jsonl", "fit.png",
                         "best.png", "loop.mp4", "viewer.html") if (out / f).is_file()]
    print(f"  files in {out}: {', '.join(files)}", file=sys.stderr)
    print(json.dumps({"out": str(out), "seconds": round(total, 2), "stages": {k: round(v, 2) for k, v in times.items()},
                      "energy": fit.get("energy"), "water_fraction": scene.meta.get("water_fraction")}))
    return 0
