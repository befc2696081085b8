"""Watch the robot live while editing its files: ``python -m rhex_mj.view [MISSION | XML] [--web]``.

The viewer runs our loop, not MuJoCo's bare physics: ``Simulation.advance`` in real-time
chunks, with the mission's forces, gait and pilot. Saving the robot or world XML, a file it
includes, a mesh, or the mission's TOML rebuilds the simulation within about a second and
restarts it from the keyframe (``rhex_mj.reload``); a broken edit prints the compiler's line and
the last good model keeps running.

Two front ends draw the same ``Session``: MuJoCo's desktop viewer where there is a display, and
otherwise (or with ``--web``) MuJoCo Studio's web viewer, served on loopback only. The desktop
viewer kills the process when it cannot open a window, so it is never tried without DISPLAY.
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
import os
import queue
import socket
import sys
import threading
import time
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from rhex_mj.errors import ArgumentParser, RhexError, nonnegative_float, positive_float, run_cli
from rhex_mj.live.reload import Reloader, Source
from rhex_mj.physics.sim import Simulation

KEYS = (
    ("Space", "pause / run"),
    ("Backspace", "reset: rebuild from the files and restart from the keyframe"),
    ("7", "thrust: pilot -> off -> full -> pilot (overrides the controllers' throttle)"),
    ("8", "next phase (asks each controller that has next_phase())"),
    ("9", "reload the files now"),
)
"""The same keys in both viewers (7-9 are free in MuJoCo's desktop viewer and in Studio)."""

THRUST_MODES = ("pilot", "off", "full")
SIDE_CAMERA = "side"  # rhex.xml's camera that follows the robot's centre of mass
CAMERA_AFTER_JOIN_S = 1.0
ARROW_M_PER_N = 0.01  # thrust arrows: 1 cm per newton

_GLFW_KEYS = {32: "pause", 259: "reset", 55: "thrust", 56: "phase", 57: "reload"}


# -- the headless core ---------------------------------------------------------------------
class _ThrottleGuard:
    """Wraps a controller so that the user's thrust override wins over what it sets.

    Runs only where the controller runs (its events), so overriding costs no per-step Python.
    Everything else (``phase``, ``next_phase``, ``start`` ...) is the wrapped controller's.
    """

    def __init__(self, inner, session: "Session"):
        self.inner = inner
        self._session = session

    def next_event(self, step: int):
        return self.inner.next_event(step)

    def update(self, sim, step: int) -> None:
        self.inner.update(sim, step)
        self._session._after_controllers(sim)

    def __getattr__(self, name):
        return getattr(self.inner, name)


def phase_name(sim: Simulation) -> str | None:
    """The pilot's phase by name (``rhex_mj.render.phase_of``, read through our guards)."""
    from types import SimpleNamespace

    from rhex_mj.media.video import phase_of

    return phase_of(SimpleNamespace(controllers=[getattr(c, "inner", c) for c in sim.controllers]))


class Session:
    """What the user sees, headless: the reloader's simulation stepped in real time, with pause,
    reset, thrust override and phase stepping. Both viewers only draw it and pass keys on."""

    def __init__(self, reloader: Reloader, *, clock: Callable[[], float] = time.monotonic,
                 max_lag_s: float = 0.1, on_message: Callable[[str], None] = print):
        self.reloader = reloader
        self.clock = clock
        self.max_lag_s = max_lag_s
        self.on_message = on_message
        reloader.on_message = self.say
        self.paused = False
        self.diverged = False  # stepping stopped by a DivergenceError until a reset or reload
        self.speed = 1.0  # fraction of real time
        self.thrust = "pilot"
        self.last_message = ""
        self.file_reloads = 0  # counts reloads after file changes (the desktop viewer reopens)
        self._sim: Simulation | None = None
        self._adopt()

    @property
    def sim(self) -> Simulation:
        return self.reloader.sim

    def say(self, text: str) -> None:
        self.last_message = text
        self.on_message(text)

    def _adopt(self) -> None:
        """Take on the reloader's current simulation: guard its controllers, restart the clock."""
        sim = self.sim
        if sim is self._sim:
            return
        self._sim = sim
        sim.controllers = [c if isinstance(c, _ThrottleGuard) else _ThrottleGuard(c, self)
                           for c in sim.controllers]
        self._pilot_throttle = sim.forces.throttle.copy()
        self._apply_thrust(sim)
        self._last = self.clock()
        self._owed_s = 0.0

    # -- thrust override ---------------------------------------------------------------------
    def _after_controllers(self, sim) -> None:
        if self.thrust != "pilot":
            self._pilot_throttle[:] = sim.forces.throttle
            self._apply_thrust(sim)

    def _apply_thrust(self, sim) -> None:
        throttle = sim.forces.throttle
        if self.thrust == "off":
            throttle[:] = 0.0
        elif self.thrust == "full":
            throttle[:] = 1.0

    def set_thrust(self, mode: str) -> None:
        if mode not in THRUST_MODES:
            raise ValueError(f"thrust mode must be one of {THRUST_MODES}")
        sim = self.sim
        if not len(sim.forces.throttle):
            self.say("thrust: this model has no thrusters")
            return
        if self.thrust == "pilot":
            self._pilot_throttle[:] = sim.forces.throttle
        self.thrust = mode
        if mode == "pilot":
            sim.forces.throttle[:] = self._pilot_throttle
        self._apply_thrust(sim)
        self.say(f"thrust: {mode}")

    def cycle_thrust(self) -> None:
        self.set_thrust(THRUST_MODES[(THRUST_MODES.index(self.thrust) + 1) % len(THRUST_MODES)])

    # -- commands ----------------------------------------------------------------------------
    def set_paused(self, paused: bool) -> None:
        if paused != self.paused:
            self.paused = paused
            self._last = self.clock()
            self.say("paused" if paused else "running")

    def toggle_pause(self) -> None:
        self.set_paused(not self.paused)

    def reset(self) -> None:
        before = self.sim
        self.reloader.restart()
        self.diverged = False
        if self.sim is before:  # reset in place (the files are broken): restart the clock
            self._pilot_throttle[:] = 0.0
            self._apply_thrust(self.sim)
            self._last, self._owed_s = self.clock(), 0.0
        else:
            self._adopt()

    def reload_now(self) -> None:
        if self.reloader.rebuild("reload"):
            self.file_reloads += 1
            self.diverged = False
            self._adopt()

    def poll_files(self) -> bool:
        """Rebuild if a file was saved; True when a new simulation is in."""
        if self.reloader.poll():
            self.file_reloads += 1
            self.diverged = False
            self._adopt()
            return True
        return False

    def next_phase(self) -> None:
        """Ask each controller with a ``next_phase()`` (or ``next_phase(sim)``) to move on."""
        asked = False
        for c in self.sim.controllers:
            method = getattr(c, "next_phase", None)
            if not callable(method):
                continue
            takes_sim = len(inspect.signature(method).parameters) >= 1
            method(self.sim) if takes_sim else method()
            asked = True
        if asked:
            self.say(f"phase: {phase_name(self.sim) or 'next'}")
        else:
            self.say("phase: no controller here has phases")

    def single_step(self) -> None:
        """One frame (1/60 s) forward, paused or not."""
        self._advance(max(1, round(1 / 60 / self.sim.dt)))

    # -- stepping ----------------------------------------------------------------------------
    def _advance(self, n: int) -> None:
        try:
            self.sim.advance(n)
        except RhexError as exc:  # diverged: keep the picture, wait for a reset or an edit
            self.diverged = True
            self.say(f"{exc}; stopped (Backspace resets)")

    def tick(self) -> int:
        """Step as much simulated time as wall time has passed (at ``speed``); the steps run."""
        now = self.clock()
        elapsed, self._last = now - self._last, now
        if self.paused or self.diverged:
            return 0
        self._owed_s += min(elapsed, self.max_lag_s) * self.speed  # a slow machine drops time
        n = int(self._owed_s / self.sim.dt)
        if n:
            self._owed_s -= n * self.sim.dt
            self._advance(n)
        return n

    def status(self) -> list[str]:
        """A few lines for the screen: what runs, where the robot is, what the user set."""
        sim, r = self.sim, self.reloader
        pos = sim.body_pos()
        f = sim.forces
        lines = [f"{r.source.label}  (model #{r.generation})",
                 f"t {sim.time:6.2f} s   x {pos[0]:+.2f} m   z {pos[2]:.2f} m   "
                 f"pitch {np.degrees(sim.pitch):+.0f} deg",
                 f"thrust {f.thrust_n:5.1f} N ({self.thrust})   "
                 f"{'STOPPED' if self.diverged else 'PAUSED' if self.paused else 'running'}"]
        phase = phase_name(sim)
        if phase:
            lines.append(f"phase {phase}")
        if r.error:
            lines.append(f"ERROR {r.error}")
        if self.last_message:
            lines.append(self.last_message)
        return lines

    def thrust_arrows(self) -> list[tuple[str, float]]:
        """(site name, thrust in N) of each thruster at its present throttle."""
        f = self.sim.forces
        return [(t.site, float(n)) for t, n in zip(f.thrusters, f.thrusts_n())]


def arrow_ends(model: mujoco.MjModel, data: mujoco.MjData, site: str, thrust_n: float):
    """Start and end of a thrust arrow at ``site`` along its +z, or None (no site, no thrust)."""
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if sid < 0 or thrust_n <= 0:
        return None
    start = data.site_xpos[sid].copy()
    axis = data.site_xmat[sid].reshape(3, 3)[:, 2]
    return start, start + axis * thrust_n * ARROW_M_PER_N


def follow_camera(cam: mujoco.MjvCamera, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
    """Track the torso (the robot walks out of a fixed view): close from the side on a small
    scene, ``rhex_mj.render``'s chase view on a mission world (ground or water in sight)."""
    from rhex_mj.media.video import CHASE_DISTANCE_M, CHASE_ELEVATION_DEG

    torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "torso")
    if torso < 0:
        return False
    cam.type = int(mujoco.mjtCamera.mjCAMERA_TRACKING)
    cam.trackbodyid, cam.fixedcamid = torso, -1
    if model.stat.extent > 2.0:  # a mission world (the robot's own scene says 0.8 m)
        cam.distance, cam.azimuth, cam.elevation = CHASE_DISTANCE_M, 90.0, CHASE_ELEVATION_DEG
    else:
        cam.distance, cam.azimuth, cam.elevation = 1.3, -75.0, -12.0
    cam.lookat[:] = data.xpos[torso]
    return True


def _arrow_geom(start, end) -> mujoco.MjvGeom:
    geom = mujoco.MjvGeom()
    mujoco.mjv_initGeom(geom, int(mujoco.mjtGeom.mjGEOM_ARROW), np.zeros(3), np.zeros(3),
                        np.eye(3).flatten(), np.array([1.0, 0.45, 0.1, 0.9], dtype=np.float32))
    mujoco.mjv_connector(geom, int(mujoco.mjtGeom.mjGEOM_ARROW), 0.012, start, end)
    return geom


# -- MuJoCo Studio's web viewer ------------------------------------------------------------
from mujoco.studio import messages, plugin  # noqa: E402 - the web front end's framework
from mujoco.studio import app as studio_app  # noqa: E402
from mujoco.studio import sim as studio_sim  # noqa: E402


@dataclasses.dataclass(frozen=True)
class RhexStatus(messages.Snapshot):
    """Sim -> viewer: the lines of the status panel and the thrust arrows to draw."""

    lines: tuple[str, ...] = ()
    arrows: tuple[tuple[str, float], ...] = ()


@dataclasses.dataclass(frozen=True)
class RhexCommand(messages.Event):
    """Viewer -> sim: one of ``pause``, ``reset``, ``thrust``, ``phase``, ``reload``, ``step``."""

    action: str = ""


class RhexPanel(plugin.ViewerPlugin):
    """The browser side: a status window with buttons, keys 7-9, thrust arrows."""

    status: RhexStatus = RhexStatus()
    app = None  # Studio's App, for its camera mode
    _viewers = 0  # pages on the state stream
    _follow_at: float | None = None  # when to look through the robot's camera

    @messages.handler
    def on_app(self, event: studio_app.InitEvent) -> None:
        self.app = event.app

    @messages.handler
    def on_status(self, snapshot: RhexStatus) -> None:
        self.status = snapshot

    def _follow_robot(self) -> None:
        """Look through the robot's own ``side`` camera (it follows the centre of mass).

        A page left on Studio's default free camera looks at the world's centre: on the wall
        mission that is the wall, with the robot out of sight. Esc in Studio gives the free
        camera back; [ and ] step through the model's cameras.
        """
        from mujoco.studio import ux

        model, cam = self.viewer.model, self.viewer.camera
        side = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, SIDE_CAMERA)
        if side < 0 or self.app is None:
            self._follow_at = None
            return
        if cam.type == int(mujoco.mjtCamera.mjCAMERA_FIXED) and cam.fixedcamid == side:
            # already: a change is what a page adopts, so go through the free camera first
            mujoco.mjv_defaultFreeCamera(model, cam)
            self.app.ux_state.camera_index = ux.TUMBLE_CAMERA_IDX
            return  # and choose the robot's camera on the next frame
        self._follow_at = None
        self.app.ux_state.camera_index = ux.set_camera(model, cam, side)

    def _send(self, action: str) -> None:
        self.viewer.send_to_sim(RhexCommand(action=action))

    @messages.handler
    def on_update(self, _: messages.UpdateEvent) -> None:
        from mujoco.studio.dear_imgui import dear_imgui as imgui

        if not imgui.GetIO().WantCaptureKeyboard:
            for key, action in ((imgui.Key.N7, "thrust"), (imgui.Key.N8, "phase"),
                                (imgui.Key.N9, "reload")):
                if imgui.IsKeyChordPressed(key):
                    self._send(action)
        # Measured here: a page adopts a camera change only once its state stream is up, and
        # it takes the camera it first sees there as already known. So the robot's camera is
        # chosen a moment after a page joins (and, for a later page, chosen anew).
        server = getattr(self.viewer, "_web_server", None)
        viewers, now = getattr(server, "viewer_count", 0), time.monotonic()
        if viewers > self._viewers:
            self._follow_at = now + CAMERA_AFTER_JOIN_S
        self._viewers = viewers
        if self._follow_at is not None and now >= self._follow_at:
            self._follow_robot()
        geoms = self.viewer.extra_geoms
        geoms.clear()
        for site, thrust_n in self.status.arrows:
            ends = arrow_ends(self.viewer.model, self.viewer.data, site, thrust_n)
            if ends is not None:
                geoms.append(_arrow_geom(*ends))

    @messages.handler
    def on_build_gui(self, _: messages.BuildGuiEvent) -> None:
        from mujoco.studio.dear_imgui import dear_imgui as imgui

        # Top left of the 3-D view, over the sky: the camera keeps the robot in the middle.
        imgui.SetNextWindowPos(imgui.Vec2(185, 28), imgui.Cond.FirstUseEver)
        imgui.SetNextWindowSize(imgui.Vec2(520, 150), imgui.Cond.FirstUseEver)
        visible, _open = imgui.Begin("RHex live")
        if visible:
            for line in self.status.lines:
                imgui.TextWrapped(line)
            imgui.Separator()
            for label, action in (("Pause [Space]", "pause"), ("Reset [Bksp]", "reset"),
                                  ("Thrust [7]", "thrust"), ("Phase [8]", "phase"),
                                  ("Reload [9]", "reload")):
                if imgui.Button(label):
                    self._send(action)
                imgui.SameLine()
            imgui.NewLine()
        imgui.End()


