"""End to end: ``python -m rhex_mj.view --web`` in headless Chromium, reloading on an XML edit;
the fallback to the web viewer without a display; the desktop viewer on Xvfb where there is one.

Starts the viewer on a free loopback port with a copy of ``assets/`` (never the committed
files), opens it in Debian's ``chromium`` through the DevTools protocol, screenshots it, makes
the robot's shell red in the copied ``rhex.xml`` and checks that the viewer reports the reload,
the page is told to reload and fetches the new model, and the new screenshot is red where the robot is. A broken edit is
reported with its line and does not reload the page; keys typed into the page reach the
simulation (thrust override, pause). The 3D robot (``--model 3d``, issue 11) gets the same in
both viewers: the page reloads it on an edit and takes every key; keys typed into the desktop
viewer's window on Xvfb (xdotool) reach it. Everything has a timeout; the server, the browser
and the display are killed in ``finally``.
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from rhex_mj.paths import ASSETS_DIR, MISSIONS_DIR

CHROMIUM = shutil.which("chromium")
CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    # WebGL without a GPU is SwiftShader, which Chromium only enables when asked.
    "--enable-unsafe-swiftshader", "--window-size=1000,700", "--remote-debugging-port=0",
]
SHELL = 'name="shell" rgba="0.75 0.78 0.82 1"'
RED_SHELL = 'name="shell" rgba="1 0 0 1"'
LOADED = "Model loaded and scene initialized successfully"
RELOADING = "Model changed on the Python side"  # the page's own line when it refetches the model

needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed "
                                    "(Debian: apt-get install -y chromium; .ci/run installs it)")


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def fetch(url: str, timeout: float = 20) -> tuple[bytes, dict]:
    """GET, retrying while the server thread starts listening (it binds before it listens)."""
    end = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(url, timeout=10) as r:
                assert r.status == 200
                return r.read(), dict(r.headers)
        except OSError:
            if time.monotonic() > end:
                raise
            time.sleep(0.2)


class Output:
    """The viewer's stdout, collected on a thread so that waiting on it can time out."""

    def __init__(self, proc: subprocess.Popen):
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(proc,), daemon=True)
        self._thread.start()

    def _read(self, proc) -> None:
        for line in proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def wait_for(self, *needles: str, timeout: float, start: int = 0) -> str:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for line in self.lines[start:]:
                if all(n in line for n in needles):
                    return line
            time.sleep(0.05)
        raise AssertionError(f"no line with {needles} within {timeout} s; got:\n"
                             + "\n".join(self.lines[-30:]))


