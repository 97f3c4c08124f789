"""The rerun web viewer, checked in a real headless Chromium: ``rerun --serve-web`` on an episode
log, the viewer page loads, streams the recording from the gRPC server and draws its camera frame."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cerlp_vln.app.records import EpisodeSummary, TickRecord
from cerlp_vln.app.recorder import EpisodeRecorder
from cerlp_vln.embodiment import load_embodiment
from tests.conftest import offline

MAGENTA = np.array([230, 0, 126], np.uint8)   # the front camera's frame: a colour the viewer's UI never uses


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_port(port: int, proc: subprocess.Popen, timeout_s: float = 60.0) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if proc.poll() is not None:
            raise AssertionError(f"rerun exited with {proc.returncode} before serving")
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise AssertionError(f"nothing listens on port {port} after {timeout_s} s")


def magenta_log(path: Path) -> Path:
    emb = load_embodiment("dmr1")
    rec = EpisodeRecorder(path, emb, {"robot": "dmr1"}, "find a chair", picture=False)
    w, h = emb.cameras[0].intrinsics.width, emb.cameras[0].intrinsics.height
    frame = np.broadcast_to(MAGENTA, (h, w, 3)).copy()
    for i in range(30):
        decide = i % 10 == 0
        rec.log_tick(TickRecord(i, 0.1 * i, np.array([0.05 * i, 0.0, 0.0]), (0.5, 0.0),
                                region_scores=np.array([0.1, 0.5, 0.2]) if decide else None,
                                decision=f"decision {i}" if decide else None, images={"front": frame}))
    rec.finish(EpisodeSummary("timeout", 30, 2.9, 1.45, "oracle", str(path)))
    return path


@pytest.mark.slow
def test_web_viewer_loads_and_draws_the_recording(tmp_path, webgl_browser):
    log = magenta_log(tmp_path / "ep.rrd")
    rerun = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
    assert rerun, "the rerun CLI of rerun-sdk is not on PATH"
    web, grpc = free_port(), free_port()
    proc = subprocess.Popen([rerun, "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web),
                             "--port", str(grpc), "--renderer", "webgl", str(log)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        wait_for_port(web, proc)
        wait_for_port(grpc, proc)
        page = webgl_browser.new_page(viewport={"width": 1280, "height": 800})
        offline(page)
        responses, console = [], []
        page.on("response", lambda r: responses.append((r.url, r.status)))
        page.on("console", lambda m: console.append(m.text))
        page.goto(f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy&renderer=webgl")
        # The viewer is a wasm app drawing on a canvas: it has loaded when its wasm came back ...
        page.wait_for_function("() => document.querySelector('canvas') !== null", timeout=60_000)
        webgl = page.evaluate("() => !!document.createElement('canvas').getContext('webgl2')")
        # ... and it receives the recording when it streams from the gRPC server's message proxy.
        # A software rasteriser on a loaded CPU draws slowly: give the stream time before judging.
        page.wait_for_timeout(8000)
        deadline = time.monotonic() + 90
        shot = None
        while time.monotonic() < deadline:
            img = page.screenshot(timeout=90_000)
            import cv2
            shot = cv2.imdecode(np.frombuffer(img, np.uint8), cv2.IMREAD_COLOR)[..., ::-1]
            if not webgl or (np.linalg.norm(shot.astype(float) - MAGENTA, axis=-1) < 40).sum() > 5000:
                break
            page.wait_for_timeout(3000)
        (tmp_path / "viewer.png").write_bytes(img)
        assert any(u.endswith("re_viewer_bg.wasm") and s == 200 for u, s in responses), responses
        stream = [(u, s) for u, s in responses if f"127.0.0.1:{grpc}" in u and "ReadMessages" in u]
        assert stream and all(s == 200 for _, s in stream), f"no recording stream from the gRPC server: {responses}"
        if not webgl:
            pytest.skip("headless Chromium has no WebGL here: checked the page and the recording's stream, "
                        "not what the viewer draws")
        magenta = (np.linalg.norm(shot.astype(float) - MAGENTA, axis=-1) < 40).sum()
        assert magenta > 5000, f"the viewer did not draw the recording's frame ({magenta} pixels; see {tmp_path})"
        assert any("Wasm loaded" in c for c in console)
    finally:
        # `rerun` is a Python launcher that execs or spawns the viewer binary: stop the whole process
        # group, or the binary keeps serving (and spinning a core) after the test.
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