class RhexSim(plugin.SimPlugin):
    """The sim side: Studio's buttons and our commands act on the ``Session``."""

    def __init__(self, session: Session):
        self.session = session

    def _tell_pause(self) -> None:
        state = (studio_sim.PauseState.NORMAL_PAUSED if self.session.paused
                 else studio_sim.PauseState.UNPAUSED)
        self.handle.send_to_viewer(messages.RequestPauseEvent(pause_state=state))

    @messages.handler
    def on_command(self, event: RhexCommand) -> bool:
        s = self.session
        actions = {"pause": s.toggle_pause, "reset": s.reset, "thrust": s.cycle_thrust,
                   "phase": s.next_phase, "reload": s.reload_now, "step": s.single_step}
        actions.get(event.action, lambda: None)()
        if event.action == "pause":
            self._tell_pause()
        return True

    @messages.handler
    def on_step_control(self, snapshot: messages.StepControlSnapshot) -> bool:
        """Studio's pause button / Space key and speed slider drive our loop."""
        self.session.set_paused(snapshot.pause_state != studio_sim.PauseState.UNPAUSED)
        self.session.speed = max(0.0, snapshot.speed / 100.0)
        return True

    @messages.handler
    def on_reset(self, _: messages.ResetEvent) -> bool:
        self.session.reset()  # a full restart (controllers too), not only MuJoCo's state
        return True

    @messages.handler
    def on_single_step(self, _: messages.SingleStepEvent) -> bool:
        self.session.single_step()
        return True

    @messages.handler
    def on_load_model(self, event: messages.LoadModelEvent) -> bool:
        if event.path:
            self.session.say(f"ignored {event.path}: this viewer shows "
                             f"{self.session.reloader.source.label} (restart it to change)")
        else:  # Studio's Reload button
            self.session.reload_now()
        return True


