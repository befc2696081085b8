"""The web front end of the live viewer: MuJoCo Studio served on 127.0.0.1, drawing a ``Session``.

Studio runs its viewer in a thread of this process and a page in the browser draws the model
Studio sends it; our loop (``run_web``) steps the ``Session`` and syncs the model and data every
frame (~60 Hz). ``RhexPanel`` is the browser side (a status window with buttons, keys 7-9,
thrust arrows, the robot's camera chosen when a page joins), ``RhexSim`` the sim side (buttons
and Studio's own pause, reset, step and reload act on the ``Session``). Served on loopback only:
``WebViewer`` binds every interface, so ``_loopback_viewer_class`` turns that into 127.0.0.1.
"""

from __future__ import annotations

import dataclasses
import socket
import threading
import time

import mujoco
from mujoco.studio import app as studio_app
from mujoco.studio import messages, plugin
from mujoco.studio import sim as studio_sim

from rhex_mj.errors import RhexError
from rhex_mj.live.viewer import (ACTIONS, CAMERA_AFTER_JOIN_S, SIDE_CAMERA, Session, arrow_ends,
                                 arrow_geom)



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
                geoms.append(arrow_geom(*ends))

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
        if event.action in ACTIONS:
            self.session.press(event.action)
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
