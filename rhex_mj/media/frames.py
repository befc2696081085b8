"""Frames of a simulation: MuJoCo's offscreen renderer at chosen settings, with a caption.

What a picture of a run needs and nothing that runs one: the video settings (size, rate,
camera, quality), a ``FrameRenderer`` that draws an ``MjData`` through a camera of the model (or
the ``chase`` camera), the caption line (time, position, phase, throttle), posing a data for a
recorded ``qpos``, and stills as PNG. ``rhex_mj.media.video`` streams these frames to ffmpeg.

Offscreen GL without an environment variable: MuJoCo picks its GL backend from ``MUJOCO_GL``
when it is first imported, and with the variable unset that is GLFW, which needs a display.
``offscreen_renderer`` then builds ``mujoco.Renderer`` on ``mujoco.egl.GLContext`` itself
(headless EGL), so no module has to set ``MUJOCO_GL`` before mujoco is imported; a backend
the user chose (``MUJOCO_GL=egl``, ``osmesa``, or GLFW with a display) is left as it is.

Quality, measured here (2-core CPU, Mesa llvmpipe, 640x480, render only): the model's own
settings (4x multisampling, shadows, reflections) cost about 105 ms a frame on a quiet machine
(140-280 ms with the cores shared); ``FAST`` (none of the three) about 13 ms (17-30 ms shared).
Alone, multisampling cost ~60 ms, shadows ~100 ms, reflections ~30 ms. ``FAST`` is the video
default: 900 frames (30 s at 30 fps) take ~12 s to render instead of ~95 s, and a side view of a
small robot loses little (edges are a little jagged). ``QUALITY`` is for stills
(``renders/rhex.png``). Both are applied to a copy of the model at run time; the XML on disk and
the simulated model are left alone. The caption costs ~0.8 ms a frame (PIL, top strip only).
"""

from __future__ import annotations

import copy
import math
import os
import threading
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from mujoco.rendering.classic import gl_context

from rhex_mj.errors import RhexError
from rhex_mj.output import atomic_save

VIDEO_SUFFIXES = {".mp4": "h264", ".gif": "gif"}
"""File name ending -> ffmpeg codec. MP4 is H.264 (yuv420p, plays everywhere); GIF for READMEs."""

MAX_FPS = 100.0
"""Frames come from the log samples (100 Hz): a higher frame rate would only repeat frames."""

MAX_SIDE_PX = 4096


@dataclass(frozen=True)
class Quality:
    """Renderer settings that trade time for looks (see the module docstring for the costs)."""

    multisamples: int = 0      # MSAA samples of the offscreen buffer (model default: 4)
    shadows: bool = False
    reflections: bool = False


FAST = Quality()
QUALITY = Quality(multisamples=4, shadows=True, reflections=True)


@dataclass(frozen=True)
class VideoSettings:
    """What a video looks like: size, frame rate, camera, quality, caption."""

    width: int = 640
    height: int = 480
    fps: float = 30.0
    camera: str = "side"
    quality: Quality = field(default=FAST)
    caption: bool = True

    def check(self, codec: str = "h264") -> "VideoSettings":
        """Raise a one-line ``RhexError`` for a size or rate the renderer or encoder refuses."""
        for name, value in (("width", self.width), ("height", self.height)):
            if not isinstance(value, int) or not 16 <= value <= MAX_SIDE_PX:
                raise RhexError(f"video {name} must be a whole number from 16 to {MAX_SIDE_PX} "
                                f"pixels (got {value})")
            if codec == "h264" and value % 2:
                raise RhexError(f"video {name} must be even for H.264 (got {value})")
        if not (math.isfinite(self.fps) and 0 < self.fps <= MAX_FPS):
            raise RhexError(f"video fps must be above 0 and at most {MAX_FPS:g}, the log rate "
                            f"frames are taken at (got {self.fps:g})")
        return self


def video_codec(path: str | Path) -> str:
    """The codec for a video file name, or a one-line error naming the endings we write."""
    suffix = Path(path).suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise RhexError(f"cannot write video {path}: the name must end in "
                        f"{' or '.join(VIDEO_SUFFIXES)}")
    return VIDEO_SUFFIXES[suffix]


_DISPLAY_BACKENDS = ("", "glfw", "enable", "enabled", "on", "true", "1")
_GL_LOCK = threading.Lock()


def offscreen_context_class():
    """The GL context class for offscreen frames: None to keep the one MuJoCo chose at import
    (the user's ``MUJOCO_GL``, or GLFW with a display), else headless EGL."""
    chosen = getattr(gl_context, "_MUJOCO_GL", "")
    if chosen not in _DISPLAY_BACKENDS or os.environ.get("DISPLAY") or os.environ.get(
            "WAYLAND_DISPLAY"):
        return None
    try:
        from mujoco.egl import GLContext  # sets PYOPENGL_PLATFORM=egl if unset, as EGL needs
    except Exception as exc:  # noqa: BLE001 - no libEGL, or PyOpenGL set to another platform
        raise RhexError(f"offscreen rendering needs EGL, which did not load ({exc}); run with "
                        "MUJOCO_GL=osmesa, or where there is a display") from None
    return GLContext


