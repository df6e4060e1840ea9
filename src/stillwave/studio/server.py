"""The studio's server: a Starlette app on uvicorn, bound to 127.0.0.1, with a per-launch token.

Why Starlette and uvicorn: Starlette is a small, kept ASGI toolkit (routing, streaming
responses for server-sent events, static files, a test client) with two small dependencies
(anyio, and uvicorn's h11 to serve it); FastAPI would add pydantic and a schema layer this
handful of JSON routes does not need, Flask/Werkzeug is WSGI (one thread per open
event stream), aiohttp brings its own HTTP stack and client. uvicorn is the reference ASGI
server, and serves a socket we bind ourselves (so port 0 picks a free port, and the address is
127.0.0.1 whatever the settings say).

Security (docs/STUDIO.md): every request must carry the launch's random token (``?token=`` or
the ``X-Studio-Token`` header), so neither another local user nor a web page open in the same
browser can drive the studio (a cross-site page cannot read the token: it is in no cookie and
every answer forbids framing by other origins); the Host header must name 127.0.0.1 or
localhost on our port (DNS rebinding), an Origin header, when sent, our origin (CSRF). Uploads
are limited in size and checked by stillwave.io's loader (through create_scene); every scene or
file name from the page is checked by stillwave.studio.workspace (path traversal).

The heavy work runs in subprocesses (stillwave.studio.jobs), so the event loop stays free: a
request answers in milliseconds while a fit runs (bench/studio.py measures it).
"""

from __future__ import annotations

import asyncio
import hmac
import json
import secrets
import socket
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import parse_qs

from ..errors import InputError, StillwaveError
from .jobs import Busy, JobManager
from .settings import StudioSettings
from .workspace import (EXPORT_FILES, SCRIBBLE_FILE, STAGES, create_from_upload, fit_curve, list_scenes,
                        overlay_png, scene_dir, scene_file, scene_status, thumbnail_jpeg, write_export_params)

__all__ = ["Studio", "create_app", "serve", "bind", "HOST"]

#: The only address the studio listens on.
HOST = "127.0.0.1"
STATIC = Path(__file__).with_name("static")
STATIC_FILES = {"app.js": "text/javascript; charset=utf-8", "app.css": "text/css; charset=utf-8"}
PAGE_CSP = ("default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; media-src 'self'; "
            "connect-src 'self'; frame-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'")
#: the viewer page's own policy (its meta tag says the same): inline code, data: images, no requests
VIEWER_CSP = ("default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; img-src data: blob:; "
              "connect-src 'none'; frame-ancestors 'self'")


#: the viewer page inside the studio: its panel (the raw sliders) shows only with "Advanced"
EMBED_STYLE = ("<style id=\"studio-style\">#panel{display:none} body.advanced #panel{display:block} "
               "#stage{min-height:0;height:100vh}</style>")


@dataclass
class Studio:
    """One launch: the workspace, the token, the port, the settings, the jobs, the caches."""

    workspace: Path
    token: str
    port: int
    settings: StudioSettings = field(default_factory=StudioSettings)
    open_scene: str | None = None
    jobs: JobManager = None  # type: ignore[assignment]
    cache: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.workspace = Path(self.workspace).resolve()
        if self.jobs is None:
            self.jobs = JobManager(self.workspace)

    @property
    def hosts(self) -> set[str]:
        return {f"{HOST}:{self.port}", f"localhost:{self.port}"}

    @property
    def origins(self) -> set[str]:
        return {f"http://{h}" for h in self.hosts}

    @property
    def url(self) -> str:
        return f"http://{HOST}:{self.port}/?token={self.token}" + (f"#scene={self.open_scene}" if self.open_scene else "")

    @property
    def max_upload(self) -> int:
        return int(self.settings.max_upload_mb * 1e6)


# --- the guard: host, origin, token, and the security headers ----------------------------------
_SECURITY_HEADERS = [(b"x-content-type-options", b"nosniff"), (b"referrer-policy", b"no-referrer"),
                     (b"cross-origin-resource-policy", b"same-origin"), (b"cache-control", b"no-store")]


async def _plain(send, status: int, text: str) -> None:
    body = text.encode("utf-8")
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"text/plain; charset=utf-8"), (b"content-length", str(len(body)).encode()),
                            *_SECURITY_HEADERS]})
    await send({"type": "http.response.body", "body": body})


