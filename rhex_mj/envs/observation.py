"""What a policy sees: the XML's sensors, plus the few things they cannot measure, in a finite box.

The observation is one float64 vector. Its first part is ``data.sensordata`` in the XML's order
(``assets/rhex.xml``'s ``<sensor>`` block), each sensor made finite:

- ``framepos`` (body centre, world): inside the **arena** (``Arena``: the mission's world, a box
  the episode ends on leaving), so the bounds are the arena's;
- ``framequat``: unit quaternion components, [-1, 1];
- ``framelinvel``: +-``speed_bound`` (the speed reached from rest across the arena's diagonal at
  full thrust plus gravity, sqrt(2 (T_max/m + g) L), or the legs' rim speed at the servo's top
  set-speed, whichever is more); clipped beyond it;
- ``gyro``: +-the hip servo's top set-speed (``ctrlrange``, 100 rad/s): faster turns are clipped;
- ``accelerometer``: +-``ACCEL_BOUND_G`` g: contact impacts spike beyond it and are clipped;
- ``jointpos`` (hips): wrapped into [-pi, pi] (a C-leg turns on without end);
- ``jointvel`` (hips): +-twice the servo's top set-speed, clipped;
- ``contact`` (``data="found"``): 1 where the leg touches the world, else 0.

Then what the sensors lack (``extras``): each hip servo's integrated set-angle (wrapped; MuJoCo has
no sensor for an actuator's activation, and a speed command moves it), whether any robot geom
touches the world (the body has no contact sensor), and, for a flying mission, the charge left
and where the mission's landing point, obstacle and ground are, as the pilot is told them today.

``ObservationLayout`` holds the names and bounds; ``RobotState.decode`` turns a vector back into
named physical quantities (pitch and yaw from the quaternion, their rates from the gyro), which
is what ``PilotPolicy`` reads.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from rhex_mj.physics.forces import GRAVITY_MPS2
from rhex_mj.physics.model import LEGS

ACCEL_BOUND_G = 50.0
"""The accelerometer's bound, in g (a touchdown's contact impulse reads hundreds of g for a step)."""

_AXES = ("x", "y", "z")
_QUAT = ("w", "x", "y", "z")


@dataclass(frozen=True)
class Arena:
    """The box the body centre must stay in (world x, z; m); leaving it ends the episode."""

    x_lo: float
    x_hi: float
    z_lo: float
    z_hi: float

    def contains(self, x: float, z: float) -> bool:
        return self.x_lo <= x <= self.x_hi and self.z_lo <= z <= self.z_hi

    @property
    def diagonal_m(self) -> float:
        return math.hypot(self.x_hi - self.x_lo, self.z_hi - self.z_lo)


@dataclass(frozen=True)
class Extra:
    """Observed quantities that no sensor gives: their names, bounds and how to read them
    (``read()`` returns one number per name)."""

    names: tuple[str, ...]
    low: tuple[float, ...]
    high: tuple[float, ...]
    read: Callable[[], Sequence[float] | np.ndarray]

    @classmethod
    def one(cls, name: str, low: float, high: float, read: Callable[[], float]) -> "Extra":
        return cls((name,), (low,), (high,), lambda: (read(),))


def wrap_angle(a):
    """Angle(s) into [-pi, pi)."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


