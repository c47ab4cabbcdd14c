"""The flexible-joint robot as a MuJoCo model (MJCF text), built from its Pinocchio model.

:func:`to_mjcf` writes the plant of eq. 4-6 (motor side in motor coordinates,
link side in link coordinates) in MuJoCo's terms::

    J_m thdd_m = u_m - T^T (K Delta + D dDelta) - tau_fric_m       (eq. 4)
    M(q) qdd + C(q, dq) dq + g(q) = K Delta + D dDelta + tau_ext   (eq. 5)
    Delta = T theta_m - q                                          (eq. 6)

* The links: the Pinocchio model's kinematic tree as nested bodies, each at its
  joint placement (position and quaternion), with the link's mass, centre of mass
  and rotational inertia about the centre of mass (principal moments and axes),
  and one hinge (or slide) joint on the Pinocchio joint's axis. Pinocchio's ``armature`` becomes the joint's
  armature (Pinocchio adds it to ``M`` as MuJoCo does). Gravity is the Pinocchio
  model's. The URDF's ranges are written with ``limited="false"``: flexjoint's
  simulator enforces no joint limits, neither does this model.
* The motors: one body per motor, fixed to the world, with one hinge joint whose
  ``armature`` is ``J_m`` [kg m^2]. The body itself is a point mass of
  ``1e-9`` kg on the axis with a ``1e-12`` kg m^2 rotational inertia, so the
  rotor inertia is the armature (relative error below ``1e-10``) and gravity has no
  moment on it. Rotors are not carried by the links: their gyroscopic coupling is
  neglected, as in the reduced flexible-joint model flexjoint uses.
* The elastic joints: fixed tendons on ``Delta = T theta_m - q``. Per joint group
  ``K_i = V diag(k) V^T`` and ``D_i = U diag(d) U^T``; one tendon per eigenvector
  ``v`` of ``K_i``, with coefficients ``v^T T_i`` on the group's motor joints and
  ``-v`` on its link joints, ``stiffness`` ``k_j`` and ``springlength`` 0; one tendon
  per eigenvector ``u`` of ``D_i`` likewise, with ``damping`` ``d_j``. A fixed
  tendon of length ``L = c^T qpos`` with stiffness ``k`` applies ``-k L c`` to the
  joints, so the tendons together apply ``+(K Delta + D dDelta)`` to the link joints
  and ``-T^T (K Delta + D dDelta)`` to the motor joints: eq. 4 and 5 exactly.
* Motor friction (``friction=True``): MuJoCo's own, ``damping`` ``f_v`` [N m s/rad]
  (viscous) and ``frictionloss`` ``f_c`` [N m] (Coulomb, a soft constraint solved
  with the dynamics, not flexjoint's Karnopp stick band). Its reference time
  constant ``solreffriction`` is two time steps, the stiffest MuJoCo accepts: with
  its default, 0.02 s, a motor creeps against friction for tens of milliseconds,
  far from the Coulomb law (docs/mujoco.md has the figures). The load-dependent term
  ``mu |tau_m|`` of eq. 14 is no MuJoCo feature and is **not** in the model: a
  loop that needs it adds ``-mu |tau_m| sign(dtheta_m)`` through ``qfrc_applied``.

The motor torques ``u_m`` are not actuators: write them to ``qfrc_applied`` at the
motor dofs. The document is built as an :mod:`xml.etree.ElementTree` tree (attributes in the
order written, indented by two spaces, two comments that say what the motors and tendons are).
This module writes text and does not import MuJoCo; load the result
with ``mujoco.MjModel.from_xml_string``.
"""

from __future__ import annotations

import math
from typing import Any
from xml.etree import ElementTree as ET

import numpy as np

from .._checks import FloatArray
from ..errors import ValidationError
from .pinocchio_model import PinocchioModel
from .robot import FlexibleJointRobot

__all__ = ["INTEGRATORS", "to_mjcf"]

INTEGRATORS = ("RK4", "implicitfast", "implicit", "Euler")
"""MuJoCo's integrators, as MJCF spells them."""

_ROTOR_MASS = 1e-9  # [kg], on the motor axis
_ROTOR_INERTIA = 1e-12  # [kg m^2], each principal axis

_REVOLUTE_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}
_PRISMATIC_AXES = {"JointModelPX": (1.0, 0.0, 0.0), "JointModelPY": (0.0, 1.0, 0.0), "JointModelPZ": (0.0, 0.0, 1.0)}


def _num(x: float) -> str:
    """A float written so that it reads back exactly (shortest round-trip repr)."""
    v = float(x)
    return "0" if v == 0.0 else repr(v)


