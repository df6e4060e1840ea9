"""`stillwave scene`: create a scene folder from a photo and, optionally, a mask, a reflection
texture and parameters made elsewhere."""

from __future__ import annotations

from ..scene import create_scene

#: {subcommand: (settings classes, its arguments)}: `scene` has no settings, only files.
OPTIONS = {"scene": ((), ("photo", "out", "mask", "reflection", "params", "force"))}


def register(sub) -> None:
    p = sub.add_parser(
        "scene",
        help="create a scene folder from a photo (and optional mask, texture, parameters)",
        description="Create a scene folder from files. Later stages fill in what is missing.",
    )
    p.add_argument("photo", help="the photo (JPEG, PNG, TIFF, WebP...; EXIF rotation is applied)")
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="scene folder to create")
    p.add_argument("--mask", metavar="MASK.png", help="water mask, same size as the photo (white = water)")
    p.add_argument("--reflection", metavar="TEX.png", help="reflection texture, same size as the photo")
    p.add_argument("--params", metavar="P.json", help="parameter sets (our format or the authors' demo format)")
    p.add_argument("--force", action="store_true", help="replace an existing scene")
    p.set_defaults(func=run)


def run(args) -> int:
    scene = create_scene(
        args.photo, args.out, mask_path=args.mask, reflection_path=args.reflection, params_path=args.params, force=args.force
    )
    w, h = scene.size
    have = [k for k in ("mask", "reflection") if scene.has(k)] + (["params"] if scene.params() else [])
    print(f"scene {scene.root}: {w}x{h} photo" + (f", with {', '.join(have)}" if have else ""))
    return 0
