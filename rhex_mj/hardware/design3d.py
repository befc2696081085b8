"""A design on the 3D robot: ``design.build_spec``'s robot on a free joint, with its roll choices.

``build3d`` takes the same ``Design`` (propulsion option, packs, payload) and a ``roll.RollDesign``
and returns the editable spec, the thrusters and what the 3D force model needs:

1. ``design.build_spec`` reads the robot XML (or a world including it) and adds the design's
   masses and thruster sites, exactly as for the planar model;
2. ``physics.model3d.to_free_joint`` replaces the four planar root joints by a free joint and
   adds the camera behind the robot;
3. the roll actuator: exit vanes are a small body at the vanes' station below the body centre
   (their mass) with the site where ``ForceModel3D`` applies their side force; a battery slider
   puts the packs on a carriage body with a slide joint along the body's y and a position servo
   (``physics.model3d.SLIDER_ACTUATOR``), its drive's mass at the centre;
4. the lateral centre-of-mass error: the packs (or, without packs, the body's own inertial frame)
   moved sideways by offset x M / m_moved, so the whole robot's centre of mass moves by the offset.

``forces_of`` makes the ``ForceModel3D``; ``export3d`` writes the model as stand-alone MJCF (the
planar export's rule: meshes beside it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco

from rhex_mj.errors import RhexError
from rhex_mj.hardware import layouts
from rhex_mj.hardware.catalog import Catalog, RollActuatorPart
from rhex_mj.hardware.design import build_spec, export_header, export_spec
from rhex_mj.hardware.parts import Design, resolve
from rhex_mj.hardware.roll import VANES_SITE, RollDesign, exit_vanes
from rhex_mj.paths import ROBOT_XML
from rhex_mj.physics.aero import Wind
from rhex_mj.physics.forces import Thruster
from rhex_mj.physics.forces3d import ExitVanes, ForceModel3D
from rhex_mj.physics.model import compile_spec
from rhex_mj.physics.model3d import SLIDER_ACTUATOR, to_free_joint

SLIDER_BODY = "battery_carriage"
VANES_BODY = "roll_vanes"

SLIDER_BANDWIDTH_RADPS = 100.0
"""The slider servo's position loop (16 Hz): its stiffness is m w^2 for the packs' mass m. A
lead screw does not yield to the load, so the carriage goes where the nut is driven, at most at
the drive's speed (the set-point's rate, ``control.attitude``) and force (``SLIDER_FORCE_N``);
the loop only has to be well above the roll loop. (It was a 400 N/m spring, 25 rad/s with the
selected design's 0.64 kg: its lag alone made a 16 rad/s roll loop oscillate.)"""
SLIDER_DAMPING_RATIO = 0.9
SLIDER_FORCE_N = 10.0
"""The slider drive's force limit (a small lead screw's)."""


@dataclass
class Build3D:
    """What ``build3d`` makes: the spec and everything the 3D force model needs."""

    spec: mujoco.MjSpec
    thrusters: list[Thruster]
    roll: RollDesign
    part: RollActuatorPart | None
    vanes: ExitVanes | None
    yaw_pairs: list[float] = field(default_factory=list)
    moved_kg: float = 0.0  # what the centre-of-mass offset moved (the packs, or the body)
    moved_m: float = 0.0  # and by how much


def yaw_pair_gains(design: Design, catalog: Catalog | None = None) -> list[float]:
    """Per thruster: k = tau_rated / T_rated of each rotor of a contra-rotating pair (its yaw
    torque is k (T_upper - T_lower)), 0 for a thruster that is not a pair."""
    parts = resolve(design, catalog)
    n = len(parts.placements())
    if parts.layout.name in ("coaxial_edf", "coaxial_propellers"):
        k = layouts.torque_per_newton(parts.unit.thrust_kgf, parts.unit.torque_nm)
        return [k] * n
    return [0.0] * n


def build3d(design: Design, roll: RollDesign | None = None, xml: str | Path = ROBOT_XML,
            catalog: Catalog | None = None,
            roll_parts: dict[str, RollActuatorPart] | None = None) -> Build3D:
    """The design on the free-joint robot with its roll actuator and centre-of-mass error."""
    roll = roll or RollDesign()
    part = roll.part(roll_parts)
    spec, thrusters = build_spec(design, xml, catalog)
    to_free_joint(spec, str(xml))
    torso = spec.body("torso")
    visual = spec.find_default("visual")
    packs = [b for b in spec.bodies if b.name.startswith("battery_")]
    vanes = None
    if part is not None and part.kind == "vanes":
        m = part.mass_g / 1000.0
        body = torso.add_body(name=VANES_BODY, pos=[0, 0, -part.below_centre_m], mass=m,
                              ipos=[0, 0, 0],
                              inertia=list(layouts.box_inertia(m, (0.09, 0.09, 0.02))),
                              explicitinertial=True)
        vanes = exit_vanes(part)
        torso.add_site(name=VANES_SITE, pos=[0, 0, -part.below_centre_m], size=[0.008, 0, 0])
        for name, size in (("roll_vane_geom", [0.04, 0.001, 0.01]),
                           ("pitch_vane_geom", [0.001, 0.04, 0.01])):
            body.add_geom(default=visual, name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=size,
                          rgba=[0.2, 0.2, 0.25, 1])
    elif part is not None and part.kind == "slider":
        if not packs:
            raise RhexError("design.roll_control 'slider' moves the packs: the design has none")
        packs = _on_carriage(spec, torso, packs, part, visual)
    moved_kg, moved_m = 0.0, 0.0
    if roll.com_offset_y_m:
        compiled = compile_spec(spec, str(xml))
        total = float(compiled.body_subtreemass[compiled.body("torso").id])
        target = packs if packs else [torso]
        moved_kg = sum(b.mass for b in target)
        moved_m = roll.com_offset_y_m * total / moved_kg
        for b in target:
            if b is torso:
                b.ipos = [b.ipos[0], b.ipos[1] + moved_m, b.ipos[2]]
            else:
                b.pos = [b.pos[0], b.pos[1] + moved_m, b.pos[2]]
    return Build3D(spec, thrusters, roll, part, vanes, yaw_pair_gains(design, catalog),
                   moved_kg, moved_m)


def _on_carriage(spec: mujoco.MjSpec, torso, packs, part: RollActuatorPart, visual):
    """Move the packs onto a carriage that slides along the body's y (returns the new bodies)."""
    drive = part.mass_g / 1000.0
    torso.add_body(name="slider_drive", pos=[0, 0, 0], mass=drive, ipos=[0, 0, 0],
                   inertia=list(layouts.box_inertia(drive, (0.1, 0.02, 0.02))),
                   explicitinertial=True)
    carriage = torso.add_body(name=SLIDER_BODY, pos=[0, 0, 0])
    travel = part.travel_mm / 1000.0
    carriage.add_joint(name=SLIDER_ACTUATOR, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 1, 0],
                       range=[-travel, travel], damping=0.5)
    moved = []
    for old in packs:
        name, pos, mass, inertia = old.name, list(old.pos), old.mass, list(old.inertia)
        geoms = [(g.name, list(g.size)) for g in old.geoms]
        spec.delete(old)
        body = carriage.add_body(name=name, pos=pos, mass=mass, inertia=inertia, ipos=[0, 0, 0],
                                 explicitinertial=True)
        for geom_name, size in geoms:
            body.add_geom(default=visual, name=geom_name, type=mujoco.mjtGeom.mjGEOM_BOX,
                          size=size, rgba=[0.85, 0.7, 0.1, 1])
        moved.append(body)
    mass = sum(b.mass for b in moved)
    servo = spec.add_actuator(name=SLIDER_ACTUATOR, target=SLIDER_ACTUATOR,
                              trntype=mujoco.mjtTrn.mjTRN_JOINT)
    kp = mass * SLIDER_BANDWIDTH_RADPS ** 2
    servo.set_to_position(kp=kp, kv=2.0 * SLIDER_DAMPING_RATIO * SLIDER_BANDWIDTH_RADPS * mass)
    servo.ctrlrange = [-travel, travel]
    servo.forcerange = [-SLIDER_FORCE_N, SLIDER_FORCE_N]
    return moved


def build_model3d(design: Design, roll: RollDesign | None = None, xml: str | Path = ROBOT_XML,
                  catalog: Catalog | None = None) -> tuple[mujoco.MjModel, Build3D]:
    """``build3d`` compiled."""
    built = build3d(design, roll, xml, catalog)
    return compile_spec(built.spec, str(xml)), built


def forces_of(model: mujoco.MjModel, built: Build3D, wind: Wind | None = None) -> ForceModel3D:
    """The 3D force model of a built design: its thrusters, vanes, yaw pairs, and the wind."""
    return ForceModel3D(model, built.thrusters, wind=wind or Wind(), vanes=built.vanes,
                        yaw_pairs=built.yaw_pairs)


def export3d(design: Design, out: str | Path, roll: RollDesign | None = None,
             xml: str | Path = ROBOT_XML, catalog: Catalog | None = None) -> Path:
    """Write the 3D design as MJCF that loads from any folder (its meshes copied beside it)."""
    built = build3d(design, roll, xml, catalog)
    r = built.roll
    extra = (f" 3D: free joint, roll control {r.control}, lateral CoM offset "
             f"{r.com_offset_y_m:g} m (rhex_mj.hardware.design3d).")
    return export_spec(built.spec, out, xml, export_header(design, extra))