CALLBACK_LOCK = threading.RLock()
"""MuJoCo's callbacks are global to the process, and Studio's viewer thread runs ``mj_forward``
on its copy of the model. Our loop sets the passive callback while it steps and clears it to
compile, so the two threads take turns: our loop holds this lock while it works, the viewer
while it handles a message (measured here: without it, a forward that starts while the
callback is being cleared fails with "py_mjcb_passive is null" and ends the viewer)."""


def _loopback_viewer_class():
    """Studio's WebViewer, bound to 127.0.0.1 instead of every interface, taking turns with
    our loop (``CALLBACK_LOCK``)."""
    from mujoco.studio import web_viewer

    class LoopbackWebViewer(web_viewer.WebViewer):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self._client_camera = self.client_camera = _camera_resync()

        def dispatch(self, message) -> None:
            with CALLBACK_LOCK:
                super().dispatch(message)

        # WebViewer.__init__ assigns ``self._host = '::'`` (all interfaces) just before it binds;
        # this property turns that assignment into loopback. Nothing else in Studio changes.
        @property
        def _host(self) -> str:
            return "127.0.0.1"

        @_host.setter
        def _host(self, value: str) -> None:
            pass

    return LoopbackWebViewer


def _camera_resync():
    """Studio's camera hand-over between page and viewer, re-announcing the viewer's camera to
    a page that is in another camera mode at the current generation.

    Measured here: a page that joins, or reloads a model, can miss the viewer's camera change
    (it stays on Studio's free camera at the world's centre, which on the wall mission is the
    wall) and keeps sending that camera, which the viewer then refuses forever. Only the viewer
    changes camera modes, so such a page has missed one: a new generation makes it adopt the
    viewer's camera. Cameras from older generations stay ignored, as in Studio.
    """
    from mujoco.studio.web import client_camera, state_payload

    class ResyncingCamera(client_camera.ClientCameraSync):
        def apply(self, camera, message: bytes) -> bool:
            if super().apply(camera, message):
                return True
            sent = state_payload.parse_client_camera(message)
            mode = (int(camera.type), camera.fixedcamid, camera.trackbodyid,
                    int(camera.orthographic))
            if (sent is not None and sent.generation == self.generation
                    and (sent.type, sent.fixedcamid, sent.trackbodyid, sent.orthographic) != mode):
                self.generation = (self.generation + 1) & 0xFFFFFFFF
            return False

    return ResyncingCamera()


