"""What the multi-stage runs (`stillwave.animate`, `stillwave.timelapse`) share: the checks of
their output folder, the scene they start from, and the run guard.

    with run_guard(out, interrupted="interrupted; finished stages are kept in ...") as guard:
        ...  # the stages, which create ``out`` and write into it

- Ctrl-C (KeyboardInterrupt) becomes :class:`Interrupted` with the given message: what the
  stages finished stays in ``out``, to be resumed;
- an :class:`Interrupted` raised inside passes through unchanged, and keeps ``out`` too;
- any other :class:`StillwaveError` (a refusal: bad input, no water, ...) removes ``out`` when
  this run created it (it did not exist when the guard was entered), so a refused run leaves
  nothing behind; a folder that existed before (``--force`` / ``--resume``) is never removed.
  Once the run has called ``guard.keep()`` (its first costly stage is finished), a refusal keeps
  the folder too, and the error carries a note (printed by the CLI) to fix the cause and rerun
  with ``--resume``: a late refusal does not throw away minutes of work.

Other exceptions (bugs) pass through and leave the folder as it is, for inspection.
"""

from __future__ import annotations

import shutil
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator

from .errors import InputError, Interrupted, StillwaveError
from .scene import Scene, create_scene

__all__ = ["RunGuard", "run_guard", "check_out", "scene_for_photo"]


def check_out(out: Path, *, force: bool, resume: bool, mask: str | Path | None = None) -> None:
    """InputError unless ``out`` can take the run: a new or empty folder, or one to resume or
    start over in (``resume`` / ``force``, not both); and the user's ``mask`` file exists."""
    if force and resume:
        raise InputError("--force and --resume are exclusive")
    if mask and not Path(mask).is_file():
        raise InputError(f"mask not found: {mask}")
    if out.exists() and not out.is_dir():
        raise InputError(f"output {out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (force or resume):
        raise InputError(f"{out} is not empty; pass --resume to continue the run there or --force to start over")


def scene_for_photo(photo: Path, out: Path, *, resume: bool, say: Callable[[str], None]) -> Scene:
    """The run's scene: with ``resume`` the one in ``out`` (refused when it holds another photo),
    else a new one (an old scene's outputs go with it)."""
    if resume and Scene.is_scene(out):
        scene = Scene.open(out)
        if not scene.holds_photo(photo):
            raise InputError(f"--resume: {out} holds the scene of another photo ({scene.meta['photo'].get('source')}); "
                             "give that photo, or --force to start over with this one")
        say("  kept the existing scene")
        return scene
    return create_scene(photo, out, force=True)


class RunGuard:
    """What the guard knows: the folder and whether this run created it."""

    def __init__(self, out: Path) -> None:
        self.out = Path(out)
        self.created_here = not self.out.exists()
        self.kept = False

    def keep(self) -> None:
        """From now on a refusal keeps the folder (what is finished in it can be resumed)."""
        self.kept = True


@contextmanager
def run_guard(out: str | Path, *, interrupted: str) -> Iterator[RunGuard]:
    """Guard a run writing into ``out`` (see the module's docstring); ``interrupted`` is the
    message of the :class:`Interrupted` that a Ctrl-C becomes."""
    guard = RunGuard(Path(out))
    try:
        yield guard
    except KeyboardInterrupt:
        raise Interrupted(interrupted) from None
    except Interrupted:
        raise
    except StillwaveError as e:
        if guard.kept:
            if guard.out.is_dir():
                e.add_note(f"the finished stages are kept in {guard.out}: fix that and rerun with --resume")
        elif guard.created_here and guard.out.is_dir():
            shutil.rmtree(guard.out, ignore_errors=True)  # a refused run leaves nothing behind
        raise
