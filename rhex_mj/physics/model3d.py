"""The 3D robot: the same XML with its four planar root joints replaced by one free joint.

The planar model (``assets/rhex.xml``) roots the torso on slide x, slide z, hinge pitch and hinge
yaw, so it cannot roll or drift sideways. ``to_free_joint`` edits an ``MjSpec`` of that XML (or of
any world that includes it, after ``hardware.design.build_spec`` has added a design) so the torso
moves in all six degrees of freedom: it deletes ``root_x``, ``root_z``, ``root_pitch`` and
``root_yaw``, adds a free joint on the torso, and rewrites every keyframe for the new qpos size
(a free joint's qpos is the body's world position and quaternion, so a planar key's (x, z, pitch,
yaw) becomes (x, 0, z0 + z, quat(yaw, pitch))). Legs, sensors, actuators and cameras stay as
they are; a camera behind the robot that follows its centre of mass (``BEHIND_CAMERA``) is
added, because the planar side view cannot show roll.

``RobotIndex3D`` is ``physics.model.RobotIndex`` for the free joint, so code written against the
planar index (the gait, the hip servos, the touchdown recorder's velocities) reads the same
addresses: ``qpos_x``/``qpos_z`` are the free joint's world x and z, ``dof_x``/``dof_z`` its world
linear velocities, ``dof_pitch``/``dof_yaw`` its body-frame angular velocities about y and z (so
the mass matrix's ``[dof_pitch, dof_pitch]`` is the pitch inertia, as in the planar model).
Angles are no longer single qpos entries: ``qpos_pitch`` and ``qpos_yaw`` point at the
quaternion's w and must not be read as angles; use ``euler_from_quat`` (``physics.sim3d`` does).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from rhex_mj.errors import ModelError
from rhex_mj.physics.model import LEGS, ROOT_JOINTS, RobotIndex

FREE_JOINT = "root"
"""Name of the torso's free joint in the 3D model."""

SLIDER_ACTUATOR = "battery_slide"
"""The battery slider's slide joint and its position servo, where a design carries one
(``hardware.design3d``)."""

BEHIND_CAMERA = "behind"
"""A camera 2 m behind the robot, a little above, following its centre of mass: roll shows as
the body tilting in the frame (the planar ``side`` camera looks along the roll axis's normal)."""

_BEHIND_POS = (-2.0, 0.0, 0.45)
# camera x axis = world -y (image right), y axis = up tilted a little forward: looks along +x, down
_BEHIND_XYAXES = (0.0, -1.0, 0.0, 0.2, 0.0, 1.0)