def check_port(port: int) -> None:
    """Fail early with one line if the port is taken (Studio would raise in its thread)."""
    if port == 0:
        return
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            raise RhexError(f"port {port} on 127.0.0.1 is in use: pass another --port, "
                            "or --port 0 for a free one") from None


def launch_web(session: Session, port: int):
    """Start the web viewer thread; returns Studio's ``ViewerHandle`` (a context manager)."""
    from mujoco.studio import launch_thread, viewer_protocol

    check_port(port)
    config = viewer_protocol.ViewerConfig(gfx="web", http_port=port, title="rhex-mj live")
    viewer_class = _loopback_viewer_class()
    viewer_plugins, sim_plugins = plugin.split_plugins(
        [studio_app.App(), RhexPanel(), RhexSim(session)])

    ready = threading.Event()

    def target(endpoint) -> None:
        try:
            viewer = viewer_class(config, endpoint, plugins=viewer_plugins)
        finally:
            ready.set()
        print(f"rhex-mj live view: http://127.0.0.1:{viewer.port}/  (loopback only; "
              "Ctrl+C quits)", flush=True)
        viewer_protocol.run_viewer_loop(viewer)

    handle = launch_thread.launch_thread(target, sim_plugins=sim_plugins)
    # Studio's viewer compiles an empty model while it starts; our passive callback, installed
    # while we step, must not see that half-built model (MuJoCo's callbacks are per process).
    ready.wait(timeout=60)
    return handle