class ObservationLayout:
    """Names, bounds and the read-out of one env's observation (see the module doc)."""

    def __init__(self, model: mujoco.MjModel, arena: Arena, max_thrust_n: float, mass_kg: float,
                 reach_m: float, extras: Sequence[Extra]):
        self.model = model
        self.arena = arena
        names: list[str] = []
        low: list[float] = []
        high: list[float] = []
        wrap: list[int] = []
        found: list[int] = []
        self.servo_speed = servo_top_speed(model)
        accel = (max_thrust_n / mass_kg + GRAVITY_MPS2) if mass_kg > 0 else GRAVITY_MPS2
        rim = self.servo_speed * reach_m
        self.speed_bound = max(math.sqrt(2.0 * accel * arena.diagonal_m), rim)
        self.sensor_slices: dict[str, slice] = {}
        for s in range(model.nsensor):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SENSOR, s) or f"sensor{s}"
            kind = mujoco.mjtSensor(int(model.sensor_type[s]))
            dim, adr = int(model.sensor_dim[s]), int(model.sensor_adr[s])
            self.sensor_slices[name] = slice(adr, adr + dim)
            T = mujoco.mjtSensor
            if kind == T.mjSENS_FRAMEPOS:
                parts = [(f"{name}_{a}", lo, hi) for a, lo, hi in
                         zip(_AXES, (arena.x_lo, -1.0, arena.z_lo), (arena.x_hi, 1.0, arena.z_hi))]
            elif kind == T.mjSENS_FRAMEQUAT:
                parts = [(f"{name}_{a}", -1.0, 1.0) for a in _QUAT]
            elif kind in (T.mjSENS_FRAMELINVEL, T.mjSENS_VELOCIMETER):
                parts = [(f"{name}_{a}", -self.speed_bound, self.speed_bound) for a in _AXES]
            elif kind == T.mjSENS_GYRO:
                parts = [(f"{name}_{a}", -self.servo_speed, self.servo_speed) for a in _AXES]
            elif kind == T.mjSENS_ACCELEROMETER:
                b = ACCEL_BOUND_G * GRAVITY_MPS2
                parts = [(f"{name}_{a}", -b, b) for a in _AXES]
            elif kind == T.mjSENS_JOINTPOS:
                wrap.append(adr)
                parts = [(name, -math.pi, math.pi)]
            elif kind == T.mjSENS_JOINTVEL:
                parts = [(name, -2 * self.servo_speed, 2 * self.servo_speed)]
            elif kind == T.mjSENS_CONTACT:
                found.extend(range(adr, adr + dim))
                parts = [(name if dim == 1 else f"{name}_{i}", 0.0, 1.0) for i in range(dim)]
            else:  # a sensor added to the XML that this layout does not know: not observed
                raise ValueError(f"sensor {name!r} (type {T(kind).name}) has no declared bounds "
                                 "in rhex_mj.envs.observation")
            for n, lo, hi in parts:
                names.append(n)
                low.append(lo)
                high.append(hi)
        self.n_sensor = len(names)
        if self.n_sensor != model.nsensordata:
            raise ValueError("sensor dimensions do not add up to nsensordata")
        self._wrap = np.array(wrap, dtype=int)
        self._found = np.array(found, dtype=int)
        self.extras = tuple(extras)
        self._extra_slices = []
        for e in self.extras:
            start = len(names)
            names.extend(e.names)
            low.extend(e.low)
            high.extend(e.high)
            self._extra_slices.append(slice(start, len(names)))
        self.names = tuple(names)
        self.low = np.array(low, dtype=np.float64)
        self.high = np.array(high, dtype=np.float64)
        self.index = {n: i for i, n in enumerate(self.names)}

    def __len__(self) -> int:
        return len(self.names)

    def read(self, data: mujoco.MjData) -> np.ndarray:
        """The observation of ``data`` now (sensors as of the last step, extras now), in bounds."""
        obs = np.empty(len(self.names))
        sensors = obs[: self.n_sensor]
        sensors[:] = data.sensordata
        if self._wrap.size:
            sensors[self._wrap] = wrap_angle(sensors[self._wrap])
        if self._found.size:
            sensors[self._found] = sensors[self._found] > 0
        for where, e in zip(self._extra_slices, self.extras):
            obs[where] = e.read()
        if not np.isfinite(obs).all():  # a diverged state: in bounds all the same
            np.nan_to_num(obs, copy=False, nan=0.0)
        np.clip(obs, self.low, self.high, out=obs)
        return obs

    def table(self) -> str:
        """The layout as a Markdown table (index, name, low, high): for the README."""
        rows = ["| index | name | low | high |", "|---|---|---|---|"]
        rows += [f"| {i} | `{n}` | {lo:.4g} | {hi:.4g} |"
                 for i, (n, lo, hi) in enumerate(zip(self.names, self.low, self.high))]
        return "\n".join(rows)


def servo_top_speed(model: mujoco.MjModel) -> float:
    """The hip servos' top set-speed (their ``ctrlrange``), rad/s: what action +-1 asks for."""
    top = 0.0
    for leg in LEGS:
        a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"hip_{leg}_pos")
        lo, hi = model.actuator_ctrlrange[a]
        top = max(top, min(abs(lo), abs(hi)))
    return float(top)


@dataclass(frozen=True)
class RobotState:
    """An observation read back as the robot's state (world frame, SI units, pitch nose-up)."""

    x: float
    z: float
    vx: float
    vz: float
    pitch: float
    yaw: float
    pitch_rate: float
    yaw_rate: float
    hip_angles: np.ndarray  # wrapped into [-pi, pi), LEGS order
    hip_speeds: np.ndarray
    hip_set_angles: np.ndarray  # wrapped
    legs_touching: tuple[bool, ...]
    touching: bool
    extras: dict[str, float]

    @classmethod
    def decode(cls, obs: np.ndarray, layout: ObservationLayout) -> "RobotState":
        """Undo the layout: pitch and yaw from the body quaternion (the root turns about -y, then
        about the body z: R = R_y(-pitch) R_z(yaw)), their rates from the body-frame gyro
        (w_body = (-pitch' sin yaw, -pitch' cos yaw, yaw'))."""
        i = layout.index
        w, qx, qy, qz = (obs[i[f"body_quat_{a}"]] for a in _QUAT)
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, np.array([w, qx, qy, qz]))
        pitch = math.atan2(-mat[2], mat[8])
        yaw = math.atan2(mat[3], mat[4])
        gx, gy, gz = (obs[i[f"body_gyro_{a}"]] for a in _AXES)
        pitch_rate = -(gx * math.sin(yaw) + gy * math.cos(yaw))
        n = layout.n_sensor
        return cls(
            x=float(obs[i["body_pos_x"]]), z=float(obs[i["body_pos_z"]]),
            vx=float(obs[i["body_linvel_x"]]), vz=float(obs[i["body_linvel_z"]]),
            pitch=pitch, yaw=yaw, pitch_rate=pitch_rate, yaw_rate=float(gz),
            hip_angles=np.array([obs[i[f"hip_{leg}_angle"]] for leg in LEGS]),
            hip_speeds=np.array([obs[i[f"hip_{leg}_speed"]] for leg in LEGS]),
            hip_set_angles=np.array([obs[i[f"hip_{leg}_set_angle"]] for leg in LEGS]),
            legs_touching=tuple(bool(obs[i[f"contact_{leg}"]] > 0.5) for leg in LEGS),
            touching=bool(obs[i["touching"]] > 0.5),
            extras={name: float(obs[k]) for k, name in enumerate(layout.names[n:], start=n)})
