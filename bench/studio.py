"""Benchmark: how fast `stillwave studio` answers while a fit runs (target: < 200 ms).

    python -m bench.studio [--budget 30] [--rounds 3] [--requests 20]

Starts a real studio (a `stillwave studio` subprocess, uvicorn on 127.0.0.1) on a temporary
workspace, opens the bundled example through the upload route, and times requests of the
kinds the page makes (the scene's state with its fit curve, the scene list, a file, the
thumbnail) first with the machine idle (after a warm-up), then while the page's run is in its
fit stage (the fit is a subprocess on the same cores, at a lower priority). Each round is
``--requests`` requests 0.1 s apart, on a new connection each (as a browser tab's fetches
often are); a round's figure is its median and its worst; the figures are the median over
``--rounds`` rounds (at least 3) with their spread. The last line printed is one JSON object
(also in bench/results/studio.json).
"""

from __future__ import annotations

import argparse
import http.client
import json
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench._common import MIN_RUNS, emit, machine, spread

PATHS = ("/api/scenes/{name}", "/api/scenes", "/api/scenes/{name}/file/scene.json", "/api/scenes/{name}/thumb.jpg")


def request(port: int, token: str, method: str, path: str, body: bytes | None = None) -> tuple[int, bytes, float]:
    t = time.perf_counter()
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    c.request(method, path, body=body, headers={"X-Studio-Token": token, "Host": f"127.0.0.1:{port}"})
    r = c.getresponse()
    data = r.read()
    c.close()
    return r.status, data, time.perf_counter() - t


def one_round(port: int, token: str, name: str, n: int, check=None) -> list[float]:
    out = []
    for i in range(n):
        path = PATHS[i % len(PATHS)].format(name=name)
        status, _, dt = request(port, token, "GET", path)
        assert status == 200, (path, status)
        out.append(dt * 1000)
        if check is not None and not check():
            break
        time.sleep(0.1)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget", type=float, default=30.0, help="the fit's budget in seconds (default 30)")
    ap.add_argument("--rounds", type=int, default=MIN_RUNS, help=f"rounds per condition (default and at least {MIN_RUNS})")
    ap.add_argument("--requests", type=int, default=20, help="requests per round (default 20)")
    args = ap.parse_args()
    args.rounds = max(args.rounds, MIN_RUNS)
    from stillwave.animation import example_photo

    info = machine()
    ws = Path(tempfile.mkdtemp(prefix="stillwave-bench-studio-"))
    proc = subprocess.Popen([sys.executable, "-m", "stillwave", "studio", "--workspace", str(ws), "--no-browser",
                             "--budget-seconds", f"{args.budget:g}", "--size", "160x100", "--seconds", "1", "--fps", "4"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        m = re.search(r"127\.0\.0\.1:(\d+)/\?token=([\w-]+)", proc.stdout.readline())
        assert m, "the studio did not start"
        port, token = int(m.group(1)), m.group(2)
        status, data, _ = request(port, token, "POST", "/api/upload?filename=lake.jpg", example_photo().read_bytes())
        assert status == 200, data
        name = json.loads(data)["name"]
        one_round(port, token, name, 8)  # warm-up: imports, caches, the thumbnail
        idle = [one_round(port, token, name, args.requests) for _ in range(args.rounds)]

        status, data, _ = request(port, token, "POST", f"/api/scenes/{name}/run", b"{}")
        assert status == 200, data

        def stage() -> tuple[str, str]:
            snap = json.loads(request(port, token, "GET", f"/api/scenes/{name}")[1])
            job = snap["job"]
            return job["state"], job["stages"]["fit"]["state"]

        t0 = time.time()
        while stage() != ("running", "running"):
            if time.time() - t0 > 300 or stage()[0] != "running":
                raise RuntimeError(f"the run did not reach its fit: {stage()}")
            time.sleep(0.3)
        time.sleep(2.0)  # past the fit's set-up, into its search
        fitting = []
        for _ in range(args.rounds):
            r = one_round(port, token, name, args.requests, check=lambda: stage() == ("running", "running"))
            fitting.append(r)
        still_fitting = stage() == ("running", "running")
        request(port, token, "POST", f"/api/scenes/{name}/cancel", b"")
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()

    def figures(rounds):
        meds = [statistics.median(r) for r in rounds]
        worst = [max(r) for r in rounds]
        allv = sorted(v for r in rounds for v in r)
        return {"median_ms": spread(meds), "worst_ms": spread(worst), "p95_ms": allv[int(0.95 * (len(allv) - 1))],
                "requests": len(allv)}

    res = {"bench": "studio", "idle": figures(idle), "during_fit": figures(fitting),
           "fit_still_running_at_the_end": still_fitting, "budget_s": args.budget,
           "paths": list(PATHS), "target_ms": 200, "machine": info}
    res["during_fit_median_ms"] = res["during_fit"]["median_ms"]["median"]
    res["during_fit_p95_ms"] = res["during_fit"]["p95_ms"]
    res["meets_target"] = res["during_fit"]["p95_ms"] < 200
    print(f"idle: median {res['idle']['median_ms']['median']:.1f} ms; during the fit: median "
          f"{res['during_fit_median_ms']:.1f} ms, p95 {res['during_fit_p95_ms']:.1f} ms, worst "
          f"{res['during_fit']['worst_ms']['max']:.1f} ms (target < 200 ms)", file=sys.stderr)
    emit(res, "studio")
    return 0


if __name__ == "__main__":
    sys.exit(main())
