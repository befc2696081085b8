"""The step loop: MuJoCo physics, our forces, event-driven controllers, logging, health checks.

One loop serves every command (missions, flight tests, sweeps, the viewer). MuJoCo steps in
chunks of ``mj_step(m, d, nstep=n)``: Python runs only where something must happen (a
controller's event, a log sample), so a walk costs little more than MuJoCo's own stepping.

A controller is any object with ``next_event(step) -> int | None`` (the next step at which it
wants to run, or None) and ``update(sim, step)``. Each log sample also checks the state: a NaN
or a MuJoCo warning stops the run with a ``DivergenceError`` saying when and what.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from rhex_mj.errors import DivergenceError
from rhex_mj.physics.forces import ForceModel, installed
from rhex_mj.physics.model import RobotIndex

LOG_COLUMNS = ("t", "x", "z", "pitch_deg", "yaw_deg", "vx", "vz", "thrust_n", "drag_n",
               "ground_contact")
"""The base columns of every log (SI units; x, z: world position of the body centre)."""

_WARNING_WORDS = {
    "mjWARN_BADQACC": "NaN or huge acceleration",
    "mjWARN_BADQVEL": "NaN or huge velocity",
    "mjWARN_BADQPOS": "NaN or huge position",
    "mjWARN_BADCTRL": "NaN or huge control",
    "mjWARN_CONTACTFULL": "contact buffer full",
    "mjWARN_CNSTRFULL": "constraint buffer full",
    "mjWARN_INERTIA": "bad inertia",
}
_WARNINGS = [(int(getattr(mujoco.mjtWarning, name)), name)
             for name in dir(mujoco.mjtWarning) if name.startswith("mjWARN_")]


@dataclass
class Log:
    """A time series sampled at a fixed rate: ``columns`` and a 2-D array ``rows``."""

    columns: tuple[str, ...]
    rows: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.rows[:, self.columns.index(name)]

    def __len__(self) -> int:
        return len(self.rows)

    def write_csv(self, path) -> None:
        """Write as CSV with a header line (to a temporary name first, then renamed)."""
        from rhex_mj.output import atomic_write_text

        lines = [",".join(self.columns)]
        lines += [",".join(f"{v:.6g}" for v in row) for row in self.rows]
        atomic_write_text(path, "\n".join(lines) + "\n")


class Simulation:
    """A compiled model, its data, the added forces and the controllers that drive it."""

    def __init__(self, model: mujoco.MjModel, forces: ForceModel | None = None,
                 controllers: Sequence = (), log_hz: float = 100.0, keyframe: str | None = "stand",
                 extra_columns: Sequence[tuple[str, Callable[[], float]]] = (),
                 start_x_m: float = 0.0, start_dz_m: float = 0.0):
        self.model = model
        self.data = mujoco.MjData(model)
        self.index = RobotIndex.of(model)
        self.forces = forces or ForceModel(model)
        if self.forces.model is not model:
            raise ValueError("the ForceModel was made for another model")
        self.controllers = list(controllers)
        self.dt = float(model.opt.timestep)
        self.log_every = max(1, round(1.0 / (log_hz * self.dt)))
        self.keyframe = keyframe
        self.extra_columns = list(extra_columns)
        self.columns = LOG_COLUMNS + tuple(name for name, _ in self.extra_columns)
        self.start_x_m, self.start_dz_m = start_x_m, start_dz_m
        self.reset()

    # -- state -----------------------------------------------------------------------------
    def reset(self) -> None:
        m, d = self.model, self.data
        key = -1
        if self.keyframe is not None:
            key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, self.keyframe)
        if key >= 0:
            mujoco.mj_resetDataKeyframe(m, d, key)
        else:
            mujoco.mj_resetData(m, d)
        d.qpos[self.index.qpos_x] += self.start_x_m  # the keyframe, moved to the start
        d.qpos[self.index.qpos_z] += self.start_dz_m
        self.forces.throttle[:] = 0.0
        with installed(self.forces):
            mujoco.mj_forward(m, d)
        self.step = 0
        self._rows: list[tuple] = []
        self._warning_stats = [d.warning[i] for i, _ in _WARNINGS]  # views into d, read cheaply
        self._warned = [w.number for w in self._warning_stats]
        self._warned_total = sum(self._warned)

    @property
    def time(self) -> float:
        return self.step * self.dt

    def body_pos(self) -> np.ndarray:
        return self.data.xpos[self.index.torso]

    @property
    def pitch(self) -> float:
        """Body pitch, rad, nose up positive (SPEC §1)."""
        return float(self.data.qpos[self.index.qpos_pitch])

    @property
    def yaw(self) -> float:
        return float(self.data.qpos[self.index.qpos_yaw])

    # -- logging and health ----------------------------------------------------------------
    def sample(self) -> None:
        d, idx, f = self.data, self.index, self.forces
        pos = d.xpos[idx.torso]
        qpos, qvel = d.qpos, d.qvel
        row = (self.time, pos[0], pos[2], math.degrees(qpos[idx.qpos_pitch]),
               math.degrees(qpos[idx.qpos_yaw]), qvel[idx.dof_x], qvel[idx.dof_z],
               f.thrust_n, f.drag_n, 1.0 if f.ground_contact else 0.0)
        if self.extra_columns:
            row += tuple(fn() for _, fn in self.extra_columns)
        self._rows.append(row)

    def check_health(self, full: bool = True) -> None:
        """Raise ``DivergenceError`` on any new MuJoCo warning (MuJoCo itself flags NaN or huge
        values in the state, controls and accelerations) and, if ``full``, on NaN/Inf in the state."""
        d = self.data
        if sum(w.number for w in self._warning_stats) != self._warned_total:
            for k, (i, name) in enumerate(_WARNINGS):
                if self._warning_stats[k].number > self._warned[k]:
                    what = _WARNING_WORDS.get(name, name)
                    raise DivergenceError(
                        f"simulation diverged at t = {self.time:.3f} s: {what} (MuJoCo "
                        f"{name.replace('mjWARN_', '')}, index {d.warning[i].lastinfo}); "
                        "try a smaller timestep or gentler gains")
        if full and not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
            raise DivergenceError(f"simulation diverged at t = {self.time:.3f} s: NaN in the state")

    def log(self) -> Log:
        return Log(self.columns, np.array(self._rows, dtype=float).reshape(-1, len(self.columns)))

    # -- stepping ----------------------------------------------------------------------------
    def advance(self, n_steps: int, on_sample: Callable[["Simulation"], None] | None = None) -> None:
        """Step ``n_steps``, running controllers at their events and sampling the log."""
        m, d = self.model, self.data
        end = self.step + n_steps
        with installed(self.forces):
            while self.step < end:
                if self.step % self.log_every == 0:
                    self.check_health(full=False)
                    self.sample()
                    if on_sample is not None:
                        on_sample(self)
                for c in self.controllers:
                    nxt = c.next_event(self.step)
                    if nxt is not None and nxt <= self.step:
                        c.update(self, self.step)
                target = min(end, (self.step // self.log_every + 1) * self.log_every)
                for c in self.controllers:
                    nxt = c.next_event(self.step)
                    if nxt is not None and nxt < target:
                        target = max(nxt, self.step + 1)
                mujoco.mj_step(m, d, nstep=target - self.step)
                self.step = target
        self.check_health()

    def run(self, seconds: float, progress: bool = False,
            on_sample: Callable[["Simulation"], None] | None = None) -> Log:
        """Run for ``seconds`` of simulated time (plus the final sample) and return the log."""
        total = round(seconds / self.dt)
        if not progress:
            self.advance(total, on_sample)
        else:
            from tqdm import tqdm

            chunk = max(1, round(0.5 / self.dt))
            with tqdm(total=round(seconds, 3), unit="sim s", leave=False) as bar:
                done = 0
                while done < total:
                    n = min(chunk, total - done)
                    self.advance(n, on_sample)
                    done += n
                    bar.update(round(n * self.dt, 3))
        self.sample()
        return self.log()