def offscreen_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """``mujoco.Renderer(model, height, width)`` on an offscreen GL context (see the module
    docstring): MuJoCo's renderer takes its context class from ``gl_context.GLContext``, which
    is swapped for EGL while this one is made (under a lock: render threads make renderers)."""
    context = offscreen_context_class()
    if context is None:
        return mujoco.Renderer(model, height, width)
    with _GL_LOCK:
        chosen = gl_context.GLContext
        gl_context.GLContext = context
        try:
            return mujoco.Renderer(model, height, width)
        finally:
            gl_context.GLContext = chosen


CHASE = "chase"
"""MuJoCo's own tracking camera, farther out than the robot's ``side`` camera and looking down:
the robot is smaller, but the water or ground under it stays in view when it flies high."""
CHASE_DISTANCE_M = 4.5
CHASE_ELEVATION_DEG = -30.0  # measured: over mid-pond 3 m up, water fills ~8% of the frame


def chase_camera(model: mujoco.MjModel, body: str = "torso") -> mujoco.MjvCamera:
    """A tracking camera on ``body`` from the side (looking along +y, x to the right)."""
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    cam.trackbodyid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    if cam.trackbodyid < 0:
        raise RhexError(f"the chase camera follows body {body!r}, which is not in the model")
    cam.distance, cam.azimuth, cam.elevation = CHASE_DISTANCE_M, 90.0, CHASE_ELEVATION_DEG
    return cam


# -- frames -------------------------------------------------------------------------------------

def phase_of(sim) -> str | None:
    """The flight phase's name, from the first controller that has one (the pilot).

    A ``phase_name`` string wins; else the ``phase``: an enum with a ``label`` (the pilot's
    ``Phase``), a string, or any enum (its name in lower case)."""
    for c in getattr(sim, "controllers", ()):
        name = getattr(c, "phase_name", None)
        if isinstance(name, str):
            return name
        phase = getattr(c, "phase", None)
        if phase is None:
            continue
        label = getattr(phase, "label", None)
        if isinstance(label, str):
            return label
        if isinstance(phase, str):
            return phase
        if hasattr(phase, "name"):
            return str(phase.name).lower()
        return str(phase)
    return None


DECISION_SHOWN_S = 4.0
"""A planner's decision stays in the caption this long after it was made."""


def decision_of(sim) -> str | None:
    """The course planner's latest decision in words ("gap 0.80 m 1.1 m ahead: fly (about 4 %
    charge)") while it is under ``DECISION_SHOWN_S`` old, else None; None for a mission whose
    controller makes no decisions (read from ``sim.mission.sequence.decisions``)."""
    sequence = getattr(getattr(sim, "mission", None), "sequence", None)
    for decision in reversed(getattr(sequence, "decisions", None) or ()):
        if decision.t_s <= sim.time + 1e-9:
            return decision.text if sim.time - decision.t_s <= DECISION_SHOWN_S else None
    return None


def caption_of(sim) -> str:
    """``t 12.30 s   x 4.20 m   z 7.90 m   climb   throttle 62 % (38.1 N)``: at a glance; on a
    course a second line says the planner's latest decision (``decision_of``)."""
    pos = sim.body_pos()
    parts = [f"t {sim.time:.2f} s", f"x {pos[0]:.2f} m", f"z {pos[2]:.2f} m"]
    phase = phase_of(sim)
    if phase:
        parts.append(phase)
    forces = sim.forces
    if len(forces.throttle):
        throttle = float(np.clip(forces.throttle, 0.0, 1.0).mean())
        parts.append(f"throttle {100 * throttle:3.0f} % ({forces.thrust_n:.1f} N)")
    decision = decision_of(sim)
    return "   ".join(parts) + (f"\n{decision}" if decision else "")


