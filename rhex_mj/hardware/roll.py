"""Roll control as a design choice: what the robot carries to hold its roll, and how much it can.

The thesis models no roll (its robot is planar), so it carries no roll actuator; a 3D robot with a
lateral centre-of-mass error or a crosswind rolls over in a fraction of a second without one
(``studies.planar_hides``). ``RollDesign`` is the 3D design's choice:

- ``control``: ``"none"``, or the name of a ``[[roll_actuator]]`` in the catalog's ``roll.toml``:
  ``"vanes"`` (a cross of vanes in the duct's exit jet: side force F = k T delta at the exit,
  below the centre of mass, which rolls (and pitches) the body; deflection limit, first-order
  servo lag) or ``"slider"`` (both packs on a carriage moved across the body: the centre of mass
  moves off the thrust line by m_packs s / M, and the thrust rolls the body);
- ``com_offset_y_m``: a lateral centre-of-mass error (a misplaced battery), 0 by default.

A two-axis gimbal of the fan unit was considered and left out: the fan sits at the body centre,
within millimetres of the centre of mass, so tilting it moves the robot sideways but gives almost
no roll torque (lever ~ 0).

Roll authority (the largest roll torque at hover, thrust = weight):
- vanes: tau = k T delta_max h, h the vanes' distance below the centre of mass;
- slider: tau = T m_packs s_max / M (= m_packs g s_max at hover).
``hardware.design3d`` puts the actuator into the model; ``physics.forces3d`` applies the vanes'
force; the slider is a MuJoCo slide joint with a position servo.

Authority is the steady limit; speed is the other. The slider's torque can change at most at
m g v (its speed v), so its roll loop is slower (``control.attitude.slider_gains``: 4.9 rad/s
at 40 mm/s, against the vanes' 16 rad/s behind a 0.03 s lag). Measured on the 3D wall (calm
unless said): the vanes hold a lateral CoM offset of 6 mm (7 mm fails; authority 7.9 mm), the
slider 0.75 mm (1 mm fails; authority 2.7 mm): the offset's torque arrives as a step at
lift-off and the slider needs 0.38 s to carry the packs across for 2 mm. A steady crosswind
asks only a tilt against the side plate's drag: the slider flies the wall in 15 m/s at 90 deg
(17 fails), the vanes in 17 m/s (at 20 their flight holds, but the robot is blown over after
landing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rhex_mj.errors import RhexError
from rhex_mj.hardware.catalog import RollActuatorPart, default_roll_actuators
from rhex_mj.physics.forces import GRAVITY_MPS2
from rhex_mj.physics.forces3d import ExitVanes
from rhex_mj.physics.model3d import SLIDER_ACTUATOR

NONE = "none"

VANES_SITE = "roll_vanes"
"""The site at the vanes' centre of pressure, where their side force acts."""

SLIDER_JOINT = SLIDER_ACTUATOR
"""The slide joint (along the body's y) that carries the packs; its position servo has the
same name."""


@dataclass(frozen=True)
class RollDesign:
    """The 3D design's roll choices (see the module docstring)."""

    control: str = NONE
    com_offset_y_m: float = 0.0

    def __post_init__(self) -> None:
        if not math.isfinite(self.com_offset_y_m) or abs(self.com_offset_y_m) > 0.05:
            raise RhexError(f"design.com_offset_y_m must be within +/-0.05 m, got "
                            f"{self.com_offset_y_m}")

    def part(self, parts: dict[str, RollActuatorPart] | None = None) -> RollActuatorPart | None:
        """The catalog entry of ``control`` (None for "none"); an unknown name is a ``RhexError``
        that lists the known ones."""
        if self.control == NONE:
            return None
        parts = default_roll_actuators() if parts is None else parts
        try:
            return parts[self.control]
        except KeyError:
            known = ", ".join([NONE, *sorted(parts)])
            raise RhexError(f"design.roll_control {self.control!r} is not one of {known}") from None


def vane_side_force_n(thrust_n: float, deflection_rad: float, gain_per_rad: float) -> float:
    """F = k T delta: the exit vanes' side force at a deflection (within its limit)."""
    return gain_per_rad * thrust_n * deflection_rad


def vane_roll_authority_nm(thrust_n: float, gain_per_rad: float, deflection_limit_rad: float,
                           lever_m: float) -> float:
    """tau = k T delta_max h: the vanes' largest roll torque, h below the centre of mass."""
    return vane_side_force_n(thrust_n, deflection_limit_rad, gain_per_rad) * lever_m


def slider_roll_authority_nm(thrust_n: float, moving_kg: float, travel_m: float,
                             total_kg: float) -> float:
    """tau = T m s_max / M: thrust acting through the centre of mass the slider moved aside."""
    return thrust_n * moving_kg * travel_m / total_kg


def com_offset_roll_torque_nm(thrust_n: float, offset_m: float) -> float:
    """The roll torque a lateral centre-of-mass error makes under thrust: T y_c."""
    return thrust_n * offset_m


def roll_authority_at_hover_nm(part: RollActuatorPart | None, total_kg: float,
                               com_below_centre_m: float, packs_kg: float,
                               g: float = GRAVITY_MPS2) -> float:
    """The roll actuator's largest roll torque at hover (thrust = weight), N m; 0 for none.

    ``com_below_centre_m``: how far the robot's centre of mass sits below the body centre (the
    legs hang below it), which shortens the vanes' lever; ``packs_kg``: what a slider moves."""
    if part is None:
        return 0.0
    hover_n = total_kg * g
    if part.kind == "vanes":
        return vane_roll_authority_nm(hover_n, part.gain_per_rad,
                                      math.radians(part.deflection_limit_deg),
                                      part.below_centre_m - com_below_centre_m)
    return slider_roll_authority_nm(hover_n, packs_kg, part.travel_mm / 1000.0, total_kg)


def exit_vanes(part: RollActuatorPart) -> ExitVanes:
    """The vanes as ``physics.forces3d`` applies them."""
    return ExitVanes(site=VANES_SITE, gain_per_rad=part.gain_per_rad,
                     limit_rad=math.radians(part.deflection_limit_deg),
                     time_constant_s=part.time_constant_s)


def roll_mass_kg(roll: RollDesign) -> float:
    """What the roll actuator adds to the robot, kg."""
    part = roll.part()
    return 0.0 if part is None else part.mass_g / 1000.0


def roll_cost_eur(roll: RollDesign) -> float:
    """What the roll actuator's parts cost, EUR."""
    part = roll.part()
    return 0.0 if part is None else part.cost_eur