class Browser:
    """Headless Chromium driven over the DevTools protocol (websockets, a Studio dependency)."""

    def __init__(self, profile: Path):
        self.proc = subprocess.Popen([CHROMIUM, *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
                                      "about:blank"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        port_file = profile / "DevToolsActivePort"
        end = time.monotonic() + 30
        while not (port_file.is_file() and port_file.read_text().count("\n") >= 1):
            if time.monotonic() > end or self.proc.poll() is not None:
                raise AssertionError("chromium did not open its DevTools port")
            time.sleep(0.1)
        port = port_file.read_text().split()[0]
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json", timeout=10) as r:
            page = next(t for t in json.load(r) if t["type"] == "page")
        from websockets.sync.client import connect

        self._stack = contextlib.ExitStack()
        self.ws = self._stack.enter_context(
            connect(page["webSocketDebuggerUrl"], max_size=None, open_timeout=10))
        self.events: list[dict] = []
        self._id = 0
        self.call("Page.enable")
        self.call("Runtime.enable")

    def call(self, method: str, timeout: float = 30, **params) -> dict:
        self._id += 1
        self.ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        end = time.monotonic() + timeout
        while True:
            message = json.loads(self.ws.recv(timeout=max(0.01, end - time.monotonic())))
            if message.get("id") == self._id:
                if "error" in message:
                    raise AssertionError(f"{method}: {message['error']}")
                return message["result"]
            self.events.append(message)

    def pump(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                self.events.append(json.loads(self.ws.recv(timeout=min(0.2, end - time.monotonic()))))
            except TimeoutError:
                pass

    def console(self, start: int = 0) -> list[str]:
        out = []
        for e in self.events[start:]:
            if e.get("method") == "Runtime.consoleAPICalled":
                out.append(" ".join(str(a.get("value", "")) for a in e["params"]["args"]))
            elif e.get("method") == "Runtime.exceptionThrown":
                details = e["params"]["exceptionDetails"]
                what = details.get("exception", {}).get("description") or details.get("text", "")
                out.append("EXCEPTION " + " ".join(str(what).split())[:200])
        return out

    def wait_console(self, needle: str, timeout: float, start: int = 0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if any(needle in line for line in self.console(start)):
                return True
            self.pump(0.2)
        return False

    def key(self, key: str, code: str, keycode: int) -> None:
        """Press and release one key, as a user typing into the page."""
        for kind in ("keyDown", "keyUp"):
            params = dict(type=kind, key=key, code=code, windowsVirtualKeyCode=keycode,
                          nativeVirtualKeyCode=keycode)
            if kind == "keyDown" and len(key) == 1:  # a printable key types its character
                params["text"] = key
            self.call("Input.dispatchKeyEvent", **params)
            self.pump(0.15)

    def screenshot(self, path: Path) -> np.ndarray:
        data = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        path.write_bytes(data)
        import matplotlib.image

        return matplotlib.image.imread(str(path))[..., :3]

    def close(self) -> None:
        try:
            self._stack.close()
        finally:
            self.proc.kill()
            self.proc.wait(timeout=10)


def stop(viewer: subprocess.Popen) -> None:
    """Ctrl-C the viewer as a user would; kill it if it does not go."""
    if viewer.poll() is None:
        viewer.send_signal(signal.SIGINT)
        try:
            viewer.wait(timeout=15)
        except subprocess.TimeoutExpired:
            viewer.kill()
            viewer.wait(timeout=10)


def red_pixels(image: np.ndarray) -> int:
    """Pixels clearly redder than they are green or blue (nothing in the scene is, but the
    edited shell)."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return int((r - np.maximum(g, b) > 0.25).sum())


@needs_chromium
def test_web_viewer_reloads_the_page_on_an_xml_edit(tmp_path):
    assets = tmp_path / "assets"
    shutil.copytree(ASSETS_DIR, assets)
    # The page downloads the compiled model on every reload; on 2 busy cores that also render
    # WebGL in software, the 4.7 MB gradient skybox alone took ~10 s: the copy gets small
    # textures (the same look, coarser).
    scene = assets / "scene.xml"
    scene.write_text(scene.read_text().replace('width="512" height="3072"', 'width="32" height="192"')
                     .replace('width="300" height="300"', 'width="64" height="64"'))
    robot = assets / "rhex.xml"
    original = robot.read_text()
    assert SHELL in original
    port = free_port()
    # HOME: Studio keeps its window layout in ~/.mujoco.ini; the test's stays in tmp_path.
    env = dict(os.environ, PYTHONUNBUFFERED="1", HOME=str(tmp_path))
    viewer = subprocess.Popen(
        [sys.executable, "-m", "rhex_mj.view", str(assets / "scene.xml"), "--web",
         "--port", str(port), "--seconds", "240"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, cwd=tmp_path)
    out = Output(viewer)
    browser = None
    profile = Path(tempfile.mkdtemp(prefix="rhex-chromium-"))
    try:
        out.wait_for(f"http://127.0.0.1:{port}/", timeout=60)
        url = f"http://127.0.0.1:{port}/"
        page, headers = fetch(url)  # the page is served ...
        assert b"<canvas" in page.lower()
        assert headers["Cross-Origin-Opener-Policy"] == "same-origin"
        outside = _non_loopback_address()  # ... on loopback only
        if outside:
            with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
                s.settimeout(2)
                assert s.connect_ex((outside, port)) != 0, f"the viewer answers on {outside}"

        browser = Browser(profile)
        browser.call("Page.navigate", url=url)
        drew = browser.wait_console(LOADED, timeout=90)
        browser.pump(1.5)  # a few frames of the running simulation
        before = browser.screenshot(tmp_path / "before.png")
        why_not = _cannot_draw(browser, before, drew)

        mark = _edit_and_see_reload(browser, out, robot, original, drew, why_not)
        page, _ = fetch(url)  # still served after the reload
        assert b"<canvas" in page.lower()
        browser.pump(1.5)
        after = browser.screenshot(tmp_path / "after.png")

        # A broken edit: the compiler's line is printed, the page is not reloaded.
        mark, printed = len(browser.events), len(out.lines)
        lines = original.replace(SHELL, RED_SHELL).splitlines()
        at = next(i for i, line in enumerate(lines) if '<geom name="shell"' in line)
        lines[at] = lines[at].replace("<geom ", '<geom typo="1" ')
        robot.write_text("\n".join(lines) + "\n")
        out.wait_for(f"rhex.xml line {at + 1}", "typo", "keeping the last good model",
                     timeout=15, start=printed)
        browser.pump(2.0)
        assert not any(RELOADING in line for line in browser.console(mark)), \
            "a broken edit reloaded the page"
        robot.write_text(original)
        out.wait_for("reloaded", "(fixed)", timeout=15, start=printed)

        if drew:  # the keys, typed into the page: 7 cycles the thrust override, Space pauses
            browser.call("Input.dispatchMouseEvent", type="mouseMoved", x=500, y=200)
            printed = len(out.lines)
            browser.key("7", "Digit7", 55)
            out.wait_for("thrust: off", timeout=15, start=printed)
            browser.key("7", "Digit7", 55)
            out.wait_for("thrust: full", timeout=15, start=printed)
            browser.key(" ", "Space", 32)
            out.wait_for("paused", timeout=15, start=printed)
        assert viewer.poll() is None, "the viewer exited:\n" + "\n".join(out.lines[-30:])

        if why_not:
            checked = ["page served on loopback", "reload printed", "broken edit reported"]
            if drew:
                checked += ["the page told to reload and not on a broken edit", "keys reach the sim"]
            pytest.skip(f"this machine's Chromium cannot draw the page's WebGL ({why_not}); "
                        f"checked: {', '.join(checked)}")
        assert red_pixels(after) > red_pixels(before) + 800, (
            f"the red shell is not on screen: {red_pixels(before)} red pixels before, "
            f"{red_pixels(after)} after (screenshots in {tmp_path})")
    finally:
        if browser is not None:
            browser.close()
        stop(viewer)
        shutil.rmtree(profile, ignore_errors=True)


@needs_chromium
def test_web_viewer_runs_the_3d_wall_with_the_same_keys(tmp_path):
    """``view missions/wall.toml --model 3d --web`` (issue 11): the free-joint robot is served,
    an edit of the robot's XML reloads the 3D model into the page, and the keys typed into the
    page reach it: 7 (thrust off, full), 8 (phase), 9 (reload), Space (pause) and Backspace
    (Studio's reset: our restart)."""
    shutil.copytree(ASSETS_DIR, tmp_path / "assets")
    shutil.copytree(MISSIONS_DIR, tmp_path / "missions")
    robot = tmp_path / "assets" / "rhex.xml"
    original = robot.read_text()
    port = free_port()
    env = dict(os.environ, PYTHONUNBUFFERED="1", HOME=str(tmp_path))
    viewer = subprocess.Popen(
        [sys.executable, "-m", "rhex_mj.view", str(tmp_path / "missions" / "wall.toml"),
         "--model", "3d", "--web", "--port", str(port), "--seconds", "240"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, cwd=tmp_path)
    out = Output(viewer)
    browser = None
    profile = Path(tempfile.mkdtemp(prefix="rhex-chromium-"))
    try:
        out.wait_for("watching", "(3d robot)", timeout=60)
        out.wait_for(f"http://127.0.0.1:{port}/", timeout=60)
        url = f"http://127.0.0.1:{port}/"
        browser = Browser(profile)
        browser.call("Page.navigate", url=url)
        drew = browser.wait_console(LOADED, timeout=90)
        browser.pump(1.5)
        why_not = _cannot_draw(browser, browser.screenshot(tmp_path / "3d.png"), drew)

        mark = _edit_and_see_reload(browser, out, robot, original, drew, why_not)
        if drew:
            browser.call("Input.dispatchMouseEvent", type="mouseMoved", x=500, y=200)
            printed = len(out.lines)
            for key, code, keycode, said in (("7", "Digit7", 55, "thrust: off"),
                                             ("7", "Digit7", 55, "thrust: full"),
                                             ("8", "Digit8", 56, "phase:"),
                                             ("9", "Digit9", 57, "reload: reloaded")):
                browser.key(key, code, keycode)
                out.wait_for(said, timeout=15, start=printed)
            browser.key("Backspace", "Backspace", 8)
            out.wait_for("reset: reloaded", timeout=15, start=printed)
            browser.key(" ", "Space", 32)
            out.wait_for("paused", timeout=15, start=printed)
        assert viewer.poll() is None, "the viewer exited:\n" + "\n".join(out.lines[-30:])
        assert not any("Traceback" in line for line in out.lines), "\n".join(out.lines[-30:])
        if not drew:
            pytest.skip(f"this machine's Chromium cannot draw the page's WebGL ({why_not}); "
                        "checked: the 3D model served and reloaded on an edit")
    finally:
        if browser is not None:
            browser.close()
        stop(viewer)
        shutil.rmtree(profile, ignore_errors=True)



def _edit_and_see_reload(browser, out, robot, original, drew, why_not):
    """Paint the robot's shell red in its XML, see the viewer reload it and, where the page drew
    (its WebAssembly client ran), the page told to reload and load the new model; the browser
    event count before the edit (for reading the console after it)."""
    mark, printed = len(browser.events), len(out.lines)
    robot.write_text(original.replace(SHELL, RED_SHELL))
    out.wait_for("rhex.xml changed", "reloaded", timeout=15, start=printed)
    # Studio serves the new model and signals the page, which fetches it and rebuilds
    # (a page whose WebAssembly client never ran cannot be told anything).
    if drew:
        assert browser.wait_console(RELOADING, timeout=30, start=mark), \
            "the page was not told to reload:\n" + "\n".join(browser.console(mark)[-20:])
        assert browser.wait_console(LOADED, timeout=90, start=mark) or why_not, \
            "the page did not load the new model:\n" + "\n".join(browser.console(mark)[-20:])
    return mark

def _cannot_draw(browser: Browser, shot: np.ndarray, loaded: bool) -> str:
    """Why the page shows no 3-D scene, or '' when it does."""
    if not loaded:
        messages = [m for m in browser.console() if "webgl" in m.lower() or "EXCEPTION" in m]
        return "the model never loaded in the page" + (f": {messages[-1][:200]}" if messages else "")
    webgl = browser.call("Runtime.evaluate", returnByValue=True, expression=(
        "(() => { const g = document.createElement('canvas').getContext('webgl2');"
        " return g ? g.getParameter(g.RENDERER) : ''; })()"))["result"].get("value", "")
    if not webgl:
        return "no WebGL 2 context"
    h, w = shot.shape[:2]
    middle = shot[h // 4: 3 * h // 4, w // 4: 3 * w // 4]
    if middle.std() < 0.01:
        return f"WebGL 2 ({webgl}) is there but the canvas stays blank"
    return ""


def _non_loopback_address() -> str | None:
    """This machine's address on its network, if it has one (no packet is sent)."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("192.0.2.1", 9))  # TEST-NET-1: only picks the outgoing interface
            address = s.getsockname()[0]
    except OSError:
        return None
    return None if address.startswith("127.") else address


def run_view(args: list[str], env: dict, cwd: Path, timeout: float) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rhex_mj.view", *args], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


def test_without_a_display_it_falls_back_to_the_web_viewer(tmp_path):
    """MuJoCo's desktop viewer would end the process without DISPLAY: it is never tried."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.update(HOME=str(tmp_path), PYTHONUNBUFFERED="1")
    port = free_port()
    done = run_view(["ground", "--port", str(port), "--seconds", "2"], env, tmp_path, 60)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "no DISPLAY" in done.stdout and f"http://127.0.0.1:{port}/" in done.stdout
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


XVFB = shutil.which("Xvfb")


@pytest.mark.skipif(XVFB is None, reason="Xvfb is not installed (apt-get install -y xvfb): "
                    "no display to open MuJoCo's desktop viewer on")
def test_desktop_viewer_reloads_on_an_edit(tmp_path):
    """MuJoCo's desktop viewer on a virtual display: an edit reopens it on the new model, a
    broken edit is reported, the fix loads."""
    display = f":{free_port() % 400 + 100}"
    xvfb = subprocess.Popen([XVFB, display, "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    assets = tmp_path / "assets"
    shutil.copytree(ASSETS_DIR, assets)
    robot = assets / "rhex.xml"
    original = robot.read_text()
    viewer = None
    try:
        time.sleep(1.0)
        assert xvfb.poll() is None, "Xvfb did not start"
        env = dict(os.environ, DISPLAY=display, HOME=str(tmp_path), PYTHONUNBUFFERED="1")
        viewer = subprocess.Popen([sys.executable, "-m", "rhex_mj.view", str(assets / "scene.xml"),
                                   "--seconds", "60"], stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True, env=env, cwd=tmp_path)
        out = Output(viewer)
        out.wait_for("watching", timeout=30)
        time.sleep(3.0)  # the window opens and the robot walks
        printed = len(out.lines)
        robot.write_text(original.replace(SHELL, RED_SHELL))
        out.wait_for("rhex.xml changed", "reloaded", timeout=20, start=printed)
        robot.write_text(original.replace("<geom name=\"shell\"", "<geom typo=\"1\" name=\"shell\""))
        out.wait_for("line", "typo", "keeping the last good model", timeout=20, start=printed)
        robot.write_text(original)
        out.wait_for("(fixed)", timeout=20, start=printed)
        time.sleep(1.0)
        assert viewer.poll() is None, "the viewer exited:\n" + "\n".join(out.lines[-20:])
        assert not any("Traceback" in line for line in out.lines), "\n".join(out.lines)
    finally:
        if viewer is not None:
            stop(viewer)
        xvfb.kill()
        xvfb.wait(timeout=10)


XDOTOOL = shutil.which("xdotool")


@pytest.mark.skipif(XVFB is None or XDOTOOL is None,
                    reason="Xvfb and xdotool are not installed (apt-get install -y xvfb xdotool):"
                    " no display to open MuJoCo's desktop viewer on and type into")
def test_desktop_viewer_takes_the_keys_on_the_3d_wall(tmp_path):
    """MuJoCo's desktop viewer on a virtual display with ``--model 3d``: keys typed into its
    window (xdotool, through the X server as a keyboard would) reach the 3D simulation, 9
    reopens the window on the rebuilt 3D model, and an edit of the robot's XML reloads it."""
    display = f":{free_port() % 400 + 500}"
    xvfb = subprocess.Popen([XVFB, display, "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    shutil.copytree(ASSETS_DIR, tmp_path / "assets")
    shutil.copytree(MISSIONS_DIR, tmp_path / "missions")
    robot = tmp_path / "assets" / "rhex.xml"
    viewer = None
    env = dict(os.environ, DISPLAY=display, HOME=str(tmp_path), PYTHONUNBUFFERED="1")

    def type_key(name: str) -> None:
        """Focus the viewer's window and press ``name`` (an X keysym) in it."""
        found = subprocess.run([XDOTOOL, "search", "--sync", "--name", "MuJoCo"], env=env,
                               capture_output=True, text=True, timeout=20)
        window = found.stdout.split()[-1]
        subprocess.run([XDOTOOL, "windowfocus", "--sync", window], env=env, timeout=10,
                       capture_output=True)
        subprocess.run([XDOTOOL, "key", name], env=env, timeout=10, check=True)

    try:
        time.sleep(1.0)
        assert xvfb.poll() is None, "Xvfb did not start"
        viewer = subprocess.Popen([sys.executable, "-m", "rhex_mj.view",
                                   str(tmp_path / "missions" / "wall.toml"), "--model", "3d",
                                   "--seconds", "90"], stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True, env=env, cwd=tmp_path)
        out = Output(viewer)
        out.wait_for("watching", "(3d robot)", timeout=30)
        time.sleep(3.0)  # the window opens and the robot stands
        printed = len(out.lines)
        for key, said in (("7", "thrust: off"), ("7", "thrust: full"), ("8", "phase:"),
                          ("space", "paused"), ("space", "running"), ("BackSpace", "reset: reloaded"),
                          ("9", "reload: reloaded")):
            type_key(key)
            out.wait_for(said, timeout=15, start=printed)
        time.sleep(2.0)  # 9 reopened the window on the new model
        printed = len(out.lines)
        robot.write_text(robot.read_text().replace(SHELL, RED_SHELL))
        out.wait_for("rhex.xml changed", "reloaded", timeout=20, start=printed)
        time.sleep(2.0)
        type_key("space")  # the reopened window takes keys too
        out.wait_for("paused", timeout=15, start=printed)
        assert viewer.poll() is None, "the viewer exited:\n" + "\n".join(out.lines[-20:])
        assert not any("Traceback" in line for line in out.lines), "\n".join(out.lines)
    finally:
        if viewer is not None:
            stop(viewer)
        xvfb.kill()
        xvfb.wait(timeout=10)
