"""A SIGTERM to any command unwinds like Ctrl-C: no temporary file, no half-written output."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

from PIL import Image

from stillwave.scene import create_scene


def test_sigterm_during_a_render_leaves_nothing_behind(tmp_path, make_synthetic_scene):
    ph, m, rf = make_synthetic_scene(160, 96, shore=0.5)
    for name, a in (("p.png", ph), ("m.png", m), ("r.png", rf)):
        Image.fromarray(a).save(tmp_path / name)
    d = tmp_path / "scene"
    create_scene(tmp_path / "p.png", d, mask_path=tmp_path / "m.png", reflection_path=tmp_path / "r.png")
    args = ["--fps", "30", "--grid", "64", "--size", "160x96", "--quiet", "--set", "height=3", "--set", "angle=80"]
    # a short render first compiles the kernels into numba's cache: a signal that comes while numba
    # compiles can be swallowed inside the compiler (an llvmlite __del__ "Exception ignored"), and in
    # a fresh clone the long render below would still be compiling when the signal comes
    subprocess.run([sys.executable, "-m", "stillwave", "render", str(d), "-o", str(tmp_path / "warm.mp4"),
                    "--seconds", "0.2", *args], check=True, capture_output=True, timeout=600)
    before = sorted(p.name for p in d.iterdir())
    # a loop long enough to be still running when the signal comes
    proc = subprocess.Popen([sys.executable, "-m", "stillwave", "render", str(d), "-o", str(d / "loop.mp4"),
                             "--seconds", "600", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300
        while not list(d.glob(".loop.*")) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
        assert list(d.glob(".loop.*")), "the render never started writing its temporary file"
        time.sleep(1.0)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err, err
    assert sorted(p.name for p in d.iterdir()) == before  # neither loop.mp4 nor a .loop.*.tmp.mp4