class Guard:
    """ASGI middleware: refuses a request with a foreign Host or Origin, or without the token."""

    def __init__(self, app, studio: Studio) -> None:
        self.app = app
        self.studio = studio

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] == "lifespan":
            return await self.app(scope, receive, send)
        if scope["type"] != "http":  # no websockets
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008})
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        if headers.get("host", "") not in self.studio.hosts:
            return await _plain(send, 421, "stillwave studio: wrong Host header (open the address the studio printed)")
        origin = headers.get("origin")
        if origin is not None and origin not in self.studio.origins:
            return await _plain(send, 403, "stillwave studio: requests from other web pages are refused")
        qs = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        given = headers.get("x-studio-token") or (qs.get("token") or [""])[0]
        if not hmac.compare_digest(given.encode(), self.studio.token.encode()):
            return await _plain(send, 403, "stillwave studio: this address needs the token the studio printed when it "
                                           "started (open the whole link, ?token=...)")

        async def send_secure(msg):
            if msg["type"] == "http.response.start":
                have = {k.lower() for k, _ in msg.get("headers", [])}
                msg = {**msg, "headers": [*msg.get("headers", []),
                                          *[(k, v) for k, v in _SECURITY_HEADERS if k not in have]]}
            await send(msg)

        await self.app(scope, receive, send_secure)