def _vec(x: Any) -> str:
    return " ".join(_num(v) for v in np.asarray(x, dtype=float).ravel())


def _quaternion(R: FloatArray) -> FloatArray:
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix (Shepperd's method)."""
    t = float(np.trace(R))
    if t > 0.0:
        s = 2.0 * math.sqrt(t + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + R[i, i] - R[j, j] - R[k, k], 0.0))
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    quat = np.array(q)
    quat /= np.linalg.norm(quat)
    return quat if quat[0] >= 0.0 else -quat


def _inertia(I_c: FloatArray) -> dict[str, str]:
    """MJCF attributes of a rotational inertia about the centre of mass [kg m^2].

    A diagonal one as ``diaginertia``; otherwise its principal moments and axes
    (``diaginertia`` and ``quat``), from NumPy's eigendecomposition: MuJoCo would
    diagonalise a ``fullinertia`` itself, MuJoCo 3.2 to only about 1e-9 relative.
    """
    I_c = 0.5 * (I_c + I_c.T)
    if not np.any(I_c - np.diag(np.diag(I_c))):
        return {"diaginertia": _vec(np.diag(I_c))}
    moments, R = np.linalg.eigh(I_c)
    if np.linalg.det(R) < 0.0:
        R[:, 2] = -R[:, 2]  # a proper rotation: the principal axes as a right-handed frame
    return {"quat": _vec(_quaternion(R)), "diaginertia": _vec(moments)}


def _joint_kind(joint: Any, name: str) -> tuple[str, FloatArray]:
    """MJCF joint type and axis (joint frame) of a one-DOF Pinocchio joint."""
    short = joint.shortname()
    if short in _REVOLUTE_AXES:
        return "hinge", np.array(_REVOLUTE_AXES[short])
    if short in _PRISMATIC_AXES:
        return "slide", np.array(_PRISMATIC_AXES[short])
    if short in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        axis = np.asarray(joint.extract().axis, dtype=float)
        return ("hinge" if short.startswith("JointModelRevolute") else "slide"), axis
    raise ValidationError(  # pragma: no cover - PinocchioModel admits only one-DOF joints, all of these kinds
        "robot.rigid_body", f"revolute or prismatic joints for MJCF (joint {name!r})", f"a {short} joint"
    )


