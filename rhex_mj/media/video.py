"""Offscreen video of a run: frames through the robot's tracking camera, streamed to ffmpeg.

Frames are taken from inside the simulation through ``Simulation.run``'s ``on_sample`` hook
(a ``VideoRecorder`` is that hook): at each log sample (100 Hz) it takes a frame whenever the
simulated time has passed the next frame time, so a frame lags its ideal time by less than one
sample (10 ms). Taking a frame is copying the pose; a render thread draws it (MuJoCo's renderer
releases the GIL, so the simulation steps on meanwhile) and sends it to ffmpeg
(``mediapy.VideoWriter``, the ffmpeg binary of ``imageio-ffmpeg``) at once, so memory stays flat
and ffmpeg encodes beside the renderer. The file is written under a temporary name beside the
target and renamed only when the video is complete: an interrupted render (Ctrl-C, or SIGTERM
and SIGHUP under ``errors.run_cli``) or a failed one leaves nothing behind.

This module only takes frames; running the mission is the caller's (``rhex_mj.mission
--video``, ``rhex_mj.render``). The renderer, the settings and the caption are in
``rhex_mj.media.frames`` (re-exported here).
"""

from __future__ import annotations

import math
import os
import queue
import signal
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from rhex_mj.errors import RhexError, signals_held
from rhex_mj.media.frames import (  # noqa: F401 - re-exported: the video's vocabulary
    CHASE, CHASE_DISTANCE_M, CHASE_ELEVATION_DEG, FAST, MAX_FPS, MAX_SIDE_PX, QUALITY, STILL,
    VIDEO_SUFFIXES, Captioner, FrameRenderer, Quality, VideoSettings, caption_of, chase_camera,
    offscreen_renderer, phase_of, pose, save_png, still, video_codec)
from rhex_mj.output import check_output_file, temp_beside

ENCODER_STOPPED_BY_SIGNAL = {255, -int(signal.SIGINT), -int(signal.SIGTERM), -int(signal.SIGHUP)}
"""ffmpeg's exit when a signal reached it first (255 is its own exit on SIGINT/SIGTERM; a
negative code is death by that signal): the user stopped the run, ffmpeg did not fail."""


def _disk_full(path: Path) -> bool:
    """Whether the file system ``path`` is on has no room left for a user."""
    try:
        st = os.statvfs(path.parent)
    except OSError:
        return False
    return st.f_bavail == 0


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
    ...     sim.run(2.0, on_sample=video)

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
        check_output_file(self.path, "video")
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

        self._tmp = temp_beside(self.path, "video")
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
        and it exits before Python notices; anything else is ffmpeg's own complaint (its last
        line, or that the disk is full: a broken pipe says only that ffmpeg is gone)."""
        proc = getattr(self._writer, "_proc", None)
        code = proc.wait() if proc is not None else None
        if code in ENCODER_STOPPED_BY_SIGNAL:  # the signal that stopped ffmpeg stops us next
            return KeyboardInterrupt()
        text = str(exc)
        stderr = getattr(proc, "stderr", None)
        if isinstance(exc, OSError) and stderr is not None:
            try:
                text = stderr.read().decode("utf-8", errors="replace") or text
            except (OSError, ValueError):
                pass
        lines = [line.strip() for line in text.strip().splitlines() if line.strip()]
        reason = lines[-1] if lines else type(exc).__name__
        if any("No space left on device" in line for line in lines) or _disk_full(self.path):
            reason = "No space left on device"
        return RhexError(f"the video encoder stopped writing {self.path}: {reason}")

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
        file, first of all (a second Ctrl-C, SIGTERM or SIGHUP is held off meanwhile, so it
        cannot cut this short)."""
        with signals_held():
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
