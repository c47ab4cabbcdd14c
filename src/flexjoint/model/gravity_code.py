"""The gravity torque ``g(q)`` of eq. 39 as C code for the exported controller, generated from the model.

:meth:`~flexjoint.model.rigid.RigidBody.gravity_c_code` is the interface (``None`` for a
rigid body without a generator); the two generators:

* A constant-inertia model (:class:`~flexjoint.model.rigid.ConstantInertia`, the paper's
  test-bed): ``g_i(q) = a_i sin(q_i)``, written out with the amplitudes ``a`` [N m].
* A URDF robot (:class:`~flexjoint.model.pinocchio_model.PinocchioModel`): adam-robotics
  builds the symbolic recursive Newton-Euler gravity of the URDF in CasADi, and CasADi's
  code generator writes it as straight-line C. No rigid-body algorithm is written here:
  this module only fixes the locked joints at their positions (as Pinocchio's reduced
  model does), sets the model's gravity vector, and wraps CasADi's function body in a
  ``static void fj_gravity(const double q[FJ_N], double g[FJ_N])`` with the model's link
  order.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ValidationError

if TYPE_CHECKING:
    from .pinocchio_model import PinocchioModel

__all__ = ["GravityCode", "adam_model", "c_double", "constant_inertia_gravity_code", "urdf_gravity_code"]


@dataclass(frozen=True)
class GravityCode:
    """C99 source of ``static void fj_gravity(const double q[FJ_N], double g[FJ_N])`` [rad] -> [N m].

    Attributes
    ----------
    source : str
        The function, ready to paste after ``#include <math.h>`` and ``FJ_N``.
    origin : str
        One line on how it was made (for the file's comment).
    """

    source: str
    origin: str


def c_double(x: float) -> str:
    """A C double literal that reads back to the same double (the shortest round-trip decimal)."""
    s = repr(float(x))
    return s if any(ch in s for ch in ".en") else s + ".0"


def constant_inertia_gravity_code(a: np.ndarray) -> GravityCode:
    """``g_i(q) = a_i sin(q_i)`` with the amplitudes ``a`` [N m], shape ``(n,)``."""
    lines = [f"    g[{i}] = {c_double(v)} * sin(q[{i}]);" for i, v in enumerate(np.asarray(a, dtype=float))]
    return GravityCode(
        "static void fj_gravity(const double q[FJ_N], double g[FJ_N])\n{\n" + "\n".join(lines) + "\n}\n",
        "g_i(q) = a_i sin(q_i) of the constant-inertia model",
    )


def _locked_as_fixed(urdf: Path, locked: dict[str, float]) -> str:
    """The URDF's text with every locked joint made a fixed joint at its position: its origin
    becomes ``origin * motion(position)`` (a translation along the axis for a prismatic joint, a
    rotation about it otherwise), as Pinocchio's reduced model fixes it."""
    from scipy.spatial.transform import Rotation

    tree = ET.parse(urdf)
    for joint in tree.getroot().iter("joint"):
        name = joint.get("name")
        if name not in locked:
            continue
        origin = joint.find("origin")
        xyz = np.array([float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()])
        rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
        axis_el = joint.find("axis")
        axis = np.array([float(v) for v in (axis_el.get("xyz", "1 0 0") if axis_el is not None else "1 0 0").split()])
        axis = axis / np.linalg.norm(axis)
        R0 = Rotation.from_euler("xyz", rpy)  # URDF rpy: fixed axes x, y, z
        if joint.get("type") == "prismatic":
            xyz, R = xyz + R0.apply(axis * locked[name]), R0
        else:
            R = R0 * Rotation.from_rotvec(axis * locked[name])
        for child in list(joint):
            if child.tag in ("origin", "axis", "limit", "mimic", "dynamics", "safety_controller", "calibration"):
                joint.remove(child)
        ET.SubElement(joint, "origin", xyz=" ".join(repr(float(v)) for v in xyz),
                      rpy=" ".join(repr(float(v)) for v in R.as_euler("xyz")))  # fmt: skip
        joint.set("type", "fixed")
    return ET.tostring(tree.getroot(), encoding="unicode")


def adam_model(rb: PinocchioModel) -> Any:
    """adam-robotics' CasADi model of ``rb``'s URDF: the model's joints in its order, the locked joints
    fixed in the URDF text at their positions (adam never sees them move; CasADi folds them in), the
    model's gravity vector."""
    from adam.casadi import KinDynComputations

    locked = dict(rb.locked)
    gravity = np.asarray(rb.model.gravity.linear, dtype=float)
    urdf = _locked_as_fixed(rb.urdf, locked) if locked else str(rb.urdf)
    try:
        return KinDynComputations(urdf, list(rb.joints), gravity=np.concatenate([gravity, np.zeros(3)]))
    except Exception as exc:  # a URDF Pinocchio reads and adam-robotics (urdf_parser_py) not: its errors are its own
        raise ValidationError(
            "robot.rigid_body", "a URDF adam-robotics can read (every joint with its origin, axis and limits)",
            f"{Path(rb.urdf).name} (adam-robotics: {type(exc).__name__}: {' '.join(str(exc).split())[:100]})",
        ) from None  # fmt: skip


def urdf_gravity_code(rb: PinocchioModel) -> GravityCode:
    """The URDF's gravity through adam-robotics and CasADi (module doc), checked against Pinocchio's."""
    import casadi as cs

    locked = dict(rb.locked)
    gravity = np.asarray(rb.model.gravity.linear, dtype=float)
    kd = adam_model(rb)
    n = rb.n
    q = cs.SX.sym("q", n)
    try:
        # adam's floating-base gravity term: 6 base rows, then the joints in the model's order; the base fixed
        g = kd.gravity_term(np.eye(4), q)[6 : 6 + n]
    except ValueError as exc:  # adam-robotics 0.5 cannot build prismatic joints
        kinds = {j: rb.model.joints[rb.model.getJointId(j)].shortname() for j in rb.joints}
        raise ValidationError(
            "robot.rigid_body", "a URDF whose gravity adam-robotics can build (revolute joints)",
            f"{rb.urdf.name} with joints {kinds} (adam-robotics: {exc})",
        ) from None  # fmt: skip
    f = cs.Function("fj_gravity_casadi", [q], [g], {"cse": True})
    _check_against_model(f, rb)
    gen = cs.CodeGenerator("fj_gravity", {"with_export": False, "with_header": False, "casadi_real": "double"})
    gen.add(f)
    body = _function_body(gen.dump())
    wrapped = (
        "static void fj_gravity(const double q[FJ_N], double g[FJ_N])\n{\n"
        "    const double *arg[1];\n    double *res[1];\n    arg[0] = q;\n    res[0] = g;\n"
        f"{body}}}\n"
    )
    what = f"with {', '.join(f'{k} = {v:g}' for k, v in locked.items())} locked" if locked else "no joint locked"
    return GravityCode(
        wrapped,
        f"g(q) generated by CasADi {getattr(cs, '__version__', '')} from adam-robotics' symbolic model of "
        f"{rb.urdf.name} "
        f"(gravity {gravity.tolist()} m/s^2, {what})",
    )


def _check_against_model(f: Any, rb: PinocchioModel) -> None:
    """The generated function equals Pinocchio's ``g(q)`` at seeded configurations within the joint
    ranges (1e-9 of the largest torque), or the export stops: the C code must compute what flexjoint used."""
    lo, hi = rb.joint_ranges()
    rng = np.random.default_rng(0)
    for _ in range(8):
        q = rng.uniform(lo, hi)
        want = np.asarray(rb.gravity(q), dtype=float)
        got = np.asarray(f(q), dtype=float).ravel()
        scale = max(float(np.max(np.abs(want))), 1e-9)
        err = float(np.max(np.abs(got - want)))
        if not err <= 1e-9 * scale:
            raise ValidationError(
                "robot.rigid_body", f"CasADi's gravity of {rb.urdf.name} equal to Pinocchio's",
                f"a difference of {err:.3g} N m at q = {np.round(q, 4).tolist()} rad",
            )  # fmt: skip


def _function_body(code: str) -> str:
    """The statements of CasADi's generated ``casadi_f0`` (its declarations and assignments), without
    the ``return``; every ``casadi_real`` spelled ``double``."""
    match = re.search(r"static int casadi_f0\([^)]*\) \{\n(.*?)\n  return 0;\n\}", code, re.S)
    if match is None:  # pragma: no cover - CasADi's layout changed
        raise RuntimeError("could not find the generated function in CasADi's output")
    body = match.group(1).replace("casadi_real", "double")
    if re.search(r"\b(w|iw|mem|casadi_\w+)\b", body):  # pragma: no cover - a helper or work array appeared
        raise RuntimeError("CasADi's gravity function uses helpers or work arrays this wrapper does not provide")
    return "\n".join("  " + line for line in body.splitlines()) + "\n"

