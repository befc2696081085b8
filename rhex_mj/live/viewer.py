"""The live viewer's headless core: a ``Session`` that steps the reloader's simulation in real time.

``python -m rhex_mj.view`` (the command) shows a mission or a robot XML with our loop running,
not MuJoCo's bare physics: ``Simulation.advance`` in real-time chunks, with the mission's forces,
gait and pilot. Saving the robot or world XML, a file it includes, a mesh, or the mission's TOML
rebuilds the simulation within about a second and restarts it from the keyframe
(``rhex_mj.live.reload``); a broken edit prints the compiler's line and the last good model
keeps running.

This module is what both front ends draw, testable without either: pause, reset, the thrust
override, phase stepping (``Session.press``: every key), the status lines (with y, roll and yaw
on the 3D robot), the thrust arrows, the camera that follows the robot. The front ends are ``rhex_mj.live.web`` (MuJoCo Studio in a browser, loopback only) and
``rhex_mj.live.desktop`` (MuJoCo's desktop viewer, where there is a display).
"""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable

import mujoco
import numpy as np

from rhex_mj.errors import RhexError
from rhex_mj.live.reload import Reloader
from rhex_mj.media.frames import CHASE_DISTANCE_M, CHASE_ELEVATION_DEG, phase_of
from rhex_mj.physics.sim import Simulation

KEYS = (
    ("Space", "pause / run"),
    ("Backspace", "reset: rebuild from the files and restart from the keyframe"),
    ("7", "thrust: pilot -> off -> full -> pilot (overrides the controllers' throttle)"),
    ("8", "next phase (asks each controller that has next_phase())"),
    ("9", "reload the files now"),
)
"""The same keys in both viewers (7-9 are free in MuJoCo's desktop viewer and in Studio), on
either robot model (``--model planar`` or ``3d``)."""

ACTIONS = ("pause", "reset", "thrust", "phase", "reload", "step")
"""What a key or button asks of a ``Session`` (``Session.press``): the five keys, and Studio's
single step."""

THRUST_MODES = ("pilot", "off", "full")
SIDE_CAMERA = "side"  # rhex.xml's camera that follows the robot's centre of mass
CAMERA_AFTER_JOIN_S = 1.0
ARROW_M_PER_N = 0.01  # thrust arrows: 1 cm per newton


# -- the headless core ---------------------------------------------------------------------
def phase_name(sim: Simulation) -> str | None:
    """The pilot's phase by name (``rhex_mj.media.frames.phase_of``, read through our guards)."""
    return phase_of(sim)


def model_name(sim: Simulation) -> str:
    """``"3d"`` for the free-joint robot (it has a roll), ``"planar"`` for the planar one."""
    return "3d" if getattr(sim, "roll", None) is not None else "planar"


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
        self._apply_thrust(sim)
        self._last = self.clock()
        self._owed_s = 0.0

    # -- thrust override ---------------------------------------------------------------------
    def _apply_thrust(self, sim) -> None:
        """The override as the simulation's: it applies it over every controller's command."""
        sim.override_throttle({"pilot": None, "off": 0.0, "full": 1.0}[self.thrust])

    def set_thrust(self, mode: str) -> None:
        if mode not in THRUST_MODES:
            raise ValueError(f"thrust mode must be one of {THRUST_MODES}")
        sim = self.sim
        if not len(sim.forces.throttle):
            self.say("thrust: this model has no thrusters")
            return
        self.thrust = mode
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

    def press(self, action: str) -> None:
        """Do what a key or button asks (one of ``ACTIONS``): the one place both front ends
        send their keys to, so the desktop, the web viewer and the tests act alike."""
        if action not in ACTIONS:
            raise ValueError(f"unknown viewer action {action!r} (one of {', '.join(ACTIONS)})")
        {"pause": self.toggle_pause, "reset": self.reset, "thrust": self.cycle_thrust,
         "phase": self.next_phase, "reload": self.reload_now,
         "step": self.single_step}[action]()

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
        where = (f"t {sim.time:6.2f} s   x {pos[0]:+.2f} m   z {pos[2]:.2f} m   "
                 f"pitch {np.degrees(sim.pitch):+.0f} deg")
        roll = getattr(sim, "roll", None)  # the 3D robot's (the planar one cannot roll)
        if roll is not None:
            where += (f"   y {pos[1]:+.2f} m   roll {np.degrees(roll):+.0f} deg   "
                      f"yaw {np.degrees(sim.yaw):+.0f} deg")
        lines = [f"{r.source.label}  ({model_name(sim)} robot, model #{r.generation})", where,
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
    scene, the video's chase view on a mission world (ground or water in sight)."""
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


def arrow_geom(start, end) -> mujoco.MjvGeom:
    """A thrust arrow from ``start`` to ``end`` (orange, 12 mm thick)."""
    geom = mujoco.MjvGeom()
    mujoco.mjv_initGeom(geom, int(mujoco.mjtGeom.mjGEOM_ARROW), np.zeros(3), np.zeros(3),
                        np.eye(3).flatten(), np.array([1.0, 0.45, 0.1, 0.9], dtype=np.float32))
    mujoco.mjv_connector(geom, int(mujoco.mjtGeom.mjGEOM_ARROW), 0.012, start, end)
    return geom