def run_web(session: Session, port: int, seconds: float | None) -> None:
    """Our loop, with Studio syncing the model and data every frame (~60 Hz)."""
    frame_s = 1.0 / 60.0
    end = None if seconds is None else time.monotonic() + seconds
    try:
        with launch_web(session, port) as handle:
            # --paused and --speed, shown by Studio's pause button and speed field
            handle.send_to_viewer(messages.StepControlSnapshot(
                pause_state=(studio_sim.PauseState.NORMAL_PAUSED if session.paused
                             else studio_sim.PauseState.UNPAUSED),
                speed=100.0 * session.speed))
            next_status = 0.0
            while handle.is_running() and (end is None or time.monotonic() < end):
                t0 = time.monotonic()
                with CALLBACK_LOCK:
                    session.poll_files()
                    sim = session.sim
                    handle.sync(sim.model, sim.data)  # a new model object: the page reloads
                    session.tick()
                    if t0 >= next_status:
                        next_status = t0 + 0.1
                        handle.send_to_viewer(RhexStatus(lines=tuple(session.status()),
                                                         arrows=tuple(session.thrust_arrows())))
                time.sleep(max(0.0, frame_s - (time.monotonic() - t0)))
    except RuntimeError as exc:  # Studio's viewer thread failed (e.g. the port was taken)
        raise RhexError(f"web viewer: {' '.join(str(exc).split())}") from None


