"""``multisph view``: the viewer's data over HTTP, and its page driven in headless Chromium
through the DevTools protocol (a pipe: no extra Python package)."""

from __future__ import annotations

import json
import os
import queue
import shutil
import subprocess
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from multisph import cli
from multisph.post.viewer import serve_in_background


def get(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=30) as response:
        return json.loads(response.read())


def test_the_viewer_serves_a_run_and_decimates_a_large_frame(run_2d: Path) -> None:
    server, address = serve_in_background(run_2d, max_points=10)
    try:
        assert address.startswith("http://127.0.0.1:")
        summary = get(address + "api/run")
        assert summary["dim"] == 2 and summary["materials"] == ["water", "oil"]
        assert len(summary["frames"]) >= 2 and "speed" in summary["fields"]
        frame = get(address + "api/frame?i=1&field=speed")
        assert frame["count"] == 31 and frame["stride"] == 4 and frame["shown"] == 8
        assert len(frame["positions"]) == 2 * frame["shown"] == 2 * len(frame["values"])
        with urllib.request.urlopen(address, timeout=30) as page:
            html = page.read().decode()
        assert "three.min.js" in html and "viewer.js" in html
        bad = urllib.request.Request(address + "api/frame?i=0&field=nonsense")
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(bad, timeout=30)
        assert "no point field 'nonsense'" in err.value.read().decode()
    finally:
        server.shutdown()


def test_view_refuses_a_folder_that_is_no_run(tmp_path: Path, capsys) -> None:
    code = cli.main(["view", str(tmp_path), "--no-browser"])
    err = capsys.readouterr().err
    assert code != 0 and err.startswith("multisph: error: ") and str(tmp_path) in err


