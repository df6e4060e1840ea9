"""Benchmark of the real-time viewer in headless Debian chromium (WebGL2 on SwiftShader, i.e. the CPU).

    nice -n 10 python -m bench.viewer [--grid 512] [--frames 5] [--frames-4k 3]

Renders a synthetic 16:9 scene (sky, shore, trees, a building, water) at 1280x720 and 3840x2160,
with the reflection from the precomputed collisions (supplemental "Rendering optimizations")
and from the full per-pixel march, and at two march lengths to show that the precomputed frame's
cost does not depend on the march length. The last line printed is one JSON object.
Times are wall-clock per frame with the GPU synchronised after each stage (readPixels of one
pixel), the median over interleaved rounds (at least 3; the cores are shared) with its spread
in "spread_ms_per_frame"; a first frame per case (compiling the shaders) is not timed.
"ms_per_frame_*" include the FFT ocean, "ms_shading_*" only the frame pass; "ms_precompute_*" is
the one-off collision precompute that a view change costs.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from bench._common import MIN_RUNS, emit, machine, spread
from stillwave.viewer.build import ViewerSettings, build_viewer_html
from stillwave.viewer.testing import BROWSER_ARGS, CHROMIUM, TEST_PARAMS, synthetic_scene


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--grid", type=int, default=512, help="FFT grid (default 512, the renderer's default)")
    ap.add_argument("--frames", type=int, default=5, help=f"timed frames per 720p case (default 5, at least {MIN_RUNS})")
    ap.add_argument("--frames-4k", type=int, default=MIN_RUNS, help=f"timed frames at 3840x2160 (default and at least {MIN_RUNS})")
    ap.add_argument("--steps", type=int, nargs=2, default=(32, 128), help="the two march lengths (default 32 128)")
    args = ap.parse_args()
    args.frames, args.frames_4k = max(args.frames, MIN_RUNS), max(args.frames_4k, MIN_RUNS)
    from playwright.sync_api import sync_playwright

    photo, mask, refl = synthetic_scene(1280, 720)
    html = build_viewer_html(photo, mask, refl, TEST_PARAMS, ViewerSettings(grid=args.grid))
    tmp = Path(tempfile.mkdtemp(prefix="stillwave-bench-"))
    page_path = tmp / "viewer.html"
    page_path.write_text(html)
    url = page_path.as_uri()
    results: dict[str, object] = {"grid": args.grid, "renderer": None, "cpu_count": os.cpu_count(), "machine": machine()}
    t_start = time.time()
    cases = [  # (name, w, h, mode, steps, geometry)
        ("720p_precomputed", 1280, 720, "precomputed", args.steps[0], "pixel"),
        ("720p_full_march", 1280, 720, "full", args.steps[0], "pixel"),
        (f"720p_precomputed_steps{args.steps[1]}", 1280, 720, "precomputed", args.steps[1], "pixel"),
        (f"720p_full_march_steps{args.steps[1]}", 1280, 720, "full", args.steps[1], "pixel"),
        ("720p_precomputed_projected_grid", 1280, 720, "precomputed", args.steps[0], "grid"),
        ("2160p_precomputed", 3840, 2160, "precomputed", args.steps[0], "pixel"),
    ]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=BROWSER_ARGS)
        errors: list[str] = []
        pages = {}
        for name, w, h, mode, steps, geom in cases:
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(f"{url}?w={w}&h={h}&paused=1&mode={mode}&steps={steps}&geometry={geom}")
            page.evaluate("SW.ready")
            page.evaluate(f"SW.timeFrames(1, '{mode}')")  # compiles the shaders
            pre_ms = page.evaluate("SW.measurePrecompute()") if mode == "precomputed" else 0.0
            pages[name] = (page, mode, pre_ms)
        if results["renderer"] is None:
            results["renderer"] = pages[cases[0][0]][0].evaluate("""() => { const gl = document.createElement('canvas').getContext('webgl2');
                const e = gl.getExtension('WEBGL_debug_renderer_info'); return e ? gl.getParameter(e.UNMASKED_RENDERER_WEBGL) : 'unknown'; }""")
        # interleaved rounds, one frame per case per round; the median resists the other
        # processes that share these cores
        samples: dict[str, list[dict]] = {c[0]: [] for c in cases}
        for rnd in range(max(args.frames, args.frames_4k)):
            for name, w, h, mode, steps, geom in cases:
                if rnd >= (args.frames_4k if h > 1000 else args.frames):
                    continue
                page = pages[name][0]
                samples[name].append(page.evaluate(f"SW.timeFrames(1, '{mode}', false)"))
        browser.close()
    med, spreads = {}, {}
    for name, *_ in cases:
        r = {k: spread([s[k] for s in samples[name]])["median"] for k in ("ms_per_frame", "ms_ocean", "ms_shading")}
        spreads[name] = spread([s["ms_per_frame"] for s in samples[name]])
        r["ms_precompute"] = pages[name][2]
        med[name] = r
        print(f"{name:40s} {r['ms_per_frame']:8.1f} ms/frame (ocean {r['ms_ocean']:.1f}, shading {r['ms_shading']:.1f}, "
              f"precompute once {r['ms_precompute']:.1f}; median of {len(samples[name])})", flush=True)
    pre, full, pre4k = med["720p_precomputed"], med["720p_full_march"], med["2160p_precomputed"]
    pre_long, full_long = med[cases[2][0]], med[cases[3][0]]
    grid_case = med["720p_precomputed_projected_grid"]
    if errors:
        print("page errors:", errors, file=sys.stderr)
        return 1
    results.update({
        "ms_per_frame_720p_precomputed": round(pre["ms_per_frame"], 2),
        "ms_per_frame_720p_full_march": round(full["ms_per_frame"], 2),
        "ms_per_frame_2160p_precomputed": round(pre4k["ms_per_frame"], 2),
        "speedup_full_over_precomputed": round(full["ms_per_frame"] / pre["ms_per_frame"], 2),
        "ms_shading_720p_precomputed": round(pre["ms_shading"], 2),
        "ms_shading_720p_full_march": round(full["ms_shading"], 2),
        "speedup_shading_only": round(full["ms_shading"] / pre["ms_shading"], 2),
        "ms_ocean_fft": round(pre["ms_ocean"], 2),
        "ms_precompute_720p": round(pre["ms_precompute"], 2),
        "ms_precompute_2160p": round(pre4k["ms_precompute"], 2),
        f"ms_shading_720p_precomputed_steps{args.steps[1]}": round(pre_long["ms_shading"], 2),
        f"ms_shading_720p_full_march_steps{args.steps[1]}": round(full_long["ms_shading"], 2),
        f"speedup_shading_only_steps{args.steps[1]}": round(full_long["ms_shading"] / pre_long["ms_shading"], 2),
        f"speedup_steps{args.steps[1]}": round(full_long["ms_per_frame"] / pre_long["ms_per_frame"], 2),
        "ms_shading_720p_precomputed_projected_grid": round(grid_case["ms_shading"], 2),
        "spread_ms_per_frame": spreads,
        "march_steps": list(args.steps),
        "seconds": round(time.time() - t_start, 1),
    })
    emit(results, "viewer")
    return 0


if __name__ == "__main__":
    sys.exit(main())
