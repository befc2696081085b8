"""Offscreen video of a mission: EGL frames through the robot's tracking camera, streamed to ffmpeg.

Frames are taken from inside the simulation through ``Simulation.run``'s ``on_sample`` hook
(a ``VideoRecorder`` is that hook): at each log sample (100 Hz) it takes a frame whenever the
simulated time has passed the next frame time, so a frame lags its ideal time by less than one
sample (10 ms). Taking a frame is copying the pose; a render thread draws it (MuJoCo's renderer
releases the GIL, so the simulation steps on meanwhile) and sends it to ffmpeg
(``mediapy.VideoWriter``, the ffmpeg binary of ``imageio-ffmpeg``) at once, so memory stays flat
and ffmpeg encodes beside the renderer. The file is written under a temporary name beside the
target and renamed only when the video is complete: an interrupted render leaves nothing behind.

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

import os
import sys

# Headless rendering: MuJoCo picks its GL backend when it is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

import copy  # noqa: E402
import math  # noqa: E402
import tempfile  # noqa: E402
from dataclasses import dataclass, field, replace  # noqa: E402
from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from rhex_mj.errors import RhexError  # noqa: E402
from rhex_mj.paths import RENDERS_DIR  # noqa: E402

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


def default_video_path(mission: str) -> Path:
    return RENDERS_DIR / f"{mission}.mp4"


def video_codec(path: str | Path) -> str:
    """The codec for a video file name, or a one-line error naming the endings we write."""
    suffix = Path(path).suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise RhexError(f"cannot write video {path}: the name must end in "
                        f"{' or '.join(VIDEO_SUFFIXES)}")
    return VIDEO_SUFFIXES[suffix]


def _gl_backend_check() -> None:
    """A clear line instead of a GLFW crash when mujoco was imported before MUJOCO_GL was set."""
    from mujoco.rendering.classic import gl_context

    chosen = getattr(gl_context, "_MUJOCO_GL", "egl")
    if chosen in ("", "glfw", "enable", "enabled", "on", "true", "1") and not os.environ.get("DISPLAY"):
        raise RhexError("offscreen rendering needs MUJOCO_GL=egl before mujoco is imported: "
                        "import rhex_mj.media.video first or run with MUJOCO_GL=egl")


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
    """The flight phase's name, from the first controller that has a ``phase`` (the pilot).

    A phase may be a name, an enum, or an index into the ``PHASES`` tuple of the controller's
    module (``rhex_mj.pilot``'s way); a ``phase_name`` attribute wins over all three.
    """
    for c in getattr(sim, "controllers", ()):
        name = getattr(c, "phase_name", None)
        if isinstance(name, str):
            return name
        phase = getattr(c, "phase", None)
        if phase is None:
            continue
        if isinstance(phase, str):
            return phase
        if hasattr(phase, "name"):
            return str(phase.name).lower()
        names = getattr(sys.modules.get(type(c).__module__), "PHASES", None)
        if isinstance(phase, int) and names and 0 <= phase < len(names):
            return str(names[phase])
        return str(phase)
    return None


def caption_of(sim) -> str:
    """``t 12.30 s   x 4.20 m   z 7.90 m   climb   throttle 62 % (38.1 N)``: at a glance."""
    pos = sim.body_pos()
    parts = [f"t {sim.time:.2f} s", f"x {pos[0]:.2f} m", f"z {pos[2]:.2f} m"]
    phase = phase_of(sim)
    if phase:
        parts.append(phase)
    forces = sim.forces
    if len(forces.throttle):
        throttle = float(np.clip(forces.throttle, 0.0, 1.0).mean())
        parts.append(f"throttle {100 * throttle:3.0f} % ({forces.thrust_n:.1f} N)")
    return "   ".join(parts)


class Captioner:
    """Draws one line of text into the top strip of a frame (only the strip goes through PIL)."""

    def __init__(self, width: int, height: int):
        from PIL import ImageFont

        self.size = max(10, round(height / 24))
        self.strip = min(height, round(self.size * 1.8))
        self.margin = max(4, self.size // 2)
        self.font = ImageFont.load_default(size=self.size)

    def __call__(self, frame: np.ndarray, text: str) -> np.ndarray:
        from PIL import Image, ImageDraw

        strip = Image.fromarray(frame[: self.strip])
        ImageDraw.Draw(strip).text((self.margin, (self.strip - self.size) // 2), text,
                                   font=self.font, fill=(255, 255, 255),
                                   stroke_width=max(1, self.size // 8), stroke_fill=(0, 0, 0))
        frame[: self.strip] = np.asarray(strip)
        return frame


class FrameRenderer:
    """A ``mujoco.Renderer`` for one model at fixed settings; ``render(sim)`` gives an RGB frame.

    The renderer works on a copy of the model whose visual settings are changed (offscreen buffer
    big enough for the frame, multisampling); shadows and reflections are scene flags. Render
    only reads geometry from the model, so the copy draws the simulated data faithfully.
    """

    def __init__(self, model: mujoco.MjModel, settings: VideoSettings = VideoSettings(), *,
                 zoom: float = 1.0):
        _gl_backend_check()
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
        self._renderer = mujoco.Renderer(m, settings.height, settings.width)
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
    """Write a frame as PNG through a temporary name (no half-written file on failure)."""
    from PIL import Image

    path = Path(path)
    tmp = writable_temp(path, "image")
    try:
        Image.fromarray(frame).save(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def writable_temp(path: Path, what: str) -> Path:
    """An empty temporary file beside ``path`` (its folder made if missing), or a one-line error.

    Made before any simulating, so an unwritable place fails at once rather than after the run.
    """
    if path.is_dir():
        raise RhexError(f"cannot write {what} {path}: it is a folder")
    for parent in path.parents:  # the deepest part that exists must be a folder
        if parent.exists():
            if not parent.is_dir():
                raise RhexError(f"cannot write {what} {path}: {parent} is a file, not a folder")
            break
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".part{path.suffix}",
                                   dir=path.parent)
        os.close(fd)
    except OSError as exc:
        raise RhexError(f"cannot write {what} {path}: {exc.strerror or exc}") from None
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a video is for sharing
    return Path(tmp)


# -- video --------------------------------------------------------------------------------------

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


@dataclass(frozen=True)
class _Shot:
    """What a frame needs from the simulation at its time: the pose and the caption."""

    model: mujoco.MjModel
    qpos: np.ndarray
    mocap_pos: np.ndarray
    mocap_quat: np.ndarray
    caption: str | None
    copies: int  # frames it fills (more than one only if samples are sparser than frames)


class VideoRecorder:
    """The ``on_sample`` hook that films a run into a video file; use it as a context manager.

    >>> with VideoRecorder("renders/ground.mp4") as video:
    ...     run_mission("ground", seconds=2, on_sample=video)

    At a frame's time the hook only copies the pose (qpos, mocap) and the caption; a render
    thread poses its own ``MjData``, renders and feeds ffmpeg, so the simulation steps on while
    the frame is drawn (MuJoCo's renderer releases the GIL). On leaving the block normally the
    video is finished and renamed into place; on an exception (Ctrl-C included) ffmpeg is
    stopped and the temporary file deleted. An error in the render thread (a missing camera, a
    dying encoder) is raised in the simulating thread at its next sample or at the end.
    """

    QUEUE = 8  # frames in flight: bounds memory, lets the simulation run a little ahead

    def __init__(self, path: str | Path, settings: VideoSettings = VideoSettings(), *,
                 seconds: float | None = None, progress: bool = False):
        self.path = Path(path)
        if self.path.is_dir():
            raise RhexError(f"cannot write video {self.path}: it is a folder")
        self.codec = video_codec(self.path)
        self.settings = settings.check(self.codec)
        self.seconds = seconds
        self.progress = progress
        self.frames = 0          # frames handed to the render thread
        self.frames_written = 0  # frames sent to ffmpeg
        self._writer = None
        self._tmp: Path | None = None
        self._bar = None
        self._t0: float | None = None
        self._queue = None
        self._thread = None
        self._error: BaseException | None = None
        self._stop = False

    # The file: opened (and its folder checked) before anything is simulated.
    def __enter__(self) -> "VideoRecorder":
        import imageio_ffmpeg
        import mediapy

        self._tmp = writable_temp(self.path, "video")
        try:
            mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
            s = self.settings
            # H.264 at qp 20 (mediapy's choice at 640x480): sharp, ~3.5 MB for 30 s of this scene.
            # Preset superfast: measured here (300 frames, 640x480) 4 ms of CPU a frame and 14%
            # bigger than the default medium's 19 ms (veryfast: 7 ms, +6%; ultrafast: 2.5 ms,
            # twice the size). The encoder shares two cores with the renderer: CPU is the cost.
            kwargs = {"qp": 20, "ffmpeg_args": "-preset superfast"} if self.codec == "h264" else {}
            self._writer = mediapy.VideoWriter(self._tmp, (s.height, s.width), codec=self.codec,
                                               fps=s.fps, **kwargs)
            self._writer.__enter__()
            if self.progress:
                from tqdm import tqdm

                total = self.expected_frames(self.seconds) if self.seconds else None
                self._bar = tqdm(total=total, unit="frame", desc=f"video {self.path.name}",
                                 leave=False, file=sys.stderr)
        except BaseException:
            self._abort()
            raise
        return self

    def expected_frames(self, seconds: float) -> int:
        """Frames a run of ``seconds`` gives at most: one at t = 0, then one every 1/fps to the end."""
        return int(math.floor(seconds * self.settings.fps + 1e-9)) + 1

    def __call__(self, sim) -> None:
        """Hand over every frame whose time the simulation has reached (the ``on_sample`` hook)."""
        if self._t0 is None:
            self._t0 = sim.time
        # Frame k belongs at t0 + k/fps; 1e-9 absorbs the float error of step * dt.
        elapsed = sim.time - self._t0 + 1e-9
        copies = 0
        while elapsed >= (self.frames + copies) / self.settings.fps:
            copies += 1
        if copies:
            d = sim.data
            caption = caption_of(sim) if self.settings.caption else None
            self.film(sim.model, d.qpos, caption, copies, d.mocap_pos, d.mocap_quat)

    def film(self, model: mujoco.MjModel, qpos: np.ndarray, caption: str | None = None,
             copies: int = 1, mocap_pos: np.ndarray | None = None,
             mocap_quat: np.ndarray | None = None) -> None:
        """Queue ``copies`` frames of ``model`` posed at ``qpos`` (copied now), with a caption."""
        import queue
        import threading

        if self._writer is None:
            raise RuntimeError("VideoRecorder used outside its with-block")
        self._raise_worker_error()
        shot = _Shot(model, np.array(qpos), np.array(mocap_pos if mocap_pos is not None
                                                     else model.body_pos[:0]),
                     np.array(mocap_quat if mocap_quat is not None else model.body_quat[:0]),
                     caption, copies)
        if self._thread is None:
            self._queue = queue.Queue(self.QUEUE)
            self._thread = threading.Thread(target=self._work, name="rhex-render", daemon=True)
            self._thread.start()
        while True:  # wait for room, but never on a render thread that has stopped
            try:
                self._queue.put(shot, timeout=0.2)
                break
            except queue.Full:
                self._raise_worker_error()
                if not self._thread.is_alive():
                    raise RuntimeError("the render thread stopped") from None
        self.frames += copies
        if self._bar is not None:
            self._bar.update(copies)

    # -- the render thread ------------------------------------------------------------------
    def _work(self) -> None:
        """Render queued shots and send them to ffmpeg, until the end mark (None) or a stop."""
        renderer, model, data = None, None, None
        try:
            while not self._stop:
                shot = self._queue.get()
                if shot is None or self._stop:
                    break
                if shot.model is not model:
                    if renderer is not None:
                        renderer.close()
                    model, data = shot.model, mujoco.MjData(shot.model)
                    renderer = FrameRenderer(model, self.settings)
                pose(model, data, shot.qpos, shot.mocap_pos, shot.mocap_quat)
                frame = renderer.render_data(data, shot.caption)
                for _ in range(shot.copies):
                    try:
                        self._writer.add_image(frame)
                    except (OSError, RuntimeError) as exc:
                        raise self._encoder_error(exc) from None
                    self.frames_written += 1
        except BaseException as exc:  # handed to the simulating thread
            self._error = exc
        finally:
            if renderer is not None:
                renderer.close()  # in the thread whose GL context it is

    def _raise_worker_error(self) -> None:
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    def _finish_worker(self) -> None:
        """Let the render thread draw what is queued, then wait for it."""
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join()
            self._thread = None
        self._raise_worker_error()

    def _encoder_error(self, exc: BaseException) -> BaseException:
        """What to raise when ffmpeg went away: Ctrl-C reaches ffmpeg too (same process group),
        and it exits before Python notices; anything else is ffmpeg's own complaint."""
        proc = getattr(self._writer, "_proc", None)
        code = proc.wait() if proc is not None else None
        if code in (255, -2):  # ffmpeg's exit on SIGINT, or killed by it
            return KeyboardInterrupt()
        lines = str(exc).strip().splitlines()
        return RhexError(f"the video encoder stopped writing {self.path}: "
                         f"{lines[-1] if lines else type(exc).__name__}")

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            self._abort()
            return
        try:
            self._finish_worker()
            if self.frames == 0:
                raise RhexError(f"no frames for {self.path}: the run was too short to film")
            self._close_bar()
            try:
                self._writer.close()
            except (OSError, RuntimeError) as exc:
                raise self._encoder_error(exc) from None
            self._writer = None
            try:
                os.replace(self._tmp, self.path)
            except OSError as exc:
                raise RhexError(f"cannot write video {self.path}: {exc.strerror or exc}") from None
            self._tmp = None
        except BaseException:
            self._abort()
            raise

    def _close_bar(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def _abort(self) -> None:
        """Stop ffmpeg and the render thread without finishing the file and delete the temporary
        file, first of all (a second Ctrl-C is held off meanwhile, so it cannot cut this short)."""
        import queue
        import signal
        import threading

        main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            self._stop = True
            writer, self._writer = self._writer, None
            proc = getattr(writer, "_proc", None)
            if proc is not None and proc.poll() is None:
                proc.kill()  # a render thread blocked writing to it gets EPIPE at once
            if self._tmp is not None:
                self._tmp.unlink(missing_ok=True)
                self._tmp = None
            if self._thread is not None:
                while True:  # make room for the end mark, then wait for the thread
                    try:
                        self._queue.put_nowait(None)
                        break
                    except queue.Full:
                        try:
                            self._queue.get_nowait()
                        except queue.Empty:
                            pass
                self._thread.join(timeout=10)
                self._thread = None
            self._error = None
            if writer is not None:
                try:
                    writer.close()
                except Exception:  # ffmpeg was killed or had failed: its complaint is expected
                    pass
            self._close_bar()
        finally:
            if main:
                signal.signal(signal.SIGINT, previous)


def recorder_for_cli(mission: str, path: str | Path | None, *, width: int, height: int,
                     fps: float, seconds: float | None, progress: bool,
                     camera: str = "side") -> VideoRecorder:
    """The ``--video`` option's recorder; the progress bar's total comes from the mission file."""
    from rhex_mj.missions.config import MissionConfig

    if seconds is None:
        seconds = MissionConfig.load(mission).number("mission.seconds", positive=True)
    settings = VideoSettings(width=width, height=height, fps=fps, camera=camera)
    return VideoRecorder(path if path is not None else default_video_path(mission), settings,
                         seconds=seconds, progress=progress)


def record_mission(name: str, path: str | Path | None = None, overrides=None, *,
                   settings: VideoSettings = VideoSettings(), seconds: float | None = None,
                   progress: bool = False):
    """Run a mission while filming it: (summary, log, sim), the video at ``path``."""
    from rhex_mj.missions.config import MissionConfig
    from rhex_mj.missions.registry import run_mission

    path = Path(path) if path is not None else default_video_path(name)
    if seconds is None:
        seconds = MissionConfig.load(name, overrides).number("mission.seconds", positive=True)
    with VideoRecorder(path, settings, seconds=seconds, progress=progress) as video:
        result = run_mission(name, overrides, seconds=seconds, on_sample=video)
    return result


STILL = VideoSettings(width=1280, height=720, quality=QUALITY, caption=False)
"""A README picture: bigger, full quality (about 0.3 s a frame here, which a still can afford)."""


def still(sim, path: str | Path, settings: VideoSettings = STILL, *, zoom: float = 1.0) -> Path:
    """A PNG of the simulation now through the video camera, ``zoom`` times closer."""
    with FrameRenderer(sim.model, settings.check("png"), zoom=zoom) as r:
        return save_png(path, r.render_data(sim.data))


def render_benchmark(mission: str = "wall", seconds: float | None = None, repeat: int = 1) -> dict:
    """``mission --video`` end to end against the renderer and encoder alone (rhex_mj.bench_render)."""
    from rhex_mj.bench_render import render_benchmark as benchmark

    return benchmark(mission, seconds, repeat)


# -- the committed renders ---------------------------------------------------------------------

CLIP_SECONDS = {"ground": 10.0}
"""Clip length for renders/ where a whole mission would be long to watch (the rest: the whole)."""
CLIP_CAMERA = {"pond": CHASE}
"""The pond from the ``side`` camera is sky and mud while the robot flies 3 m up: chase it."""
GIFS = {"wall": VideoSettings(width=320, height=240, fps=10)}
"""GIFs for the README, which shows a GIF inline but only links an MP4 (~1.7 MB for the wall)."""


def make_renders(out: str | Path = RENDERS_DIR, missions=None, *, progress: bool = False) -> list[Path]:
    """Regenerate ``renders/``: a clip of each mission and ``rhex.png`` (the README's picture)."""
    from rhex_mj.missions.registry import MISSIONS, build_mission

    out = Path(out)
    written = []
    for name in missions or MISSIONS:
        record_mission(name, out / f"{name}.mp4", seconds=CLIP_SECONDS.get(name),
                       settings=VideoSettings(camera=CLIP_CAMERA.get(name, "side")),
                       progress=progress)
        written.append(out / f"{name}.mp4")
        if name in GIFS:
            record_mission(name, out / f"{name}.gif", seconds=CLIP_SECONDS.get(name),
                           settings=replace(GIFS[name], camera=CLIP_CAMERA.get(name, "side")),
                           progress=progress)
            written.append(out / f"{name}.gif")
    # The picture: mid-stride on the flat, three tripods' worth of walking in, a close side view.
    sim = build_mission("ground")
    sim.advance(round(STILL_AT_S / sim.dt))
    written.append(still(sim, out / "rhex.png", zoom=STILL_ZOOM))
    return written


STILL_AT_S = 2.74
STILL_ZOOM = 4.0


def main(argv=None) -> int:
    from rhex_mj.errors import ArgumentParser
    from rhex_mj.missions.registry import MISSIONS

    p = ArgumentParser(prog="python -m rhex_mj.render",
                       description="Regenerate the committed renders: a clip of each mission "
                                   "and rhex.png (for videos of one run: mission --video).")
    p.add_argument("missions", nargs="*", help=f"which clips (default: all of {', '.join(MISSIONS)})")
    p.add_argument("--out", type=Path, default=RENDERS_DIR, help="folder (default renders/)")
    args = p.parse_args(argv)
    for name in args.missions:
        if name not in MISSIONS:
            raise RhexError(f"unknown mission {name!r} (choose from {', '.join(MISSIONS)})")
    for path in make_renders(args.out, args.missions or None, progress=sys.stderr.isatty()):
        print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    from rhex_mj.errors import run_cli

    sys.exit(run_cli(main))
