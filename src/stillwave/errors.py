"""User-facing errors: the CLI prints these as one line and exits non-zero, no traceback."""

from __future__ import annotations


class StillwaveError(Exception):
    """An error caused by the user's input or environment, with a message that says what to do."""

    exit_code = 2


class InputError(StillwaveError):
    """A file or value given by the user cannot be used."""


class ParamError(InputError, ValueError):
    """A parameter value is missing, malformed or out of range."""


class NoWaterError(StillwaveError):
    """The photo has (almost) no water."""

    exit_code = 3


class Interrupted(StillwaveError):
    """A stage was stopped (Ctrl-C, SIGTERM) after saving what it had; it can be resumed."""

    exit_code = 130


class FolderLocked(InputError):
    """Another stillwave run (batch, animate, timelapse, the studio) is writing into the folder."""