# --- the app -------------------------------------------------------------------------------------
def create_app(studio: Studio):
    """The studio's ASGI app (Starlette, behind :class:`Guard`)."""
    import anyio
    from starlette.applications import Starlette
    from starlette.requests import Request
    from starlette.responses import JSONResponse, Response, StreamingResponse
    from starlette.routing import Route

    ws = studio.workspace
    run_sync = anyio.to_thread.run_sync

    def err(status: int, msg: str) -> JSONResponse:
        return JSONResponse({"error": msg}, status_code=status)

    def guarded(fn):
        async def handler(request: Request):
            try:
                return await fn(request)
            except Busy as e:
                return err(409, str(e))
            except FileNotFoundError as e:
                return err(404, str(e).strip("'\""))
            except StillwaveError as e:
                return err(400, str(e))
            except (ValueError, TypeError, KeyError) as e:
                return err(400, f"bad request: {e}")
        handler.__name__ = fn.__name__
        return handler

    async def body_json(request: Request) -> dict:
        raw = await request.body()
        if len(raw) > 2_000_000:
            raise InputError("request too large")
        try:
            obj = json.loads(raw or b"{}")
        except json.JSONDecodeError as e:
            raise InputError(f"not JSON: {e}") from None
        if not isinstance(obj, dict):
            raise InputError("expected a JSON object")
        return obj

    def name_of(request: Request) -> tuple[str, Path]:
        name = request.path_params["name"]
        return name, scene_dir(ws, name)

    # --- pages -----------------------------------------------------------------------------
    async def index(request: Request):
        html = (STATIC / "index.html").read_text(encoding="utf-8").replace("{{TOKEN}}", studio.token)
        return Response(html, media_type="text/html; charset=utf-8",
                        headers={"content-security-policy": PAGE_CSP, "x-frame-options": "DENY"})

    async def static(request: Request):
        fname = request.path_params["fname"]
        if fname not in STATIC_FILES:
            return err(404, "no such file")
        return Response((STATIC / fname).read_bytes(), media_type=STATIC_FILES[fname])

    @guarded
    async def info(request: Request):
        s = studio.settings
        return JSONResponse({
            "workspace": str(ws), "open": studio.open_scene, "max_upload": studio.max_upload, "stages": list(STAGES),
            "defaults": {"budget_seconds": s.budget_seconds, "max_evals": s.max_evals, "seed": s.seed,
                         "size": f"{s.size[0]}x{s.size[1]}" if s.size else "", "seconds": s.seconds, "fps": s.fps},
        })

    @guarded
    async def scenes(request: Request):
        items = await run_sync(list_scenes, ws)
        for it in items:
            j = studio.jobs.running(it["name"])
            it["busy"] = j.kind if j else None
        return JSONResponse({"scenes": items})

    @guarded
    async def upload(request: Request):
        filename = request.query_params.get("filename", "photo")
        limit = studio.max_upload
        mb = f"{studio.settings.max_upload_mb:g} MB"
        try:
            declared = int(request.headers.get("content-length", "0"))
        except ValueError:
            declared = 0
        if declared > limit:
            return err(413, f"{Path(filename).name} is too large ({declared / 1e6:.1f} MB); the studio takes photos up to {mb}")
        chunks, n = [], 0
        async for chunk in request.stream():
            n += len(chunk)
            if n > limit:
                return err(413, f"{Path(filename).name} is too large; the studio takes photos up to {mb}")
            chunks.append(chunk)
        name = await run_sync(create_from_upload, ws, b"".join(chunks), filename)
        return JSONResponse({"name": name})

    # --- a scene ---------------------------------------------------------------------------
    def snapshot(name: str, d: Path) -> dict:
        job = studio.jobs.current(name)
        try:
            st = scene_status(d)
        except StillwaveError as e:
            st = {"name": name, "error": str(e)}
        return {"scene": st, "job": job.view() if job else None, "curve": fit_curve(d)}

    @guarded
    async def scene(request: Request):
        name, d = name_of(request)
        return JSONResponse(await run_sync(snapshot, name, d))

    @guarded
    async def file(request: Request):
        name = request.path_params["name"]
        f = scene_file(ws, name, request.path_params["fname"])
        from starlette.responses import FileResponse

        headers = {"content-security-policy": "default-src 'none'; img-src data:; style-src 'unsafe-inline'; sandbox"}
        disp = "attachment" if request.query_params.get("download") else "inline"
        return FileResponse(f, headers=headers, content_disposition_type=disp, filename=f"{name}-{f.name}")

    async def cached(key: tuple, make):
        hit = studio.cache.get(key[0])
        if hit is not None and hit[0] == key:
            return hit[1]
        val = await run_sync(make)
        studio.cache[key[0]] = (key, val)
        return val

    def mtimes(d: Path, *names: str) -> tuple:
        out = []
        for n in names:
            try:
                out.append((d / n).stat().st_mtime_ns)
            except OSError:
                out.append(None)
        return tuple(out)

    @guarded
    async def thumb(request: Request):
        name, d = name_of(request)
        data = await cached((f"thumb:{name}", mtimes(d, "photo.jpg", "photo.png")), lambda: thumbnail_jpeg(d))
        return Response(data, media_type="image/jpeg")

    @guarded
    async def overlay(request: Request):
        name, d = name_of(request)
        if not (d / "mask.png").is_file():
            return err(404, "no mask yet")
        data = await cached((f"overlay:{name}", mtimes(d, "mask.png")), lambda: overlay_png(d))
        return Response(data, media_type="image/png")

    @guarded
    async def viewer(request: Request):
        from ..viewer import ViewerSettings, build_viewer_from_scene

        name, d = name_of(request)
        if not (d / "mask.png").is_file():
            return err(409, "the live viewer needs the water mask: run Animate first")
        key = (f"viewer:{name}", mtimes(d, "scene.json", "mask.png", "reflection.png"))
        html = await cached(key, lambda: build_viewer_from_scene(d, ViewerSettings(max_size=1280)))
        if request.query_params.get("embed") == "1":  # in the studio: its own panel is "Advanced"
            html = html.replace("</head>", EMBED_STYLE + "</head>", 1)
        return Response(html, media_type="text/html; charset=utf-8",
                        headers={"content-security-policy": VIEWER_CSP, "x-frame-options": "SAMEORIGIN"})

    @guarded
    async def events(request: Request):
        name, d = name_of(request)

        async def stream():
            last, beat = None, time.monotonic()
            yield "retry: 1500\n\n"
            while True:
                snap = await run_sync(snapshot, name, d)
                text = json.dumps(snap)
                now = time.monotonic()
                if text != last:
                    yield f"data: {text}\n\n"
                    last, beat = text, now
                elif now - beat > 10:
                    yield ": keep-alive\n\n"
                    beat = now
                running = snap["job"] is not None and snap["job"]["state"] in ("starting", "running")
                await asyncio.sleep(0.4 if running else 1.0)

        return StreamingResponse(stream(), media_type="text/event-stream",
                                 headers={"cache-control": "no-store", "x-accel-buffering": "no"})

    def _num(obj: dict, key: str, default, kind=float):
        v = obj.get(key, default)
        if v in (None, ""):
            return default
        try:
            return kind(v)
        except (TypeError, ValueError):
            raise InputError(f"{key}: expected a number, got {v!r}") from None

    def _size(text) -> str | None:
        from ..render.settings import parse_size

        if not text:
            return None
        w, h = parse_size(str(text))
        return f"{w}x{h}"

    @guarded
    async def run(request: Request):
        name, d = name_of(request)
        obj = await body_json(request)
        s = studio.settings
        budget = _num(obj, "budget_seconds", s.budget_seconds)
        max_evals = _num(obj, "max_evals", s.max_evals, int)
        seconds, fps = _num(obj, "seconds", s.seconds), _num(obj, "fps", s.fps)
        seed = _num(obj, "seed", s.seed, int)
        size = _size(obj.get("size", f"{s.size[0]}x{s.size[1]}" if s.size else None))
        StudioSettings(budget_seconds=budget, max_evals=max_evals, seconds=seconds, fps=fps)  # the same checks
        photo = next((d / p for p in ("photo.jpg", "photo.png") if (d / p).is_file()), None)
        if photo is None:
            raise InputError(f"scene {name} has no photo")
        args = ["animate", str(photo), "-o", str(d), "--resume", "--budget-seconds", f"{budget:g}",
                "--seconds", f"{seconds:g}", "--fps", f"{fps:g}", "--seed", str(seed)]
        if max_evals:
            args += ["--max-evals", str(max_evals)]
        if size:
            args += ["--size", size]
        job = studio.jobs.start(name, d, "animate", args, stage_names=STAGES)
        return JSONResponse({"job": job.view()})

    @guarded
    async def cancel(request: Request):
        name, _ = name_of(request)
        job = studio.jobs.cancel(name)
        if job is None:
            return err(409, "nothing is running on this scene")
        return JSONResponse({"job": job.view()})

    @guarded
    async def hints(request: Request):
        name, d = name_of(request)
        if not (d / "mask.png").is_file():
            raise InputError("the scene has no mask yet: run Animate (or wait for its segment stage) first")
        obj = await body_json(request)
        st = await run_sync(scene_status, d)
        w, h = st["width"], st["height"]
        args = ["segment", str(d)]
        for kind in ("water", "land"):
            pts = obj.get(kind) or []
            if not isinstance(pts, list) or len(pts) > 200:
                raise InputError(f"{kind}: expected a list of [x, y] points")
            for p in pts:
                x, y = int(round(float(p[0]))), int(round(float(p[1])))
                if not (0 <= x < w and 0 <= y < h):
                    raise InputError(f"{kind} point {x},{y} is outside the photo ({w}x{h})")
                args += [f"--{kind}", f"{x},{y}"]
        if len(args) == 2:
            raise InputError("no water or land point given")
        job = studio.jobs.start(name, d, "segment", args, stage_names=("segment",))
        job.feed("[1/1] segment: refining the mask around your clicks")
        return JSONResponse({"job": job.view()})

    @guarded
    async def scribble(request: Request):
        from ..io import atomic_write_bytes

        name, d = name_of(request)
        if not (d / "mask.png").is_file():
            raise InputError("the scene has no mask yet: run Animate first")
        if studio.jobs.running(name):
            raise Busy(f"the scene {name!r} is busy: wait for its job or cancel it")
        raw = await request.body()
        if len(raw) > studio.max_upload:
            raise InputError("the brush image is too large")
        if not raw.startswith(b"\x89PNG\r\n\x1a\n"):
            raise InputError("the brush image is not a PNG")
        atomic_write_bytes(d / SCRIBBLE_FILE, raw)
        job = studio.jobs.start(name, d, "segment", ["segment", str(d), "--scribble", str(d / SCRIBBLE_FILE)],
                                stage_names=("segment",))
        job.feed("[1/1] segment: refining the mask where you painted")
        return JSONResponse({"job": job.view()})

    @guarded
    async def export(request: Request):
        name, d = name_of(request)
        obj = await body_json(request)
        kind = obj.get("kind")
        if kind not in EXPORT_FILES:
            raise InputError(f"export: kind must be one of {', '.join(EXPORT_FILES)}")
        if studio.jobs.running(name):
            raise Busy(f"the scene {name!r} is busy: wait for its job or cancel it")
        balls: list = []
        params_args: list[str] = []
        if obj.get("params"):
            pfile, balls = await run_sync(write_export_params, d, obj["params"])
            params_args = ["--params", str(pfile)]
        elif kind == "params":
            raise InputError("no parameters to export: the live viewer has not loaded")
        out = d / EXPORT_FILES[kind]
        if kind == "params":
            return JSONResponse({"job": None, "file": out.name})
        ball_args = []
        for b in balls:
            ball_args += ["--ball", f"{float(b['u']):.6f},{float(b['v']):.6f},{float(b.get('radius', 0.5)):.4f},{b.get('color', '#e8312a')}"]
        if kind == "viewer":
            args = ["view", str(d), "-o", str(out), *params_args]
        else:
            args = ["render", str(d), "-o", str(out), *params_args, *ball_args]
            size = _size(obj.get("size"))
            if size:
                args += ["--size", size]
            if kind == "video":
                args += ["--seconds", f"{_num(obj, 'seconds', studio.settings.seconds):g}",
                         "--fps", f"{_num(obj, 'fps', studio.settings.fps):g}"]
            else:
                args += ["--time", f"{_num(obj, 'time', 0.0):g}"]
        job = studio.jobs.start(name, d, f"export {kind}", args, stage_names=("export",), output=out.name)
        job.feed(f"[1/1] export: writing {out.name}")
        return JSONResponse({"job": job.view()})

    async def lifespan(app):
        yield
        await studio.jobs.shutdown()

    from contextlib import asynccontextmanager

    routes = [
        Route("/", index),
        Route("/static/{fname}", static),
        Route("/api/info", info),
        Route("/api/scenes", scenes),
        Route("/api/upload", upload, methods=["POST"]),
        Route("/api/scenes/{name}", scene),
        Route("/api/scenes/{name}/file/{fname}", file),
        Route("/api/scenes/{name}/thumb.jpg", thumb),
        Route("/api/scenes/{name}/overlay.png", overlay),
        Route("/api/scenes/{name}/viewer.html", viewer),
        Route("/api/scenes/{name}/events", events),
        Route("/api/scenes/{name}/run", run, methods=["POST"]),
        Route("/api/scenes/{name}/cancel", cancel, methods=["POST"]),
        Route("/api/scenes/{name}/hints", hints, methods=["POST"]),
        Route("/api/scenes/{name}/scribble", scribble, methods=["POST"]),
        Route("/api/scenes/{name}/export", export, methods=["POST"]),
    ]
    app = Starlette(routes=routes, lifespan=asynccontextmanager(lifespan))
    return Guard(app, studio)