def quat_from_euler(roll: float, pitch_nose_up: float, yaw: float) -> np.ndarray:
    """MuJoCo quaternion (w, x, y, z) of yaw about z, then pitch, then roll about x (Z-Y-X).

    ``pitch_nose_up`` is the project's pitch (nose up positive, a turn about -y, as the planar
    model's ``root_pitch`` hinge)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    theta = -pitch_nose_up  # about +y
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([cr * cp * cy + sr * sp * sy,
                     sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy])


def euler_from_quat(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """(roll, pitch nose up, yaw), rad, of a unit quaternion: the inverse of ``quat_from_euler``."""
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    theta = math.asin(1.0 if s > 1.0 else -1.0 if s < -1.0 else s)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, -theta, yaw


def roll_yaw_from_quat(w: float, x: float, y: float, z: float) -> tuple[float, float]:
    """(roll, yaw), rad: ``euler_from_quat``'s roll and yaw, the same numbers, without the pitch
    (for a controller that needs only these, 200 times a second)."""
    return (math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)),
            math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def to_free_joint(spec: mujoco.MjSpec, label: str = "model") -> mujoco.MjSpec:
    """Replace the torso's four root joints by a free joint, in place; keyframes rewritten.

    Raises ``ModelError`` (naming ``label``) if the spec has no torso or not the four root joints.
    """
    torso = spec.body("torso")
    if torso is None:
        raise ModelError(f"{label}: no body named 'torso' (is it the RHex robot?)")
    root = [spec.joint(name) for name in ROOT_JOINTS]
    missing = [n for n, j in zip(ROOT_JOINTS, root) if j is None]
    if missing:
        raise ModelError(f"{label}: no joint named {missing[0]!r}: not the planar RHex "
                         "(already 3D?)")
    # the planar keys before the joints go: each as (x, z, pitch, yaw) and the rest of its qpos
    n_root = len(ROOT_JOINTS)
    z0 = float(torso.pos[2])
    keys = []
    for key in spec.keys:
        qpos = list(key.qpos)
        if qpos and len(qpos) >= n_root:
            keys.append((key.name, qpos[:n_root], qpos[n_root:], list(key.act), list(key.ctrl)))
    for joint in root:
        spec.delete(joint)
    for key in list(spec.keys):
        spec.delete(key)
    torso.add_freejoint(name=FREE_JOINT)
    x0, y0 = float(torso.pos[0]), float(torso.pos[1])
    for name, (x, z, pitch, yaw), rest, act, ctrl in keys:
        quat = quat_from_euler(0.0, pitch, yaw)
        kw = {}
        if act:
            kw["act"] = act
        if ctrl:
            kw["ctrl"] = ctrl
        spec.add_key(name=name, qpos=[x0 + x, y0, z0 + z, *quat, *rest], **kw)
    if spec.camera(BEHIND_CAMERA) is None:
        camera = torso.add_camera(name=BEHIND_CAMERA, mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
                                  pos=list(_BEHIND_POS))
        camera.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
        camera.alt.xyaxes = list(_BEHIND_XYAXES)
    return spec


def is_3d(m: mujoco.MjModel) -> bool:
    """Whether ``m`` is the 3D robot (its torso on a free joint)."""
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, FREE_JOINT) >= 0


@dataclass(frozen=True)
class RobotIndex3D(RobotIndex):
    """``RobotIndex`` for the free-joint robot (see the module docstring for what each planar
    field means here), plus the free joint's own addresses."""

    qpos_y: int
    dof_y: int
    qpos_quat: int  # 4 entries: w, x, y, z
    dof_roll: int  # body-frame angular velocity about x (then y = dof_pitch, z = dof_yaw)

    @classmethod
    def of(cls, m: mujoco.MjModel) -> "RobotIndex3D":
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, FREE_JOINT)
        if j < 0 or m.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE:
            raise ModelError(f"the model has no free joint named {FREE_JOINT!r} "
                             "(is it the 3D RHex robot? physics.model3d.to_free_joint makes it)")
        q, v = int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])

        def find(kind, name: str) -> int:
            i = mujoco.mj_name2id(m, kind, name)
            if i < 0:
                raise ModelError(f"the model has no {kind.name[6:].lower()} named {name!r}")
            return i

        torso = find(mujoco.mjtObj.mjOBJ_BODY, "torso")
        if int(m.jnt_bodyid[j]) != torso:
            raise ModelError(f"the free joint {FREE_JOINT!r} is not on the torso")
        hips = [find(mujoco.mjtObj.mjOBJ_JOINT, f"hip_{leg}") for leg in LEGS]
        pos_act = np.array([find(mujoco.mjtObj.mjOBJ_ACTUATOR, f"hip_{leg}_pos") for leg in LEGS])
        legs = [find(mujoco.mjtObj.mjOBJ_BODY, f"leg_{leg}") for leg in LEGS]
        robot_bodies = {torso, *legs}
        robot_bodies |= {b for b in range(m.nbody) if _below(m, b, torso)}
        geoms = np.array([g for g in range(m.ngeom)
                          if m.geom_bodyid[g] in robot_bodies and m.geom_contype[g] != 0])
        return cls(
            torso=torso, qpos_x=q, qpos_z=q + 2, qpos_pitch=q + 3, qpos_yaw=q + 3,
            dof_x=v, dof_z=v + 2, dof_pitch=v + 4, dof_yaw=v + 5,
            hip_qpos=np.array([m.jnt_qposadr[h] for h in hips]),
            hip_dof=np.array([m.jnt_dofadr[h] for h in hips]),
            hip_pos_act=pos_act,
            hip_vel_act=np.array([find(mujoco.mjtObj.mjOBJ_ACTUATOR, f"hip_{leg}_vel")
                                  for leg in LEGS]),
            hip_act_state=np.array([m.actuator_actadr[a] for a in pos_act]),
            leg_bodies=np.array(legs), robot_geoms=geoms,
            qpos_y=q + 1, dof_y=v + 1, qpos_quat=q + 3, dof_roll=v + 3)


def _below(m: mujoco.MjModel, body: int, ancestor: int) -> bool:
    """Whether ``body`` hangs (at any depth) from ``ancestor``."""
    while body > 0:
        if body == ancestor:
            return True
        body = int(m.body_parentid[body])
    return False


def attitude(d: mujoco.MjData, index: RobotIndex3D) -> tuple[float, float, float]:
    """The torso's (roll, pitch nose up, yaw), rad, from the free joint's quaternion."""
    q = index.qpos_quat
    return euler_from_quat(float(d.qpos[q]), float(d.qpos[q + 1]), float(d.qpos[q + 2]),
                           float(d.qpos[q + 3]))
