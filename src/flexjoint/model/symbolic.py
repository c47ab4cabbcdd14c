"""A URDF model as symbolic CasADi functions and as CasADi's C: what the two code generators share.

:class:`URDFSpec` is all the generators read of a URDF rigid body, as plain data
(:meth:`~flexjoint.model.pinocchio_model.PinocchioModel.urdf_spec` builds it): the file, the
model's joints in link order, the locked joints' positions, the gravity vector. From it,
:func:`adam_model` is adam-robotics' symbolic recursive Newton-Euler model of the URDF in CasADi
(the locked joints fixed in the URDF's text at their positions, as Pinocchio's reduced model
fixes them; the model's gravity vector), and :func:`casadi_c` is CasADi's code generator's C of
named functions of it, each defined as CasADi defines a generated function,
``int NAME(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem)``.
No rigid-body algorithm is written here.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ValidationError

__all__ = ["URDFSpec", "adam_model", "casadi_c", "generator_versions"]


@dataclass(frozen=True)
class URDFSpec:
    """What the code generators read of a URDF rigid body.

    Attributes
    ----------
    urdf : pathlib.Path
        The URDF file.
    joints : tuple of str
        The model's joints, in link order.
    locked : tuple of (str, float)
        The URDF's other joints and the positions they are locked at [rad or m].
    gravity : tuple of float
        The gravity vector in the URDF's base frame [m/s^2], shape ``(3,)``.
    joint_kinds : tuple of str
        Pinocchio's name of each joint's kind (``JointModelRZ``, ...), for messages.
    """

    urdf: Path
    joints: tuple[str, ...]
    locked: tuple[tuple[str, float], ...]
    gravity: tuple[float, float, float]
    joint_kinds: tuple[str, ...]

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)

    def key(self) -> bytes:
        """What determines the code generated from this model: the URDF's bytes, the joints, the locked
        joints and gravity (for the cache of compiled code)."""
        facts = [list(self.joints), dict(self.locked), [float(v) for v in self.gravity]]
        return self.urdf.read_bytes() + json.dumps(facts).encode()


def generator_versions() -> list[str]:
    """The versions of adam-robotics and CasADi, which write the code (for the cache of compiled code)."""
    out = []
    for package in ("adam-robotics", "casadi"):
        try:
            out.append(f"{package} {metadata.version(package)}")
        except metadata.PackageNotFoundError:  # pragma: no cover - both are dependencies
            out.append(f"{package} ?")
    return out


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


def adam_model(spec: URDFSpec) -> Any:
    """adam-robotics' CasADi model of the URDF: the model's joints in its order, the locked joints
    fixed in the URDF's text at their positions (adam never sees them move; CasADi folds them in), the
    model's gravity vector."""
    from adam.casadi import KinDynComputations

    locked = dict(spec.locked)
    urdf = _locked_as_fixed(spec.urdf, locked) if locked else str(spec.urdf)
    gravity = np.concatenate([np.asarray(spec.gravity, dtype=float), np.zeros(3)])
    try:
        return KinDynComputations(urdf, list(spec.joints), gravity=gravity)
    except Exception as exc:  # a URDF Pinocchio reads and adam-robotics (urdf_parser_py) not: its errors are its own
        raise ValidationError(
            "robot.rigid_body", "a URDF adam-robotics can read (every joint with its origin, axis and limits)",
            f"{spec.urdf.name} (adam-robotics: {type(exc).__name__}: {' '.join(str(exc).split())[:100]})",
        ) from None  # fmt: skip


def casadi_c(name: str, functions: Sequence[Any]) -> str:
    """CasADi's C of the named CasADi ``functions``, one file (``name`` prefixes CasADi's internal
    symbols): each function defined under its own name with CasADi's calling convention (module doc),
    its work arrays sized by the function's ``sz_arg``, ``sz_res``, ``sz_iw`` and ``sz_w``; ``double``
    numbers, no header, no ``main``, no export attributes."""
    import casadi as cs

    options: dict[str, Any] = {"with_export": False, "with_header": False, "main": False, "casadi_real": "double"}
    gen = cs.CodeGenerator(name, options)
    for f in functions:
        gen.add(f)
    return str(gen.dump())