# -- MuJoCo's desktop viewer ---------------------------------------------------------------
def run_desktop(session: Session, seconds: float | None) -> None:
    """MuJoCo's passive viewer on a display copy of the model, reopened when the files change.

    The viewer draws its own copy, to which our state is copied each frame: a reset keeps the
    window, and the viewer's thread never touches the data we step.
    """
    import mujoco.viewer

    keys: queue.SimpleQueue[int] = queue.SimpleQueue()  # the callback runs on the viewer thread
    end = None if seconds is None else time.monotonic() + seconds
    sig = int(mujoco.mjtState.mjSTATE_INTEGRATION)
    actions = {"pause": session.toggle_pause, "reset": session.reset,
               "thrust": session.cycle_thrust, "phase": session.next_phase,
               "reload": session.reload_now}
    camera = None
    while end is None or time.monotonic() < end:
        shown = session.file_reloads
        model = copy.deepcopy(session.sim.model)
        data = mujoco.MjData(model)
        state = np.empty(mujoco.mj_stateSize(model, sig))
        with mujoco.viewer.launch_passive(model, data, key_callback=keys.put) as viewer:
            if camera is None:
                with viewer.lock():
                    follow_camera(viewer.cam, model, data)
            else:
                viewer.cam.type, viewer.cam.trackbodyid = camera[0], camera[1]
                viewer.cam.lookat[:], viewer.cam.distance = camera[2], camera[3]
                viewer.cam.azimuth, viewer.cam.elevation = camera[4], camera[5]
            while viewer.is_running() and (end is None or time.monotonic() < end):
                t0 = time.monotonic()
                while not keys.empty():
                    action = _GLFW_KEYS.get(keys.get())
                    if action:
                        actions[action]()
                session.poll_files()
                if session.file_reloads != shown:
                    break  # the model changed: reopen on the new one
                session.tick()
                sim = session.sim
                with viewer.lock():
                    if len(state) == mujoco.mj_stateSize(sim.model, sig):
                        mujoco.mj_getState(sim.model, sim.data, state, sig)
                        mujoco.mj_setState(model, data, state, sig)
                        mujoco.mj_forward(model, data)
                    _desktop_arrows(viewer, session, model, data)
                _desktop_texts(viewer, session)
                viewer.sync()
                time.sleep(max(0.0, 1 / 60 - (time.monotonic() - t0)))
            else:
                return  # window closed or time up
            cam = viewer.cam
            camera = (cam.type, cam.trackbodyid, cam.lookat.copy(), cam.distance, cam.azimuth,
                      cam.elevation)


