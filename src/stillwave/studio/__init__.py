"""`stillwave studio`: the whole job in a local web page (docs/STUDIO.md).

    stillwave studio [PHOTO|SCENE_DIR] [--workspace DIR] [--port N] [--no-browser]

- settings.py: StudioSettings (the command's options);
- server.py: the Starlette app behind its guard (127.0.0.1, the launch's token, the Host and
  Origin checks), the routes, the event stream, `serve`;
- jobs.py: each run, mask fix and export is a `python -m stillwave ...` subprocess, one per
  scene at a time; Cancel is SIGTERM;
- workspace.py: the scene folders of the workspace, the names' checks, the uploads;
- static/: the page (index.html, app.js, app.css), shipped in the package: no CDN.
"""

from __future__ import annotations

from .settings import StudioSettings

__all__ = ["StudioSettings"]
