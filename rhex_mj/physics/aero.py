"""Air and ground forces in 3D, as pure functions, and a deterministic wind.

The planar model (``physics.forces``) has the thesis's two environment forces: ground resistance
R(v) along world x in the ground phase (eq. 6-7) and vertical drag on the body's planform
(eq. 23). In 3D the robot also moves sideways and the air moves too, so:

- ground resistance opposes the *horizontal* ground velocity, both axes: R(|v_h|) along
  -v_h/|v_h| (the thesis's R on the speed, pointed against the motion; on the ground the wind
  does not matter);
- vertical drag is the thesis's, on the vertical air velocity v_z - w_z;
- lateral drag on the body's side: F = -1/2 rho C_d A_side v_s|v_s| along the body's y, v_s the
  horizontal air velocity's component along the body's y axis (the vertical part is the
  thesis's vertical drag's; for a level body the split is exact, tilted it is not),
  A_side = 0.25 x 0.07 m (the body box's side, Table 3.2), C_d = 2.17, the thesis's flat-plate coefficient from Munson (the same table the
  thesis took for the planform). That is the conservative end: Munson's three-dimensional
  rectangular plate of aspect ratio 0.25/0.07 = 3.6 has about 1.2, the two-dimensional plate 2.0;
  the legs beside the body add area the plate does not count;
- frontal drag, the same formula along the body's x on A_front = 0.12 x 0.07 m. The thesis has
  no drag along x (its planar model keeps none); in 3D a wind from ahead must push, so we add it
  (at 3 m/s it is 0.1 N against a 47 N weight).

Every air force acts on the air velocity v - w relative to the wind w. ``Wind`` is the wind: a
steady ``speed_mps`` blowing toward ``direction_deg`` (world xy, 0 = +x, 90 = +y) plus gusts along
the same direction: a smooth random gust speed within +/-``gust_mps``, a new random value every
``gust_period_s`` with half-cosine blending in between, deterministic for a ``seed``.

``PlanarWindForces`` is the planar ``ForceModel`` plus the wind's x part: the frontal plate's
drag on v_x - w_x along world x (the planar body cannot roll or yaw far, so its x is its front).
It is composed over ``ForceModel`` (called first, unchanged) rather than written into it, and
a mission uses it only when the wind is not calm, so a calm planar run is the thesis's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from rhex_mj.errors import RhexError
from rhex_mj.physics.forces import (AIR_DENSITY_KGPM3, PLATE_DRAG_COEFFICIENT, ForceModel,
                                    ground_resistance_n, vertical_drag_n)

BODY_SIDE_M2 = 0.25 * 0.07
"""The body box's side (length x height, Table 3.2): the plate a lateral air flow sees."""

BODY_FRONT_M2 = 0.12 * 0.07
"""The body box's front (width x height): the plate a flow along the body's x sees."""

SIDE_DRAG_COEFFICIENT = PLATE_DRAG_COEFFICIENT
"""C_d of the side and front plates: the thesis's flat plate (Munson), see the module docstring."""


def plate_drag_n(v_mps: float, area_m2: float, rho: float = AIR_DENSITY_KGPM3,
                 cd: float = SIDE_DRAG_COEFFICIENT) -> float:
    """-1/2 rho C_d A v|v|: a plate's drag along its normal (the thesis's eq. 23 on any plate)."""
    return vertical_drag_n(v_mps, rho=rho, cd=cd, area_m2=area_m2)


def horizontal_resistance_n(vx_mps: float, vy_mps: float) -> tuple[float, float]:
    """The ground's resistance (F_x, F_y): R(|v_h|) opposing the horizontal velocity."""
    speed = math.hypot(vx_mps, vy_mps)
    if speed == 0.0:
        return 0.0, 0.0
    r = ground_resistance_n(speed) / speed
    return -r * vx_mps, -r * vy_mps


def wind_vector(speed_mps: float, direction_deg: float) -> tuple[float, float]:
    """(w_x, w_y) of a wind of ``speed_mps`` blowing toward ``direction_deg`` (0 = +x, 90 = +y)."""
    a = math.radians(direction_deg)
    return speed_mps * math.cos(a), speed_mps * math.sin(a)


@dataclass(frozen=True)
class Wind:
    """A horizontal wind: steady part plus gusts along its direction (module docstring)."""

    speed_mps: float = 0.0
    direction_deg: float = 0.0
    gust_mps: float = 0.0
    gust_period_s: float = 2.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("speed_mps", "gust_mps"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise RhexError(f"wind.{name} must be a number >= 0, got {value}")
        if not math.isfinite(self.direction_deg):
            raise RhexError(f"wind.direction_deg must be a number, got {self.direction_deg}")
        if not (math.isfinite(self.gust_period_s) and self.gust_period_s > 0):
            raise RhexError(f"wind.gust_period_s must be > 0, got {self.gust_period_s}")
        a = math.radians(self.direction_deg)
        object.__setattr__(self, "_unit", (math.cos(a), math.sin(a)))
        object.__setattr__(self, "_knots", np.zeros(0))

    @property
    def calm(self) -> bool:
        return self.speed_mps == 0.0 and self.gust_mps == 0.0

    def gust_mps_at(self, t_s: float) -> float:
        """The gust speed at time ``t_s`` (within +/-``gust_mps``; 0 without gusts)."""
        if self.gust_mps == 0.0 or t_s < 0:
            return 0.0
        k, frac = divmod(t_s / self.gust_period_s, 1.0)
        k = int(k)
        knots = self._knots
        if k + 1 >= len(knots):  # draw further knots, the same for a seed however far one looks
            n = max(2 * len(knots), k + 2, 64)
            knots = np.random.default_rng(self.seed).uniform(-1.0, 1.0, n)
            object.__setattr__(self, "_knots", knots)
        blend = 0.5 - 0.5 * math.cos(math.pi * frac)
        return self.gust_mps * float(knots[k] + (knots[k + 1] - knots[k]) * blend)

    def velocity(self, t_s: float) -> tuple[float, float]:
        """(w_x, w_y) at time ``t_s``, m/s."""
        s = self.speed_mps + self.gust_mps_at(t_s)
        ux, uy = self._unit
        return s * ux, s * uy


@dataclass
class PlanarWindForces(ForceModel):
    """``ForceModel`` plus the wind's x part on the planar robot (module docstring): after the
    planar forces, F_x = -1/2 rho C_d A_front (v_x - w_x)|v_x - w_x| at the root's x slide.
    ``front_drag_n`` reads the last step's force back."""

    wind: Wind = field(default_factory=Wind)
    front_area_m2: float = BODY_FRONT_M2
    cd: float = SIDE_DRAG_COEFFICIENT

    def __post_init__(self) -> None:
        super().__post_init__()
        self._k_front = 0.5 * self.env.rho * self.cd * self.front_area_m2
        self.front_drag_n = 0.0

    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        super().__call__(m, d)
        if m is not self.model:
            return
        v = float(d.qvel[self._dof_x]) - self.wind.velocity(float(d.time))[0]
        force = -self._k_front * v * abs(v)
        d.qfrc_passive[self._dof_x] += force
        self.front_drag_n = force