class DevTools:
    """Chromium headless with --remote-debugging-pipe: commands on fd 3, answers on fd 4,
    each a JSON message ended by a NUL byte."""

    def __init__(self, profile: str) -> None:
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()

        def plumb() -> None:  # in the child: its fds 3 and 4
            read, write = os.dup(to_browser_r), os.dup(from_browser_w)
            os.dup2(read, 3)
            os.dup2(write, 4)

        self.proc = subprocess.Popen(
            ["chromium", "--headless", "--no-sandbox", "--remote-debugging-pipe",
             "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
             "--disable-background-networking", "--disable-component-update", "--no-first-run",
             "--disable-sync", f"--user-data-dir={profile}", "--window-size=1000,700"],
            close_fds=False, preexec_fn=plumb,  # plumb runs before the fds would be closed
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(to_browser_r)
        os.close(from_browser_w)
        self.messages: queue.Queue = queue.Queue()
        self.events: list[dict] = []
        self._id = 0
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        buffer = b""
        while True:
            chunk = os.read(self._from_browser, 65536)
            if not chunk:
                return
            buffer += chunk
            while b"\0" in buffer:
                raw, buffer = buffer.split(b"\0", 1)
                self.messages.put(json.loads(raw))

    def call(self, method: str, params: dict | None = None, session: str | None = None):
        self._id += 1
        message = {"id": self._id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            reply = self.messages.get(timeout=60)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(reply["error"])
                return reply["result"]
            self.events.append(reply)
        raise TimeoutError(method)

    def close(self) -> None:
        self.proc.kill()
        self.proc.wait(timeout=30)


def open_page(tools: DevTools, url: str) -> str:
    """A new tab attached to (its session id), with the runtime's events on, at ``url``."""
    target = tools.call("Target.createTarget", {"url": "about:blank"})["targetId"]
    session = tools.call("Target.attachToTarget", {"targetId": target, "flatten": True})[
        "sessionId"]
    tools.call("Runtime.enable", session=session)
    tools.call("Page.navigate", {"url": url}, session)
    return session


def evaluate(tools: DevTools, session: str, expression: str):
    result = tools.call("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                             "awaitPromise": True}, session)
    return result["result"].get("value")


def wait_for(tools: DevTools, session: str, expression: str, seconds: float = 60.0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        value = evaluate(tools, session, expression)
        if value:
            return value
        time.sleep(0.2)
    raise TimeoutError(expression)


DRAWN = """(function () {
  var c = document.querySelector('#view canvas'), t = document.createElement('canvas');
  t.width = c.width; t.height = c.height;
  var x = t.getContext('2d'); x.drawImage(c, 0, 0);
  var d = x.getImageData(0, 0, t.width, t.height).data, n = 0;
  for (var i = 0; i < d.length; i += 4) if (d[i] < 200 || d[i + 1] < 200 || d[i + 2] < 200) n++;
  return n;
})()"""


@pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian's chromium is not installed")
def test_the_viewer_page_draws_plays_and_recolours_in_a_real_browser(run_2d: Path) -> None:
    """The page loads, draws a non-empty WebGL frame, the slider changes the frame, the field
    menu changes the colours, and no error reaches the console."""
    server, address = serve_in_background(run_2d)
    with tempfile.TemporaryDirectory() as profile:
        tools = DevTools(profile)
        try:
            session = open_page(tools, address)
            wait_for(tools, session, "window.viewerState && window.viewerState.loaded")
            state = evaluate(tools, session, "window.viewerState")
            assert state["frames"] >= 3 and state["shown"] == 31 and state["draws"] > 0
            assert wait_for(tools, session, DRAWN + " > 500")
            evaluate(tools, session, "var s = document.getElementById('frame'); s.value = 2;"
                                     "s.dispatchEvent(new Event('input')); true")
            wait_for(tools, session, "window.viewerState.frame === 2")
            before = evaluate(tools, session, "window.viewerState.colorSum")
            evaluate(tools, session, "var f = document.getElementById('field');"
                                     "f.value = 'pressure'; f.dispatchEvent(new Event('change'));"
                                     "true")
            wait_for(tools, session, "window.viewerState.field === 'pressure' && "
                                     f"window.viewerState.colorSum !== {before}")
            assert evaluate(tools, session, "window.viewerState.errors.length") == 0
            bad = [e for e in tools.events
                   if e.get("method") == "Runtime.exceptionThrown"
                   or (e.get("method") == "Runtime.consoleAPICalled"
                       and e["params"].get("type") == "error")]
            assert not bad, bad
        finally:
            tools.close()
            server.shutdown()


def test_the_viewer_serves_the_exported_liquid_surfaces(run_3d: Path, tmp_path: Path) -> None:
    """After ``export --format surface`` (into RUN_DIR/export) the viewer offers the frame's
    surfaces, one mesh per material, as the files hold them."""
    import shutil as _shutil

    import trimesh

    from multisph.post.export import export_run
    from multisph.post.viewer import surface_data

    run = tmp_path / "run"
    _shutil.copytree(run_3d, run)
    result = export_run(run, "surface", every=1000)
    server, address = serve_in_background(run)
    try:
        assert get(address + "api/run")["surfaces"] is True
        data = get(address + "api/surface?i=0")
        assert data["meshes"] and data == surface_data(run, 0)
        mesh = trimesh.load(result.files[0], force="mesh", process=False)
        first = data["meshes"][0]
        assert len(first["faces"]) == 3 * len(mesh.faces) and first["material"] in result.files[
            0].name
    finally:
        server.shutdown()


@pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian's chromium is not installed")
def test_the_report_embeds_the_viewer_with_its_frames(run_2d: Path, tmp_path: Path) -> None:
    """``report --viewer``: the page carries the viewer and some frames inside it (no server,
    no network): it draws, and its slider moves to another frame."""
    out = tmp_path / "report.html"
    assert cli.main(["report", str(run_2d), "--out", str(out), "--viewer"]) == 0
    page = out.read_text(encoding="utf-8")
    assert '<iframe title="viewer"' in page and "MULTISPH_STATIC" in page
    assert "http://127.0.0.1" not in page and 'src="three.min.js"' not in page
    inner = "document.querySelector('iframe').contentWindow"
    with tempfile.TemporaryDirectory() as profile:
        tools = DevTools(profile)
        try:
            session = open_page(tools, out.resolve().as_uri())
            wait_for(tools, session, f"{inner}.viewerState && {inner}.viewerState.loaded")
            assert evaluate(tools, session, f"{inner}.viewerState.shown") == 31
            evaluate(tools, session, f"var s = {inner}.document.getElementById('frame');"
                                     "s.value = 1; s.dispatchEvent(new Event('input')); true")
            wait_for(tools, session, f"{inner}.viewerState.frame === 1")
            assert evaluate(tools, session, f"{inner}.viewerState.errors.length") == 0
        finally:
            tools.close()


def test_the_viewer_sends_the_moving_bodies_apart_from_the_walls(tmp_path: Path) -> None:
    from multisph import Scene
    from multisph.post.viewer import frame_data
    from multisph.runner import run_scene

    scene = Scene.from_dict({
        "name": "box", "simulation": {"dimension": 2, "particle_radius": 0.01,
                                      "end_time": 0.02},
        "output": {"fps": 100.0},
        "materials": [{"name": "water", "density": 1000.0}],
        "fluid_blocks": [{"material": "water", "min": [0, 0], "max": [0.3, 0.1]}],
        "boundaries": [{"type": "box", "min": [0, 0], "max": [0.3, 0.3]},
                       {"type": "box_obstacle", "min": [0.1, 0.12], "max": [0.2, 0.18],
                        "motion": "dynamic", "density": 500.0}]})
    run_scene(scene, tmp_path / "run", progress=False)
    data = frame_data(tmp_path / "run", 1, "speed")
    bodies = np.asarray(data["bodies"]).reshape(-1, 2)
    walls = np.asarray(data["boundary"]).reshape(-1, 2)
    assert len(bodies) > 10 and len(walls) > 50
    assert np.all((bodies[:, 0] > 0.09) & (bodies[:, 0] < 0.21))
