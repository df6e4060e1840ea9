"""`stillwave studio`'s settings: where the scenes live, the port, and the runs' defaults.

Light on purpose (no web framework imported): `stillwave --help` imports every command module.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..options import Validated, setting
from ..render.settings import check_rate, parse_size

__all__ = ["StudioSettings", "DEFAULT_MAX_UPLOAD_MB"]

#: The largest photo the page accepts (MB).
DEFAULT_MAX_UPLOAD_MB = 60.0


@dataclass(frozen=True)
class StudioSettings(Validated):
    """The studio's settings; the run's ones are the defaults the page starts with (each run of
    the page is `stillwave animate PHOTO -o SCENE --resume` with them)."""

    workspace: str | Path | None = setting(None, metavar="DIR")
    """folder of scene folders that the gallery shows and new photos go into (default: a scene's
    parent folder when a scene is given, else the current folder)"""
    port: int = 0
    """port on 127.0.0.1 (0 picks a free one)"""
    browser: bool = setting(True, flag="--no-browser")
    """open the page in the web browser"""
    budget_seconds: float = 60.0
    """time for each run's parameter search"""
    max_evals: int | None = None
    """also stop each search after this many evaluations"""
    size: tuple[int, int] | None = setting(None, parse=parse_size, metavar="WxH")
    """the run's video size (default: the photo's, longest side at most 1920)"""
    seconds: float = 8.0
    """the run's loop length"""
    fps: float = 30.0
    """the run's frames per second"""
    seed: int = 0
    """seed of the search and the waves"""
    max_upload_mb: float = DEFAULT_MAX_UPLOAD_MB
    """the largest photo file the page accepts, in MB"""

    def validate(self) -> None:
        if not 0 <= int(self.port) <= 65535:
            raise InputError(f"--port {self.port}: expected 0..65535")
        if not self.budget_seconds > 0:
            raise InputError("--budget-seconds must be positive")
        if self.max_evals is not None and self.max_evals < 1:
            raise InputError("--max-evals must be at least 1")
        check_rate(self.seconds, self.fps)
        if not self.max_upload_mb > 0:
            raise InputError("--max-upload-mb must be positive")
