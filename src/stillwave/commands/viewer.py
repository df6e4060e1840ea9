"""`stillwave view DIR -o viewer.html` and `stillwave view DIR --serve`."""

from __future__ import annotations

import argparse
import http.server
import sys
import threading

from ..errors import InputError
from ..options import add_options, from_args
from ..viewer.build import ViewerSettings, build_viewer, build_viewer_from_scene

#: {subcommand: (the settings classes whose fields are its options, its other arguments)};
#: the other arguments say which scene, where the page goes, with which parameters.
OPTIONS = {"view": ((ViewerSettings,), ("scene", "output", "serve", "port", "params", "set"))}

#: --serve binds this address only: the page is never exposed beyond this machine.
SERVE_HOST = "127.0.0.1"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "view",
        help="write the real-time WebGL2 viewer (one self-contained HTML file) or serve it locally",
        description=(
            "Write one self-contained HTML page (WebGL2, no network access, opens from file://) that "
            "animates the scene's water in real time with the offline renderer's shading, with a slider "
            "for every parameter, JSON export, screenshots, beach balls and the time-lapse of several "
            "parameter sets. With --serve, serve it on 127.0.0.1 instead (nothing else is opened)."
        ),
    )
    p.add_argument("scene", metavar="DIR", help="scene folder with photo, mask, reflection texture (and parameters)")
    p.add_argument("-o", "--output", metavar="HTML", help="output file (default: DIR/viewer.html)")
    p.add_argument("--serve", action="store_true", help="serve the page on 127.0.0.1 instead of writing it (Ctrl-C stops)")
    p.add_argument("--port", type=int, default=8000, help="port for --serve (default 8000; 0 picks a free one)")
    add_options(p, ViewerSettings)
    p.add_argument("--params", metavar="P.json",
                   help="parameter set(s) to start from (our format or the authors' demo format) instead of the scene's")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="edit one parameter of every set, e.g. --set windspeed=12 (repeatable)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    settings = from_args(ViewerSettings, args)
    params = None
    if args.params or args.set:
        from ..params import Params, load_params_file, parse_set_args
        from ..scene import Scene

        base = load_params_file(args.params) if args.params else Scene.open(args.scene).params()
        params = [parse_set_args(args.set, p) for p in (base or [Params()])]
    if args.serve:
        html = build_viewer_from_scene(args.scene, settings, params=params, quiet=False)
        if args.output:
            raise InputError("--serve and -o are exclusive: --serve writes nothing")
        return serve(html.encode("utf-8"), args.port)
    out = build_viewer(args.scene, args.output, settings, params=params, quiet=False)
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB); open it in a browser with WebGL2")
    return 0


def make_server(body: bytes, port: int) -> http.server.ThreadingHTTPServer:
    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802
            if self.path.split("?")[0] not in ("/", "/viewer.html"):
                self.send_error(404)
                return
            self.send_response(200)
            self.send_header("Content-Type", "text/html; charset=utf-8")
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, fmt: str, *a: object) -> None:
            pass

    try:
        return http.server.ThreadingHTTPServer((SERVE_HOST, port), Handler)
    except OSError as e:
        raise InputError(f"cannot serve on {SERVE_HOST}:{port}: {e.strerror or e}; try --port 0") from None


def serve(body: bytes, port: int) -> int:
    srv = make_server(body, port)
    host, port = srv.server_address[:2]
    print(f"serving the viewer at http://{host}:{port}/ (Ctrl-C stops)", flush=True)
    t = threading.Thread(target=srv.serve_forever, daemon=True)
    t.start()
    try:
        t.join()
    except KeyboardInterrupt:
        print("stopped", file=sys.stderr)
    finally:
        srv.shutdown()
        srv.server_close()
    return 0
