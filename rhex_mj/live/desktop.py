"""The desktop front end of the live viewer: MuJoCo's passive viewer window, drawing a ``Session``.

Only where there is a display: MuJoCo's desktop viewer ends the process when it cannot open a
window, so ``rhex_mj.view`` never tries it without one. The window shows a display copy of the
model to which our state is copied each frame (a reset keeps the window, and the viewer's thread
never touches the data we step); it is reopened on the new model when the files change.
"""

from __future__ import annotations

import copy
import queue
import time

import mujoco
import mujoco.viewer
import numpy as np

from rhex_mj.live.viewer import KEYS, Session, arrow_ends, follow_camera

_GLFW_KEYS = {32: "pause", 259: "reset", 55: "thrust", 56: "phase", 57: "reload"}
"""GLFW key codes of the keys in ``KEYS``: Space, Backspace, 7, 8, 9."""


def press_key(session: Session, keycode: int) -> bool:
    """A GLFW key code from the viewer's key callback, passed on to the session if it is one of
    ``KEYS`` (MuJoCo's viewer handles the others itself); True if it was."""
    action = _GLFW_KEYS.get(keycode)
    if action is not None:
        session.press(action)
    return action is not None


def run_desktop(session: Session, seconds: float | None) -> None:
    """MuJoCo's passive viewer on a display copy of the model, reopened when the files change.

    The viewer draws its own copy, to which our state is copied each frame: a reset keeps the
    window, and the viewer's thread never touches the data we step.
    """
    keys: queue.SimpleQueue[int] = queue.SimpleQueue()  # the callback runs on the viewer thread
    end = None if seconds is None else time.monotonic() + seconds
    sig = int(mujoco.mjtState.mjSTATE_INTEGRATION)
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
                    press_key(session, keys.get())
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
