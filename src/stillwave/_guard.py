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

The guard also holds the folder's lock (:class:`FolderLock`, the file ``.stillwave.lock`` in
it) for the whole run: a second writer into the same folder (a batch, `animate`, `timelapse`,
the studio) is refused with :class:`~stillwave.errors.FolderLocked`, saying who holds it. The
lock is an exclusive ``flock`` on that file, which the kernel drops when its process dies (Ctrl-C,
SIGKILL, out of memory): a lock left behind by a killed run is taken over by the next one
(``guard.lock.took_over`` says whose it was). ``check_out`` refuses a folder whose lock names a
live process on this host before anything else is checked.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import socket
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator

from .errors import FolderLocked, InputError, Interrupted, StillwaveError
from .scene import Scene, create_scene

__all__ = ["RunGuard", "run_guard", "check_out", "scene_for_photo", "FolderLock", "LOCK_FILE", "lock_holder",
           "set_lock_command"]

#: The lock file inside a locked folder (removed when its run ends; left, and taken over, when it was killed).
LOCK_FILE = ".stillwave.lock"


def _start_time(pid: int) -> str | None:
    """The process's start time (clock ticks since boot, /proc/PID/stat field 22), or None where
    there is no /proc: with the pid it names one process, not a later one given the same pid."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rpartition(")")[2].split()[19]


def _alive(info: dict) -> bool | None:
    """Whether the process a lock file names still runs: True / False on this host, None (cannot
    tell) for a process on another host."""
    if info.get("host") != socket.gethostname():
        return None
    try:
        pid = int(info["pid"])
        os.kill(pid, 0)
    except (KeyError, ValueError, TypeError, ProcessLookupError):
        return False
    except PermissionError:
        pass  # it exists (another user's)
    start = info.get("start")
    return start is None or _start_time(pid) in (None, start)


def _read_info(path: Path) -> dict:
    try:
        info = json.loads(path.read_text(encoding="utf-8") or "{}")
    except (OSError, ValueError):
        return {}
    return info if isinstance(info, dict) else {}


def _describe(info: dict) -> str:
    if not info:
        return "another run"
    since = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(info["time"])) if info.get("time") else "?"
    return f"pid {info.get('pid', '?')} on {info.get('host', '?')} (`{info.get('command', '?')}`, since {since})"


_COMMAND: list[str] = []


def set_lock_command(name: str | None) -> None:
    """Name this process's runs in the locks they take (a batch worker: "stillwave batch"); None
    restores the default (the command line's)."""
    _COMMAND[:] = [name] if name else []


def _this_command() -> str:
    """This process as a lock names it: `stillwave SUBCOMMAND`, else the program's name."""
    if _COMMAND:
        return _COMMAND[0]
    prog = Path(sys.argv[0]).name if sys.argv and sys.argv[0] else "python"
    if prog in ("stillwave", "__main__.py") and len(sys.argv) > 1:
        return f"stillwave {sys.argv[1]}"
    return "python" if prog in ("", "-", "-c") else prog


def lock_holder(folder: str | Path) -> dict | None:
    """What the lock file in ``folder`` says of a writer that still runs on this host (pid, host,
    command, time), or None: no lock, a lock left by a dead process, or one held on another host
    (FolderLock.acquire decides those). Takes no lock itself."""
    path = Path(folder) / LOCK_FILE
    if not path.is_file():
        return None
    info = _read_info(path)
    return info if info and _alive(info) else None


def _refusal(folder: Path, info: dict) -> FolderLocked:
    return FolderLocked(
        f"{folder} is in use: {_describe(info)} is writing into it. Wait for that run to finish or stop it "
        f"(a lock left by a killed run is taken over by the next one); a second writer would mix the two runs' files")


class FolderLock:
    """An exclusive lock on a folder: the file ``LOCK_FILE`` in it, ``flock``-ed while held and
    naming its holder (pid, host, command, start time) for the message a second writer gets.

        with FolderLock(out):        # FolderLocked when another live process holds it
            ...

    Not re-entrant: a second acquisition, in this process too, is refused. Where the file system
    has no flock (some network file systems), the holder's pid is checked instead: a dead pid on
    this host is taken over, a lock from another host is refused (delete the file if that run is
    gone)."""

    def __init__(self, folder: str | Path, *, command: str | None = None, name: str = LOCK_FILE) -> None:
        self.folder = Path(folder)
        self.path = self.folder / name  # another name: a lock of its own kind (the studio's jobs)
        self.command = command or _this_command()
        self.took_over: dict | None = None
        """the lock file's contents left by a run that died holding it (None: the folder was free)"""
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def _info(self) -> dict:
        return {"pid": os.getpid(), "host": socket.gethostname(), "start": _start_time(os.getpid()),
                "command": self.command, "time": time.time()}

    def acquire(self) -> "FolderLock":
        import fcntl

        if self._fd is not None:
            raise FolderLocked(f"{self.folder} is already locked by this run")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise InputError(f"cannot create output folder {self.folder}: {e.strerror}") from None
        for _ in range(20):
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o644)
            except OSError as e:
                raise InputError(f"cannot write the lock {self.path}: {e.strerror}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise _refusal(self.folder, _read_info(self.path)) from None
            except OSError as e:
                if e.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL):
                    os.close(fd)
                    raise
                info = _read_info(self.path)  # no flock here: judge by the pid the file names
                if info and _alive(info) is not False:
                    os.close(fd)
                    raise _refusal(self.folder, info) from None
            # the file locked must still be the one at the path (its holder may have removed it
            # between our open and our flock, and a third run made a new one)
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if not same:
                os.close(fd)
                continue
            old = os.read(fd, 65536)
            if old.strip():
                try:
                    self.took_over = json.loads(old)
                except ValueError:
                    self.took_over = {}
            data = json.dumps(self._info()).encode()
            os.ftruncate(fd, 0)
            os.pwrite(fd, data, 0)
            self._fd = fd
            return self
        raise FolderLocked(f"{self.folder}: could not take its lock (other runs keep replacing {self.path})")

    def release(self) -> None:
        """Remove the lock file (when it is still ours: a refused run may have removed the folder)
        and drop the lock."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            if os.fstat(fd).st_ino == os.stat(self.path).st_ino:
                os.unlink(self.path)
        except OSError:
            pass
        finally:
            os.close(fd)

    def __enter__(self) -> "FolderLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def check_out(out: Path, *, force: bool, resume: bool, mask: str | Path | None = None) -> None:
    """InputError unless ``out`` can take the run: a new or empty folder, or one to resume or
    start over in (``resume`` / ``force``, not both); and the user's ``mask`` file exists."""
    if force and resume:
        raise InputError("--force and --resume are exclusive")
    holder = lock_holder(out)
    if holder:
        raise _refusal(out, holder)
    if mask and not Path(mask).is_file():
        raise InputError(f"mask not found: {mask}")
    if out.exists() and not out.is_dir():
        raise InputError(f"output {out} exists and is not a folder")
    if out.is_dir() and any(p.name != LOCK_FILE for p in out.iterdir()) and not (force or resume):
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
    """What the guard knows: the folder, whether this run created it, and its lock."""

    def __init__(self, out: Path, *, command: str | None = None) -> None:
        self.out = Path(out)
        self.created_here = not self.out.exists()
        self.kept = False
        self.lock = FolderLock(self.out, command=command)

    def keep(self) -> None:
        """From now on a refusal keeps the folder (what is finished in it can be resumed)."""
        self.kept = True


@contextmanager
def run_guard(out: str | Path, *, interrupted: str, command: str | None = None) -> Iterator[RunGuard]:
    """Guard a run writing into ``out`` (see the module's docstring); ``interrupted`` is the
    message of the :class:`Interrupted` that a Ctrl-C becomes; ``command`` names the run in the
    lock (what a refused second writer is told)."""
    guard = RunGuard(Path(out), command=command)
    guard.lock.acquire()  # creates ``out``; FolderLocked (nothing changed) when another run holds it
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
    finally:
        guard.lock.release()
