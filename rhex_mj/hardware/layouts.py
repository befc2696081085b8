"""How propulsion pieces are mounted on the body, as named rules (thesis §3.3.5-3.3.6).

A layout turns one catalog unit (one piece's rated thrust and torque) into the thrusters the
simulator applies (a ``forces.Thruster``: site, full-throttle thrust in N, reaction torque per
newton, mounted at a position on the body) and the places where the pieces' masses sit. Four rules, one per way the thesis mounts its rotors:

- ``single_rotor``: one rotor at the body centre (the middle hip, L_m = 0). Its reaction torque
  is proportional to thrust, k = tau_rated / T_rated per newton, opposite to its spin, and
  nothing cancels it: the body yaws (options 1, 2).
- ``tandem``: two rotors fore and aft at +/-0.125 m (the front and rear hips' stations, thesis
  Fig. 3.35), spinning opposite ways, each with its own throttle. Equal throttles: no net pitch
  and the torques cancel; unequal: the thrust difference pitches the body and the torque
  difference yaws it (option 3).
- ``coaxial_propellers``: two rotors on one axis at the body centre, contra-rotating. The upper
  rotor makes 1.25 times the lower's thrust (CT_u/CT_l = 1.25, thesis ref. [22]), so with matched
  torques the lower one works at 0.8: T = T_rated (1 + 0.8) and the torques cancel (option 4).
- ``coaxial_edf``: a contra-rotating ducted-fan pair at the body centre: 40 % more than the
  single fan's rated thrust (thesis ref. [23]), torques cancel (options 5-7).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import permutations

from rhex_mj.errors import RhexError
from rhex_mj.physics.forces import KGF_N, Thruster

BODY_SIZE_M = (0.25, 0.12, 0.07)
"""The body box, length x width x height (Table 3.2; the same box as assets/rhex.xml's shell)."""

TANDEM_OFFSET_M = 0.125
"""Tandem rotors sit over the front and rear hip stations (Table 3.2 distances)."""

LOWER_ROTOR_SHARE = 0.8
"""Coaxial propellers: the lower rotor's thrust share, 1 / (CT_u/CT_l = 1.25)."""

CONTRA_EDF_GAIN = 1.4
"""Coaxial contra-rotating ducted fans: 40 % more thrust than one fan's rating."""

CENTRE_SITE = "thruster"  # the site assets/rhex.xml places at the body centre


@dataclass(frozen=True)
class ThrusterPlacement:
    """One thrust source of a layout: the ``Thruster`` the force model applies (its site, full
    thrust, reaction torque) and where on the body its site goes (torso frame, m)."""

    thruster: Thruster
    pos_m: tuple[float, float, float]

    @property
    def site(self) -> str:
        return self.thruster.site


@dataclass(frozen=True)
class PiecePlacement:
    """Where one physical piece (motor with its rotor or fan) sits, for its mass."""

    name: str
    pos_m: tuple[float, float, float]


@dataclass(frozen=True)
class Layout:
    """A mounting rule: how many pieces it takes and what they become."""

    name: str
    pieces: int
    central: bool  # the unit sits at the body centre (its duct or hub cuts the battery bays)
    doc: str

    def thrusters(self, thrust_kgf: float, torque_nm: float) -> list[ThrusterPlacement]:
        """The thrusters this layout makes from one piece's ratings."""
        return _THRUSTERS[self.name](thrust_kgf, torque_nm)

    def piece_positions(self) -> list[PiecePlacement]:
        """Where each piece's mass sits (torso frame)."""
        return _PIECES[self.name]()

    def thrust_n(self, thrust_kgf: float, torque_nm: float) -> float:
        """Total full-throttle thrust, N."""
        return sum(p.thruster.max_thrust_n for p in self.thrusters(thrust_kgf, torque_nm))


def torque_per_newton(thrust_kgf: float, torque_nm: float) -> float:
    """k = tau_rated / T_rated (N m per N): the reaction torque grows linearly with thrust."""
    thrust_n = thrust_kgf * KGF_N
    return torque_nm / thrust_n if thrust_n > 0 else 0.0


def single_rotor(thrust_kgf: float, torque_nm: float) -> list[ThrusterPlacement]:
    """One rotor at the centre spinning about +z: the body feels -k T about +z, uncancelled."""
    k = torque_per_newton(thrust_kgf, torque_nm)
    return [ThrusterPlacement(Thruster(CENTRE_SITE, thrust_kgf * KGF_N, -k, "rotor"), (0.0, 0.0, 0.0))]


def tandem(thrust_kgf: float, torque_nm: float) -> list[ThrusterPlacement]:
    """Front rotor spins about +z, rear about -z: equal throttles cancel, unequal ones yaw."""
    k = torque_per_newton(thrust_kgf, torque_nm)
    t = thrust_kgf * KGF_N
    return [ThrusterPlacement(Thruster("thruster_front", t, -k, "front rotor"), (TANDEM_OFFSET_M, 0.0, 0.0)),
            ThrusterPlacement(Thruster("thruster_rear", t, +k, "rear rotor"), (-TANDEM_OFFSET_M, 0.0, 0.0))]


def coaxial_propellers(thrust_kgf: float, torque_nm: float) -> list[ThrusterPlacement]:
    """Upper rotor at full rating, lower at 0.8 of it; matched torques cancel (thesis ref. [22])."""
    total = thrust_kgf * (1.0 + LOWER_ROTOR_SHARE) * KGF_N
    return [ThrusterPlacement(Thruster(CENTRE_SITE, total, 0.0, "coaxial rotors"), (0.0, 0.0, 0.0))]


def coaxial_edf(thrust_kgf: float, torque_nm: float) -> list[ThrusterPlacement]:
    """The contra-rotating fan pair gives 1.4 x one fan's rating; the torques cancel."""
    total = thrust_kgf * CONTRA_EDF_GAIN * KGF_N
    return [ThrusterPlacement(Thruster(CENTRE_SITE, total, 0.0, "contra-rotating fans"), (0.0, 0.0, 0.0))]


def _coaxial_pieces() -> list[PiecePlacement]:
    """Upper and lower piece on the centre axis, a quarter of the body height above and below."""
    dz = BODY_SIZE_M[2] / 4
    return [PiecePlacement("upper", (0.0, 0.0, dz)), PiecePlacement("lower", (0.0, 0.0, -dz))]


_THRUSTERS = {"single_rotor": single_rotor, "tandem": tandem,
              "coaxial_propellers": coaxial_propellers, "coaxial_edf": coaxial_edf}
_PIECES = {
    "single_rotor": lambda: [PiecePlacement("rotor", (0.0, 0.0, 0.0))],
    "tandem": lambda: [PiecePlacement("front", (TANDEM_OFFSET_M, 0.0, 0.0)),
                       PiecePlacement("rear", (-TANDEM_OFFSET_M, 0.0, 0.0))],
    "coaxial_propellers": _coaxial_pieces,
    "coaxial_edf": _coaxial_pieces,
}

LAYOUTS: dict[str, Layout] = {
    "single_rotor": Layout("single_rotor", 1, True, single_rotor.__doc__),
    "tandem": Layout("tandem", 2, False, tandem.__doc__),
    "coaxial_propellers": Layout("coaxial_propellers", 2, True, coaxial_propellers.__doc__),
    "coaxial_edf": Layout("coaxial_edf", 2, True, coaxial_edf.__doc__),
}


def layout(name: str) -> Layout:
    try:
        return LAYOUTS[name]
    except KeyError:
        raise RhexError(f"unknown layout {name!r} (known: {', '.join(LAYOUTS)})") from None


# -- fitting in the body -------------------------------------------------------------------------

@dataclass(frozen=True)
class Bay:
    """A free box in the body for batteries: centre x in the torso frame and its size."""

    name: str
    x_m: float
    size_m: tuple[float, float, float]  # along x, y, z


def battery_bays(duct_diameter_m: float) -> list[Bay]:
    """The body fore and aft of a central duct (the two halves of the body if there is none).

    A ducted fan at the centre runs through the body over its diameter; what is left of the
    25 cm box ahead of and behind it holds the batteries, one bay each side, keeping the CoM
    central. A propeller sits on top of the body and cuts nothing (``duct_diameter_m`` 0).
    """
    length, width, height = BODY_SIZE_M
    cut = min(duct_diameter_m, length)
    bay_len = (length - cut) / 2
    if bay_len <= 0:
        return []
    x = cut / 2 + bay_len / 2
    return [Bay("front", x, (bay_len, width, height)), Bay("rear", -x, (bay_len, width, height))]


def stacked_fit(dims_m: tuple[float, float, float], count: int,
                bay: tuple[float, float, float]) -> tuple[tuple[float, float, float], int] | None:
    """An orientation of ``count`` boxes stacked side by side that fits the bay, or None.

    Returns (the box's size along the bay's x, y, z; the stacking axis). Tries every axis-aligned
    orientation and stacking direction, smallest footprint first: a check, not a packer.
    """
    if count <= 0:
        return (tuple(dims_m), 0)
    for oriented in sorted(set(permutations(dims_m))):
        for axis in range(3):
            need = list(oriented)
            need[axis] *= count
            if all(need[i] <= bay[i] + 1e-9 for i in range(3)):
                return (oriented, axis)
    return None


def fits_width(diameter_m: float) -> bool:
    """A rotor or duct fits only within the body's width (12 cm): wider ones stick out."""
    return diameter_m <= BODY_SIZE_M[1] + 1e-9


def box_inertia(mass_kg: float, size_m: tuple[float, float, float]) -> tuple[float, float, float]:
    """Principal inertia of a solid box about its centre: m (b^2 + c^2) / 12 ..."""
    a, b, c = size_m
    return (mass_kg * (b * b + c * c) / 12, mass_kg * (a * a + c * c) / 12,
            mass_kg * (a * a + b * b) / 12)


def disc_inertia(mass_kg: float, diameter_m: float, height_m: float) -> tuple[float, float, float]:
    """A solid cylinder about its centre, axis z: the piece's mass spread over its rotor disc."""
    r = diameter_m / 2
    side = mass_kg * (3 * r * r + height_m * height_m) / 12
    return (side, side, mass_kg * r * r / 2)