# --- launching -----------------------------------------------------------------------------------
def bind(port: int) -> socket.socket:
    """A listening socket on 127.0.0.1:port (0: a free port)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((HOST, port))
    except OSError as e:
        sock.close()
        raise InputError(f"cannot listen on {HOST}:{port}: {e.strerror or e}; try --port 0") from None
    sock.listen(128)
    sock.set_inheritable(False)
    return sock


def _resolve_target(target: str | None, settings: StudioSettings) -> tuple[Path, str | None]:
    """(the workspace, the scene to open first) from `stillwave studio [PHOTO|SCENE_DIR]`."""
    from ..scene import Scene
    from .workspace import SCENE_NAME

    if target is None:
        return Path(settings.workspace or ".").resolve(), None
    t = Path(target)
    if t.is_dir():
        if not Scene.is_scene(t):
            raise InputError(f"{t} is a folder but not a scene folder (no scene.json); give a photo or a scene")
        ws = Path(settings.workspace).resolve() if settings.workspace else t.resolve().parent
        if t.resolve().parent != ws or not SCENE_NAME.match(t.resolve().name):
            raise InputError(f"the scene {t} is not a folder directly inside the workspace {ws}")
        return ws, t.resolve().name
    if not t.is_file():
        raise InputError(f"photo or scene not found: {t}")
    ws = Path(settings.workspace or ".").resolve()
    src = str(t.resolve())
    for d in sorted(ws.iterdir()) if ws.is_dir() else ():  # the scene made from this photo before
        if d.is_dir() and Scene.is_scene(d) and SCENE_NAME.match(d.name):
            try:
                if Scene.open(d).meta.get("photo", {}).get("source") == src:
                    return ws, d.name
            except StillwaveError:
                continue
    name = create_from_upload(ws, t.read_bytes(), t.name)
    s = Scene.open(ws / name)
    s.meta["photo"]["source"] = src
    s.save()
    return ws, name


def serve(target: str | None, settings: StudioSettings) -> int:
    """`stillwave studio`: serve until Ctrl-C (or SIGTERM)."""
    import uvicorn

    ws, first = _resolve_target(target, settings)
    ws.mkdir(parents=True, exist_ok=True)
    sock = bind(int(settings.port))
    studio = Studio(workspace=ws, token=secrets.token_urlsafe(24), port=sock.getsockname()[1], settings=settings,
                    open_scene=first)
    app = create_app(studio)
    config = uvicorn.Config(app, log_level="warning", lifespan="on", timeout_graceful_shutdown=3,
                            access_log=False, server_header=False)
    server = uvicorn.Server(config)
    print(f"stillwave studio: workspace {ws}", file=sys.stderr, flush=True)
    print(f"stillwave studio: open {studio.url}", flush=True)
    print("stillwave studio: Ctrl-C stops (running jobs are interrupted; Animate continues them later)",
          file=sys.stderr, flush=True)
    if settings.browser:
        import webbrowser

        threading.Timer(0.5, lambda: webbrowser.open(studio.url)).start()
    try:
        server.run(sockets=[sock])
    except KeyboardInterrupt:
        pass
    finally:
        sock.close()
    return 0
