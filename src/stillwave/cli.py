"""The `stillwave` command: one subcommand per stage, all reading and writing one scene folder.

Each stage module owns its subcommand through a ``register(subparsers)`` function; this file
only assembles them and turns user errors into one-line messages with a non-zero exit.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from . import __version__
from .errors import StillwaveError

#: Modules that contribute subcommands, in the order `--help` lists them.
STAGE_MODULES = (
    "stillwave.commands.scene",
    "stillwave.commands.segment",
    "stillwave.commands.reflect",
    "stillwave.commands.fit",
    "stillwave.commands.render",
    "stillwave.commands.viewer",
    "stillwave.commands.animate",
    "stillwave.commands.timelapse",
    "stillwave.commands.batch",
    "stillwave.commands.studio",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="stillwave",
        description=(
            "Turn a still photo of a lake, river or sea into a seamless water animation "
            "(Sugimoto et al., SIGGRAPH Asia 2022). Every stage reads and writes one scene folder."
        ),
        epilog="Run `stillwave COMMAND --help` for each command's options.",
    )
    parser.add_argument("--version", action="version", version=f"stillwave {__version__}")
    parser.add_argument("--debug", action="store_true", help="show full tracebacks for errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in STAGE_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def _sigterm(signum, frame):  # pragma: no cover - exercised through a subprocess in the tests
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    import signal
    import threading

    # SIGTERM (a `kill`, a closed terminal's session manager, a batch system's time limit) unwinds
    # like Ctrl-C: every atomic write removes its temporary file and no half-written output remains
    if threading.current_thread() is threading.main_thread() and hasattr(signal, "SIGTERM"):
        signal.signal(signal.SIGTERM, _sigterm)
    try:
        parser = build_parser()  # imports the stages (torch, numba): seconds
    except KeyboardInterrupt:
        print("stillwave: interrupted", file=sys.stderr)
        return 130
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 1
    try:
        rc = args.func(args)
        return int(rc or 0)
    except StillwaveError as e:
        if args.debug:
            raise
        print(f"stillwave {args.command}: error: {e}", file=sys.stderr)
        for note in getattr(e, "__notes__", ()):
            print(f"stillwave {args.command}: {note}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print(f"stillwave {args.command}: interrupted; files already written are complete", file=sys.stderr)
        return 130
    except MemoryError:
        if args.debug:
            raise
        print(f"stillwave {args.command}: error: out of memory; try a smaller --size or photo", file=sys.stderr)
        return 4
    except BrokenPipeError:  # pragma: no cover
        os._exit(1)
