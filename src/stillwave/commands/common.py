"""Small pieces the stage commands share."""

from __future__ import annotations

import sys

from ..errors import InputError
from ..params import Params, load_params_file, parse_set_args
from ..scene import Scene


def chosen_params(scene: Scene | None, params_file: str | None, sets: list[str] | None, index: int = 0, *, quiet: bool = False) -> Params:
    """--params file, else the scene's own set ``index``, else the defaults; then --set edits."""
    if params_file:
        plist = load_params_file(params_file)
    elif scene is not None:
        plist = scene.params()
    else:
        plist = []
    if not plist:
        if not quiet:
            print("note: no fitted parameters in the scene (run `stillwave fit`); using the defaults", file=sys.stderr)
        base = Params()
    else:
        if not -len(plist) <= index < len(plist):
            raise InputError(f"--index {index}: there are only {len(plist)} parameter set(s)")
        base = plist[index]
    return parse_set_args(sets or [], base)


def add_param_options(p, *, index: bool = True) -> None:
    """--params and --set (and --index, unless the command's settings have it)."""
    p.add_argument("--params", metavar="P.json", help="parameters to use (our format or the authors' demo format) instead of the scene's")
    if index:
        p.add_argument("--index", type=int, default=0, help="which parameter set of a time-lapse scene to use (default 0)")
    p.add_argument(
        "--set", action="append", metavar="NAME=VALUE", default=[],
        help="edit one parameter, e.g. --set windspeed=12 --set fov=60 (repeatable; the names are listed at the end of --help)",
    )