def _desktop_arrows(viewer, session: Session, model, data) -> None:
    """Thrust arrows into the viewer's user scene (call holding ``viewer.lock()``)."""
    scn = viewer.user_scn
    scn.ngeom = 0
    for site, thrust_n in session.thrust_arrows():
        ends = arrow_ends(model, data, site, thrust_n)
        if ends is not None and scn.ngeom < scn.maxgeom:
            mujoco.mjv_initGeom(scn.geoms[scn.ngeom], int(mujoco.mjtGeom.mjGEOM_ARROW),
                                np.zeros(3), np.zeros(3), np.eye(3).flatten(),
                                np.array([1.0, 0.45, 0.1, 0.9], dtype=np.float32))
            mujoco.mjv_connector(scn.geoms[scn.ngeom], int(mujoco.mjtGeom.mjGEOM_ARROW), 0.012,
                                 ends[0], ends[1])
            scn.ngeom += 1


def _desktop_texts(viewer, session: Session) -> None:
    """Status top left, keys bottom left (``set_texts`` locks by itself: not under lock())."""
    keys = "\n".join(f"{k}: {what.split(':')[0].split(' (')[0]}" for k, what in KEYS)
    viewer.set_texts([(mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos.mjGRID_TOPLEFT,
                       "\n".join(session.status()), ""),
                      (mujoco.mjtFontScale.mjFONTSCALE_100, mujoco.mjtGridPos.mjGRID_BOTTOMLEFT,
                       keys, "")])


# -- command line --------------------------------------------------------------------------
def has_display() -> bool:
    return bool(os.environ.get("DISPLAY"))


def build_parser() -> ArgumentParser:
    keys = "\n".join(f"  {k:10s} {what}" for k, what in KEYS)
    p = ArgumentParser(
        prog="python -m rhex_mj.view",
        description="Show a mission or a robot XML live, with our forces, gait and pilot running."
                    " Saving the XML (or a file it includes, a mesh, the mission's TOML)"
                    " reloads it and restarts from the keyframe; a broken edit prints the"
                    " error and keeps the last good model.",
        epilog=f"keys (both viewers; also buttons in the web viewer's 'RHex live' window):\n"
               f"{keys}\n"
               "Studio's own pause, reset, reload and step buttons work too; in the web viewer"
               " Esc frees the camera (orbit with the mouse), [ and ] step through the model's"
               " cameras (the robot's 'side' camera follows it).\n"
               "Without a DISPLAY the web viewer is used: open the printed URL on this machine"
               " (or tunnel it: ssh -L PORT:127.0.0.1:PORT).",
        formatter_class=__import__("argparse").RawDescriptionHelpFormatter)
    p.add_argument("target", nargs="?", default="ground",
                   help="a mission name (ground, ...), a mission .toml, or a robot .xml"
                        " (walked by the ground gait); default: ground")
    p.add_argument("--web", action="store_true",
                   help="MuJoCo Studio's web viewer on 127.0.0.1 (the default without a DISPLAY)")
    p.add_argument("--port", type=_port, default=0,
                   help="web viewer port (default 0: the first free one from 8080)")
    p.add_argument("--paused", action="store_true", help="start paused")
    p.add_argument("--speed", type=positive_float, default=1.0,
                   help="simulated seconds per wall second (default 1)")
    p.add_argument("--seconds", type=nonnegative_float, default=None,
                   help="close after this many wall-clock seconds (for scripts and tests)")
    return p


def _port(text: str) -> int:
    import argparse

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} must be between 0 and 65535")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    source = Source.parse(args.target)
    session = Session(Reloader(source, on_message=print), on_message=_print_flush)
    session.speed = args.speed
    session.paused = args.paused
    print(f"watching {len(session.reloader.files)} files of {source.label}", flush=True)
    web = args.web or not has_display()
    if not args.web and not has_display():
        print("no DISPLAY: MuJoCo's desktop viewer needs one (without it, it ends the process);"
              " using the web viewer", flush=True)
    try:
        if web:
            run_web(session, args.port, args.seconds)
        else:
            run_desktop(session, args.seconds)
    except KeyboardInterrupt:
        print("closed", flush=True)
    return 0


def _print_flush(text: str) -> None:
    print(text, flush=True)


if __name__ == "__main__":
    sys.exit(run_cli(main))