def _eigen(A: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Eigenvalues and orthonormal eigenvectors (columns) of a symmetric matrix."""
    w, V = np.linalg.eigh(0.5 * (A + A.T))
    return w, V


def to_mjcf(
    robot: FlexibleJointRobot,
    *,
    timestep: float = 1.0 / 3000.0,
    integrator: str = "RK4",
    friction: bool = True,
) -> str:
    """The robot as MJCF text: links, motors, elastic joints as tendons (module doc).

    Parameters
    ----------
    robot
        A robot whose ``rigid_body`` is a :class:`~flexjoint.model.pinocchio_model.PinocchioModel`.
    timestep
        MuJoCo's time step [s], default one period of a 3 kHz controller.
    integrator
        One of :data:`INTEGRATORS`. ``"RK4"`` (default) is the explicit fourth-order
        Runge-Kutta, like flexjoint's simulator; ``"implicitfast"`` is first order with
        the damping (``D`` tendons, viscous friction) taken implicitly.
    friction
        Write the motors' viscous (``damping``) and Coulomb (``frictionloss``)
        friction; ``False`` for a frictionless plant.

    Returns
    -------
    str
        The MJCF document. Joint names: the robot's joints for the links,
        ``motor_<joint>`` for motor ``k`` (the motor of joint ``k``, column ``k`` of ``T``).

    Raises
    ------
    ValidationError
        When ``robot.rigid_body`` is not a Pinocchio model, has a joint that is neither
        revolute nor prismatic, or when ``timestep`` or ``integrator`` is invalid.
    """
    rb = robot.rigid_body
    if not isinstance(rb, PinocchioModel):
        raise ValidationError("robot.rigid_body", "a PinocchioModel (a URDF robot) for MJCF", f"a {type(rb).__name__}")
    if not (isinstance(timestep, (int, float)) and math.isfinite(timestep) and timestep > 0.0):
        raise ValidationError("timestep", "a positive time step [s]", repr(timestep))
    if integrator not in INTEGRATORS:
        raise ValidationError("integrator", f"one of {list(INTEGRATORS)}", repr(integrator))
    model = rb.model
    root = ET.Element("mujoco", model=robot.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="false", inertiafromgeom="false")
    option = ET.SubElement(
        root, "option", timestep=_num(timestep), integrator=integrator, gravity=_vec(model.gravity.linear)
    )
    ET.SubElement(option, "flag", contact="disable")
    world = ET.SubElement(root, "worldbody")
    _links(world, model)
    world.append(ET.Comment(" motors: rotor inertia J_m as armature, motor coordinates "))
    _motors(world, robot, timestep, friction)
    root.append(ET.Comment(" elastic joints: Delta = T theta_m - q, one tendon per eigenvector of K_i and of D_i "))
    _tendons(ET.SubElement(root, "tendon"), robot)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def _links(world: ET.Element, model: Any) -> None:
    """The Pinocchio model's kinematic tree as nested bodies under ``world`` (module doc)."""
    names = [model.names[i] for i in range(model.njoints)]
    children: dict[int, list[int]] = {}
    for i in range(1, model.njoints):
        children.setdefault(int(model.parents[i]), []).append(i)
    body_names: dict[int, str] = {}
    for frame in model.frames:
        if getattr(frame.type, "name", str(frame.type)) == "BODY":
            body_names.setdefault(int(frame.parentJoint), frame.name)
    lower, upper = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
    armature = np.asarray(model.armature)

    def body(parent: ET.Element, i: int) -> None:
        placement = model.jointPlacements[i]
        inertia = model.inertias[i]
        kind, axis = _joint_kind(model.joints[i], names[i])
        iq = model.joints[i].idx_q
        lo, hi = float(lower[iq]), float(upper[iq])
        span = {"range": _vec([lo, hi])} if math.isfinite(lo) and math.isfinite(hi) and lo < hi else {}
        element = ET.SubElement(parent, "body", {
            "name": body_names.get(i, f"{names[i]}_body"), "pos": _vec(placement.translation),
            "quat": _vec(_quaternion(np.asarray(placement.rotation))),
        })  # fmt: skip
        ET.SubElement(element, "inertial", {
            "pos": _vec(inertia.lever), "mass": _num(inertia.mass), **_inertia(np.asarray(inertia.inertia)),
        })  # fmt: skip
        ET.SubElement(element, "joint", {
            "name": names[i], "type": kind, "axis": _vec(axis), "limited": "false", **span,
            "armature": _num(armature[model.joints[i].idx_v]), "damping": "0", "frictionloss": "0",
        })  # fmt: skip
        for c in children.get(i, []):
            body(element, c)

    for c in children.get(0, []):
        body(world, c)


def _motors(world: ET.Element, robot: FlexibleJointRobot, timestep: float, friction: bool) -> None:
    """One body per motor under ``world``, its rotor inertia ``J_m`` as the hinge's armature (module doc)."""
    fr = robot.friction
    for k, joint in enumerate(robot.joints):
        f_v, f_c = (fr.viscous[k], fr.coulomb[k]) if friction else (0.0, 0.0)
        rotor = ET.SubElement(world, "body", name=f"rotor_{joint}", pos="0 0 0")
        ET.SubElement(rotor, "inertial", pos="0 0 0", mass=_num(_ROTOR_MASS), diaginertia=_vec([_ROTOR_INERTIA] * 3))
        ET.SubElement(rotor, "joint", {
            "name": f"motor_{joint}", "type": "hinge", "axis": "0 0 1", "limited": "false",
            "armature": _num(robot.motors.inertia[k]), "damping": _num(f_v), "frictionloss": _num(f_c),
            "solreffriction": f"{_num(2.0 * timestep)} 1",
        })  # fmt: skip


def _tendons(tendon: ET.Element, robot: FlexibleJointRobot) -> None:
    """The elastic joints as fixed tendons on ``Delta = T theta_m - q`` under ``tendon`` (module doc)."""
    for gi, g in enumerate(robot.groups):
        motors = [f"motor_{robot.joints[i]}" for i in g.indices]
        links = [robot.joints[i] for i in g.indices]
        for kind, A in (("stiffness", g.stiffness), ("damping", g.damping)):
            w, V = _eigen(A)
            for j in range(w.shape[0]):
                v = V[:, j]
                c_m = v @ g.coupling  # v^T T_i on the motors
                value = _num(max(float(w[j]), 0.0))
                attrs = {"stiffness": value, "springlength": "0"} if kind == "stiffness" else {"damping": value}
                fixed = ET.SubElement(tendon, "fixed", {"name": f"{kind}_g{gi + 1}_{j + 1}", **attrs})
                for jn, c in zip(motors, c_m, strict=True):
                    if c != 0.0:
                        ET.SubElement(fixed, "joint", joint=jn, coef=_num(c))
                for jn, c in zip(links, v, strict=True):
                    if c != 0.0:
                        ET.SubElement(fixed, "joint", joint=jn, coef=_num(-c))
