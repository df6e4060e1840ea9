"""`stillwave studio [PHOTO|SCENE_DIR]`: the whole job in a local web page (stillwave.studio)."""

from __future__ import annotations

import argparse

from ..options import add_options, from_args
from ..studio.settings import StudioSettings

__all__ = ["register", "run"]

#: {subcommand: (the settings classes whose fields are its options, its other arguments: the
#: photo or scene to open first)}
OPTIONS = {"studio": ((StudioSettings,), ("photo_or_scene",))}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "studio",
        help="the whole job in a local web page: open a photo, fix the mask by clicks, edit, export",
        description=(
            "Start a local server on 127.0.0.1 and open the browser on it: open a photo (drag and drop, "
            "a file picker, or a scene of the workspace), run the stages with live progress, fix the mask "
            "with clicks or a brush, edit the water live and export the loop, a still, the viewer and the "
            "parameters. The address carries a per-launch token; every scene is an ordinary scene folder."
        ),
    )
    p.add_argument("photo_or_scene", nargs="?", metavar="PHOTO|SCENE_DIR",
                   help="a photo (copied into a new scene of the workspace) or a scene folder to open first")
    add_options(p, StudioSettings)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..studio.server import serve

    return serve(args.photo_or_scene, from_args(StudioSettings, args))