class Captioner:
    """Draws one line of text into the top strip of a frame (only the strip goes through PIL)."""

    def __init__(self, width: int, height: int):
        from PIL import ImageFont

        self.size = max(10, round(height / 24))
        self.strip = min(height, round(self.size * 1.8))
        self.margin = max(4, self.size // 2)
        self.font = ImageFont.load_default(size=self.size)

    def __call__(self, frame: np.ndarray, text: str) -> np.ndarray:
        """Draw ``text`` over the frame's top strip: ``self.strip`` rows a line."""
        from PIL import Image, ImageDraw

        lines = text.split("\n")
        rows = min(frame.shape[0], self.strip * len(lines))
        strip = Image.fromarray(frame[:rows])
        draw = ImageDraw.Draw(strip)
        for i, line in enumerate(lines):
            draw.text((self.margin, i * self.strip + (self.strip - self.size) // 2), line,
                      font=self.font, fill=(255, 255, 255),
                      stroke_width=max(1, self.size // 8), stroke_fill=(0, 0, 0))
        frame[:rows] = np.asarray(strip)
        return frame


class FrameRenderer:
    """A ``mujoco.Renderer`` for one model at fixed settings; ``render(sim)`` gives an RGB frame.

    The renderer works on a copy of the model whose visual settings are changed (offscreen buffer
    big enough for the frame, multisampling); shadows and reflections are scene flags. Render
    only reads geometry from the model, so the copy draws the simulated data faithfully.
    """

    def __init__(self, model: mujoco.MjModel, settings: VideoSettings = VideoSettings(), *,
                 zoom: float = 1.0):
        self.settings = settings
        m = copy.copy(model)
        g = m.vis.global_
        g.offwidth = max(int(g.offwidth), settings.width)
        g.offheight = max(int(g.offheight), settings.height)
        m.vis.quality.offsamples = settings.quality.multisamples
        self._model = m
        cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, settings.camera)
        if cam >= 0:
            self._camera: str | mujoco.MjvCamera = settings.camera
            fovy = m.cam_fovy[cam:cam + 1]
        elif settings.camera == CHASE:
            self._camera = chase_camera(m)
            fovy = m.vis.global_.fovy  # free and tracking cameras share the model's fovy
        else:
            cams = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(m.ncam)]
            raise RhexError(f"no camera {settings.camera!r} in the model (cameras: "
                            f"{', '.join([c for c in cams if c] + [CHASE])})")
        if zoom != 1.0:  # a longer lens on the same camera: same viewpoint, narrower view
            half = math.radians(float(np.asarray(fovy).flat[0])) / 2
            narrow = math.degrees(2 * math.atan(math.tan(half) / zoom))
            if cam >= 0:
                m.cam_fovy[cam] = narrow
            else:
                m.vis.global_.fovy = narrow
        self._renderer = offscreen_renderer(m, settings.height, settings.width)
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = settings.quality.shadows
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = settings.quality.reflections
        self._caption = Captioner(settings.width, settings.height) if settings.caption else None

    def render(self, sim, caption: str | None = None) -> np.ndarray:
        """The frame of ``sim.data`` now, with ``caption`` (default: time, phase, throttle)."""
        return self.render_data(sim.data, caption_of(sim) if caption is None and self._caption
                                else caption)

    def render_data(self, data: mujoco.MjData, caption: str | None = None) -> np.ndarray:
        self._renderer.update_scene(data, self._camera)
        frame = self._renderer.render()
        if caption and self._caption is not None:
            self._caption(frame, caption)
        return frame

    def geom_pixels(self, data: mujoco.MjData) -> dict[str, int]:
        """How many pixels each named geom covers in the frame (what the camera shows)."""
        r = self._renderer
        r.enable_segmentation_rendering()
        try:
            r.update_scene(data, self._camera)
            seg = r.render()
        finally:
            r.disable_segmentation_rendering()
        ids, counts = np.unique(seg[..., 0][seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM], return_counts=True)
        m = self._model
        return {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(i)) or f"geom {i}": int(c)
                for i, c in zip(ids, counts)}

    def close(self) -> None:
        self._renderer.close()

    def __enter__(self) -> "FrameRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def save_png(path: str | Path, frame: np.ndarray) -> Path:
    """Write a frame as PNG, whole or not at all (``rhex_mj.output.atomic_save``)."""
    from PIL import Image

    return atomic_save(path, lambda tmp: Image.fromarray(frame).save(tmp, format="PNG"), "image")


def pose(model: mujoco.MjModel, data: mujoco.MjData, qpos: np.ndarray,
         mocap_pos: np.ndarray | None = None, mocap_quat: np.ndarray | None = None) -> None:
    """Put ``data`` in the pose ``qpos`` for drawing: what a picture needs of the state (body,
    geom and camera poses, centres of mass for tracking cameras), none of the dynamics."""
    data.qpos[:] = qpos
    if model.nmocap:
        data.mocap_pos[:] = mocap_pos
        data.mocap_quat[:] = mocap_quat
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    mujoco.mj_camlight(model, data)
    if model.ntendon:
        mujoco.mj_tendon(model, data)


STILL = VideoSettings(width=1280, height=720, quality=QUALITY, caption=False)
"""A README picture: bigger, full quality (about 0.3 s a frame here, which a still can afford)."""


def still(sim, path: str | Path, settings: VideoSettings = STILL, *, zoom: float = 1.0) -> Path:
    """A PNG of the simulation now through the video camera, ``zoom`` times closer."""
    with FrameRenderer(sim.model, settings.check("png"), zoom=zoom) as r:
        return save_png(path, r.render_data(sim.data))
