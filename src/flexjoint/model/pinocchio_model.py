"""Rigid-body dynamics from a URDF with Pinocchio: a :class:`~flexjoint.model.rigid.RigidBody`.

``M(q)`` by the composite rigid-body algorithm, ``C(q, dq) dq`` as Pinocchio's
non-linear effects minus gravity, ``g(q)`` by the generalised gravity, and
``dg/dq`` by Pinocchio's analytic gravity derivatives (not finite differences).
The model file's joint names are matched to the URDF's by name; the robot's link
order is the model file's, whatever the URDF's order.

The model's joints must be one-degree-of-freedom joints of the URDF (revolute,
prismatic, continuous). A URDF's other joints (a gripper's fingers, a tool changer)
are *locked*: Pinocchio's reduced model (``buildReducedModel``) fixes them at given
positions and keeps their links' masses and inertias, rigidly attached. The position
of a locked joint is ``locked[name]`` [rad or m], by default 0, or the nearest limit
where 0 is outside them (a finger closed to its stop).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import FloatArray, as_vector
from ..errors import ModelFileError, ValidationError
from .rigid import GravityCode, RigidBody
from .symbolic import URDFSpec

__all__ = ["PinocchioModel"]


def _pin() -> Any:
    try:
        import pinocchio
    except ImportError as exc:  # pragma: no cover - pin is a dependency
        raise ModelFileError(
            "pinocchio", "", f"Pinocchio (PyPI package 'pin') is needed for URDF models ({exc})"
        ) from None
    return pinocchio


def _lock_others(
    pin: Any, model: Any, path: Path, joints: Sequence[str], locked: dict[str, float]
) -> tuple[Any, dict[str, float]]:
    """The reduced model with every URDF joint that is not in ``joints`` locked, and the positions used."""
    names = [model.names[i] for i in range(1, model.njoints)]
    for name in locked:
        if name in joints:
            raise ValidationError(f"locked.{name}", "a URDF joint that is not the model's", "one of the model's joints")
        if name not in names:
            raise ValidationError(f"locked.{name}", f"a joint of the URDF (it has {names})", repr(name))
    extra = [nm for nm in names if nm not in joints]
    if not extra:
        return model, {}
    q_ref = pin.neutral(model)
    used: dict[str, float] = {}
    for name in extra:
        jid = model.getJointId(name)
        jm = model.joints[jid]
        if jm.nv != 1:
            raise ValidationError(
                f"locked.{name}", "a one-degree-of-freedom URDF joint to lock (list it in the model or fix it in "
                "the URDF)", f"a {jm.shortname()} joint with {jm.nv} degrees of freedom",
            )  # fmt: skip
        lo, hi = float(model.lowerPositionLimit[jm.idx_q]), float(model.upperPositionLimit[jm.idx_q])
        bounded = jm.nq == 1 and np.isfinite(lo) and np.isfinite(hi) and lo <= hi
        if name in locked:
            v = float(locked[name])
            if not np.isfinite(v):
                raise ValidationError(f"locked.{name}", "a finite position [rad or m]", repr(locked[name]))
            if bounded and not (lo <= v <= hi):
                raise ValidationError(
                    f"locked.{name}", f"a position within the joint's limits [{lo:g}, {hi:g}]", f"{v:g}"
                )
        else:
            v = float(np.clip(0.0, lo, hi)) if bounded else 0.0
        if jm.nq == 1:
            q_ref[jm.idx_q] = v
        else:  # a continuous joint: (cos, sin)
            q_ref[jm.idx_q : jm.idx_q + 2] = (np.cos(v), np.sin(v))
        used[name] = v
    ids = [model.getJointId(name) for name in extra]
    return pin.buildReducedModel(model, ids, q_ref), used


def _positive_or_inf(values: FloatArray) -> FloatArray:
    """``values`` with every entry that is not a positive finite number made ``inf`` (no limit)."""
    v = np.array(values, dtype=float)
    return np.where(np.isfinite(v) & (v > 0.0), v, np.inf)


#: The heaviest link accepted [kg] and the largest inertia entry [kg m^2]: far beyond any robot arm
MAX_LINK_MASS = 1e6
MAX_LINK_INERTIA = 1e6
#: The largest gravity accepted [m/s^2]: 100 g, beyond any planet's surface (Jupiter's is 25 m/s^2) and any
#: centrifuge a robot is tested in; 1e12 overflowed the sampled loop of the design
MAX_GRAVITY = 1e3


def check_gravity(gravity: object, name: str = "gravity") -> FloatArray:
    """A gravity vector [m/s^2], shape ``(3,)``: three finite numbers of length at most :data:`MAX_GRAVITY`.

    Raises
    ------
    ValidationError
        Naming ``name``, for anything else.
    """
    g = as_vector(gravity, name, 3)
    size = float(np.linalg.norm(g))
    if size > MAX_GRAVITY:
        raise ValidationError(name, f"a gravity vector up to {MAX_GRAVITY:g} m/s^2 long (100 g)",
                              f"|g| = {size:.3g} m/s^2")  # fmt: skip
    return g


def check_urdf(path: Path) -> None:
    """Refuse a URDF whose numbers are not a rigid body's (named by link or joint and attribute): every
    ``mass`` a finite number in ``[0, MAX_LINK_MASS]`` kg, every inertia entry finite, a link with mass a
    positive semidefinite inertia tensor, some mass in all; every joint ``origin`` finite and ``axis`` a
    finite direction of length at least 1e-6."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError, RecursionError) as exc:
        raise ModelFileError(str(path), "", f"not a readable URDF ({' '.join(str(exc).split())[:120]})") from None
    total = 0.0
    for link in root.iter("link"):
        name = link.get("name", "?")
        inertial = link.find("inertial")
        if inertial is None:
            continue
        where = f"link {name!r} inertial"
        mass_el = inertial.find("mass")
        text = None if mass_el is None else mass_el.get("value")
        try:
            mass = float(text) if text is not None else float("nan")
        except ValueError:
            raise ModelFileError(str(path), f"{where}.mass", f"expected a mass [kg], got {text!r}") from None
        if not (np.isfinite(mass) and 0.0 <= mass <= MAX_LINK_MASS):
            raise ModelFileError(str(path), f"{where}.mass",
                                 f"expected a mass in [0, {MAX_LINK_MASS:g}] kg, got {text!r}")  # fmt: skip
        el = inertial.find("inertia")
        values = {}
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            raw = None if el is None else el.get(key)
            try:
                v = float(raw) if raw is not None else 0.0
            except ValueError:
                raise ModelFileError(str(path), f"{where}.inertia.{key}",
                                     f"expected a number [kg m^2], got {raw!r}") from None  # fmt: skip
            if not (np.isfinite(v) and abs(v) <= MAX_LINK_INERTIA):
                expected = f"expected a finite inertia up to {MAX_LINK_INERTIA:g} kg m^2, got {raw!r}"
                raise ModelFileError(str(path), f"{where}.inertia.{key}", expected)
            values[key] = v
        I = np.array([[values["ixx"], values["ixy"], values["ixz"]], [values["ixy"], values["iyy"], values["iyz"]],
                      [values["ixz"], values["iyz"], values["izz"]]])  # fmt: skip
        if mass > 0.0 and np.linalg.eigvalsh(I)[0] < -1e-9 * max(float(np.max(np.abs(I))), 1e-12):
            raise ModelFileError(str(path), f"{where}.inertia", "expected a positive semidefinite inertia tensor, got "
                                 f"principal moments {np.round(np.linalg.eigvalsh(I), 9).tolist()}")  # fmt: skip
        total += mass
    if total <= 0.0:
        raise ModelFileError(str(path), "inertial", "expected links with mass, got a total mass of 0 kg")
    parents = {child: parent for parent in root.iter() for child in parent}
    for el in [*root.iter("origin"), *root.iter("axis")]:
        owner = parents.get(el)
        while owner is not None and owner.tag not in ("joint", "link"):
            owner = parents.get(owner)
        name = "?" if owner is None else owner.get("name", "?")
        kind = "?" if owner is None else owner.tag
        for attr in ("xyz", "rpy") if el.tag == "origin" else ("xyz",):
            tag = el.tag if owner is None or parents.get(el) is owner else f"{parents[el].tag}.{el.tag}"
            raw = el.get(attr)
            if raw is None:
                continue
            try:
                vec = np.array([float(x) for x in raw.split()])
            except ValueError:
                vec = np.array([np.nan])
            if vec.shape != (3,) or not np.all(np.isfinite(vec)) or np.max(np.abs(vec)) > 1e6:
                raise ModelFileError(str(path), f"{kind} {name!r} {tag}.{attr}", f"expected three finite numbers, "
                                     f"got {raw!r}")  # fmt: skip
            if el.tag == "axis" and float(np.linalg.norm(vec)) < 1e-6:
                raise ModelFileError(str(path), f"{kind} {name!r} axis.xyz", f"expected a direction, got {raw!r} "
                                     "(length below 1e-6)")  # fmt: skip


class PinocchioModel(RigidBody):
    """Link-side dynamics of a URDF robot.

    Parameters
    ----------
    urdf
        Path of the URDF file.
    joints
        The robot's joint names, in link order; each must be a one-DOF joint of the URDF.
    gravity
        Gravity vector in the URDF's base frame [m/s^2], default ``(0, 0, -9.81)``; at most
        :data:`MAX_GRAVITY` long.
    locked
        Positions [rad or m] of URDF joints that are not the model's (module doc); the others
        are locked at their default.
    """

    def __init__(
        self,
        urdf: str | Path,
        joints: Sequence[str],
        gravity: Sequence[float] = (0.0, 0.0, -9.81),
        locked: Mapping[str, float] | None = None,
    ) -> None:
        g = check_gravity(gravity)
        pin = _pin()
        self._pin = pin
        path = Path(urdf)
        if not path.is_file():
            raise ModelFileError(str(path), "", "no such URDF file")
        check_urdf(path)  # Pinocchio reads a mass of "nan" or "abc" without a word
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (ValueError, RuntimeError) as exc:
            raise ModelFileError(str(path), "", f"not a readable URDF ({exc})") from None
        self.urdf = path
        self.joints = tuple(joints)
        names = [model.names[i] for i in range(1, model.njoints)]
        unknown = [j for j in self.joints if j not in names]
        if unknown:
            raise ModelFileError(
                str(path), "joints", f"the model's joints {unknown} are not in the URDF (it has {names})"
            )
        model, self.locked = _lock_others(pin, model, path, self.joints, dict(locked or {}))
        names = [model.names[i] for i in range(1, model.njoints)]
        for j in self.joints:
            jid = model.getJointId(j)
            if model.joints[jid].nq != 1 or model.joints[jid].nv != 1:
                raise ModelFileError(str(path), "joints", f"joint {j!r} is not a one-degree-of-freedom joint")
        model.gravity.linear = g
        self.model = model
        self.data = model.createData()
        # permutation between the model file's link order and Pinocchio's velocity order
        self._idx = np.array([model.joints[model.getJointId(j)].idx_v for j in self.joints])
        self._iq = np.array([model.joints[model.getJointId(j)].idx_q for j in self.joints])
        self._q = np.zeros(model.nq)
        self._v = np.zeros(model.nv)
        # the model file's order equals Pinocchio's: no permutation needed on the hot path
        self._lower = np.tril_indices(model.nv, -1)  # Pinocchio fills the upper triangles of M and M^-1
        self._identity = bool(np.array_equal(self._idx, np.arange(model.nv)) and np.array_equal(self._iq, self._idx))
        self._check_inertia(path)
        # views into Pinocchio's data (its properties return views, its functions copies)
        self._minv_view = self.data.Minv
        self._nle_view = self.data.nle
        self._frame_ids: dict[str, int] = {}

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Pickled as what builds it (the URDF's path, the joints, gravity, the locked joints), so that
        a robot travels to worker processes (Dask, multiprocessing) and is rebuilt there."""
        gravity = tuple(float(v) for v in self.model.gravity.linear)
        return (PinocchioModel, (str(self.urdf), self.joints, gravity, dict(self.locked)))

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)

    def _set(self, q: FloatArray, dq: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
        self._q[self._iq] = q
        if dq is not None:
            self._v[self._idx] = dq
        else:
            self._v[:] = 0.0
        return self._q, self._v

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """``M(q)`` [kg m^2], shape ``(n, n)``, symmetric (CRBA fills the upper triangle)."""
        qq, _ = self._set(q)
        M = np.array(self._pin.crba(self.model, self.data, qq))
        M[self._lower] = M.T[self._lower]
        return M if self._identity else np.asarray(M[np.ix_(self._idx, self._idx)])

    def nonlinear_effects(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """``C(q, dq) dq`` [N m], shape ``(n,)`` (Pinocchio's non-linear effects minus gravity)."""
        qq, vv = self._set(q, dq)
        nle = self._pin.nonLinearEffects(self.model, self.data, qq, vv)
        g = self._pin.computeGeneralizedGravity(self.model, self.data, qq)
        return np.asarray((nle - g)[self._idx])

    def coriolis_transpose(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """``C(q, dq)^T dq`` [N m], shape ``(n,)``, from Pinocchio's Coriolis matrix (``dM/dt = C + C^T``)."""
        qq, vv = self._set(q, dq)
        C = self._pin.computeCoriolisMatrix(self.model, self.data, qq, vv)
        return np.asarray((C.T @ vv)[self._idx])

    def gravity(self, q: FloatArray) -> FloatArray:
        """``g(q)`` [N m], shape ``(n,)``."""
        if self._identity:  # the controller's hot path: no index arrays (Pinocchio returns a fresh array)
            self._q[:] = q
            return np.asarray(self._pin.computeGeneralizedGravity(self.model, self.data, self._q))
        qq, _ = self._set(q)
        return np.asarray(self._pin.computeGeneralizedGravity(self.model, self.data, qq)[self._idx])

    def gravity_jacobian(self, q: FloatArray) -> FloatArray:
        """``dg/dq`` [N m/rad], shape ``(n, n)``, from Pinocchio's analytic derivatives."""
        qq, _ = self._set(q)
        G = self._pin.computeGeneralizedGravityDerivatives(self.model, self.data, qq)
        return np.asarray(G[np.ix_(self._idx, self._idx)])

    def frames(self) -> tuple[str, ...]:
        """The URDF's frames (links, joints, locked joints' frames), without Pinocchio's ``universe``."""
        return tuple(f.name for f in self.model.frames if f.name != "universe")

    def _frame_id(self, frame: str) -> int:
        known = self._frame_ids.get(frame) if isinstance(frame, str) else None
        if known is not None:
            return known
        if not isinstance(frame, str) or frame == "universe" or not self.model.existFrame(frame):
            names = self.frames()
            raise ValidationError("frame", f"a frame of the URDF {self.urdf.name} ({len(names)} frames, the last "
                                  f"{', '.join(names[-3:])})", repr(frame))  # fmt: skip
        self._frame_ids[frame] = int(self.model.getFrameId(frame))
        return self._frame_ids[frame]

    def frame_pose(self, q: FloatArray, frame: str) -> tuple[FloatArray, FloatArray]:
        """The position [m] and rotation matrix of ``frame`` in the URDF's base frame at ``q`` [rad]."""
        fid = self._frame_id(frame)
        qq, _ = self._set(q)
        self._pin.framesForwardKinematics(self.model, self.data, qq)
        placement = self.data.oMf[fid]
        return np.array(placement.translation), np.array(placement.rotation)

    def frame_jacobian(self, q: FloatArray, frame: str) -> FloatArray:
        """``(6, n)``: the linear velocity [m/s] of the frame's origin and its angular velocity [rad/s] per joint
        velocity, in the base frame's axes (Pinocchio's ``LOCAL_WORLD_ALIGNED``)."""
        fid = self._frame_id(frame)
        qq, _ = self._set(q)
        J = self._pin.computeFrameJacobian(self.model, self.data, qq, fid, self._pin.LOCAL_WORLD_ALIGNED)
        return np.asarray(J[:, self._idx])

    def potential_energy(self, q: FloatArray) -> float:
        """``U_g(q)`` [J] with ``g = dU_g/dq``."""
        qq, _ = self._set(q)
        return float(self._pin.computePotentialEnergy(self.model, self.data, qq))

    def link_terms(self, q: FloatArray, dq: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(M^-1, C dq + g, dg/dq)`` at one state, for the simulator's per-period update.

        Three Pinocchio calls: the inverse mass matrix by the articulated-body
        algorithm (no factorisation of ``M``), the non-linear effects (Coriolis,
        centrifugal and gravity together) and the analytic gravity derivatives.
        """
        pin = self._pin
        qq, vv = self._set(q, dq)
        Mi = np.array(pin.computeMinverse(self.model, self.data, qq))
        Mi[self._lower] = Mi.T[self._lower]
        b = pin.nonLinearEffects(self.model, self.data, qq, vv)
        G = pin.computeGeneralizedGravityDerivatives(self.model, self.data, qq)
        if self._identity:
            return Mi, np.array(b), np.array(G)
        ix = np.ix_(self._idx, self._idx)
        return Mi[ix], np.asarray(b[self._idx]), np.asarray(G[ix])

    def _check_inertia(self, path: Path) -> None:
        """Refuse a URDF whose joints move no inertia somewhere: ``M(q)`` positive definite and finite at the
        limits' mid-point (point masses on the joint axes, or a degenerate axis, make it singular)."""
        lo, hi = self.joint_limits()
        q0 = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
        M = self.mass_matrix(q0)
        ev = np.linalg.eigvalsh(M) if np.all(np.isfinite(M)) else np.array([np.nan])
        if not np.all(np.isfinite(ev)) or ev[0] <= 1e-12 * max(float(ev[-1]), 1e-300):
            raise ModelFileError(
                str(path), "inertial", f"expected links whose joints each move some inertia (M(q) positive definite), "
                f"got M(q) with smallest eigenvalue {float(ev[0]):.3g} kg m^2 at the mid-range configuration",
            )  # fmt: skip

    def period_terms(self, q: FloatArray, dq: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`link_terms` without copies, for the simulator's per-period update.

        Returns Pinocchio's own buffers: ``M^-1`` with only its **upper triangle**
        filled and ``C dq + g`` are views into the model's data, valid until the next
        call on this model; ``dg/dq`` is a fresh array. ``q`` and ``dq`` are passed to
        Pinocchio as they are (contiguous float64, link order). When the model file's
        joint order differs from the URDF's, this is :meth:`link_terms`.
        """
        if not self._identity:
            return self.link_terms(q, dq)
        pin, model, data = self._pin, self.model, self.data
        pin.computeMinverse(model, data, q)
        pin.nonLinearEffects(model, data, q, dq)
        return self._minv_view, self._nle_view, pin.computeGeneralizedGravityDerivatives(model, data, q)

    def forward_dynamics(self, q: FloatArray, dq: FloatArray, tau: FloatArray) -> FloatArray:
        """``qdd = M^-1 (tau - C dq - g)`` [rad/s^2] by the articulated-body algorithm, shape ``(n,)``."""
        qq, vv = self._set(q, dq)
        t = np.zeros(self.model.nv)
        t[self._idx] = tau
        return np.asarray(self._pin.aba(self.model, self.data, qq, vv, t)[self._idx])

    def inverse_dynamics(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        """``M ddq + C dq + g`` [N m] by the recursive Newton-Euler algorithm, shape ``(n,)``."""
        qq, vv = self._set(q, dq)
        a = np.zeros(self.model.nv)
        a[self._idx] = ddq
        return np.asarray(self._pin.rnea(self.model, self.data, qq, vv, a)[self._idx])

    def payload_regressor(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        """The joint torques [N m] per unit of a payload's mass [kg], first moments ``m c`` [kg m] and second
        moments about the joint's origin [kg m^2] (``xx, xy, yy, xz, yz, zz``) on the last joint's body (in that
        joint's frame), shape ``(n, 10)``: that body's block of Pinocchio's joint-torque regressor
        (``M ddq + C dq + g`` is linear in each body's inertial parameters).

        Parameters
        ----------
        q, dq, ddq
            Joint positions [rad], velocities [rad/s] and accelerations [rad/s^2], shape ``(n,)`` each.
        """
        qq, vv = self._set(q, dq)
        a = np.zeros(self.model.nv)
        a[self._idx] = ddq
        Y = self._pin.computeJointTorqueRegressor(self.model, self.data, qq, vv, a)
        last = max(self.model.getJointId(j) for j in self.joints)
        return np.asarray(Y[np.ix_(self._idx, np.arange(10 * (last - 1), 10 * last))])

    def inverse_dynamics_rate(self, q: FloatArray, dq: FloatArray, ddq: FloatArray, dddq: FloatArray) -> FloatArray:
        """``d/dt (M ddq + C dq + g) = dtau/dq dq + dtau/ddq ddq + M dddq`` [N m/s] from Pinocchio's
        analytic RNEA derivatives, shape ``(n,)``."""
        pin = self._pin
        qq, vv = self._set(q, dq)
        a = np.zeros(self.model.nv)
        a[self._idx] = ddq
        dtau_dq, dtau_dv, M = pin.computeRNEADerivatives(self.model, self.data, qq, vv, a)
        M = np.triu(M) + np.triu(M, 1).T
        ix = np.ix_(self._idx, self._idx)
        dq_, ddq_, dddq_ = (np.asarray(v, dtype=float) for v in (dq, ddq, dddq))
        return np.asarray(dtau_dq[ix] @ dq_ + dtau_dv[ix] @ ddq_ + M[ix] @ dddq_)

    def total_mass(self) -> float:
        """Sum of the link masses [kg]."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    def joint_limits(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper position limits from the URDF [rad], shape ``(n,)`` each."""
        lo = np.asarray(self.model.lowerPositionLimit)[self._iq]
        hi = np.asarray(self.model.upperPositionLimit)[self._iq]
        return lo.copy(), hi.copy()

    def effort_limits(self) -> FloatArray:
        """The URDF's ``<limit effort>`` per joint [N m], shape ``(n,)``; ``inf`` where it is absent (a
        continuous joint without ``<limit>``), zero or not finite (a URDF's "unknown")."""
        return _positive_or_inf(np.asarray(self.model.effortLimit)[self._idx])

    def velocity_limits(self) -> FloatArray:
        """The URDF's ``<limit velocity>`` per joint [rad/s], shape ``(n,)``; ``inf`` where it is absent,
        zero or not finite."""
        return _positive_or_inf(np.asarray(self.model.velocityLimit)[self._idx])

    def gravity_batch(self, q: FloatArray) -> FloatArray:
        """``g`` row by row [N m], shape ``(N, n)``: from the compiled code once it is built
        (:meth:`compiled_terms`, one call for all rows), else Pinocchio once per run of equal rows."""
        compiled = getattr(self, "_compiled", None)
        if compiled is not None:
            return np.asarray(compiled.gravity_batch(q))
        return super().gravity_batch(q)

    def urdf_spec(self) -> URDFSpec:
        """What the code generators read of this model (:class:`~flexjoint.model.symbolic.URDFSpec`): the
        URDF, the joints, the locked joints' positions, the gravity vector, the joints' kinds."""
        gravity = tuple(float(v) for v in self.model.gravity.linear)
        kinds = tuple(self.model.joints[self.model.getJointId(j)].shortname() for j in self.joints)
        return URDFSpec(self.urdf, self.joints, tuple(self.locked.items()), (gravity[0], gravity[1], gravity[2]), kinds)

    def compiled_terms(self) -> Any:
        """The URDF's rigid-body terms compiled (:class:`~flexjoint.model.rigid_body_code.CompiledRigidBody`),
        built once per URDF and joint selection and cached on disk; kept on this model."""
        if getattr(self, "_compiled", None) is None:
            from .rigid_body_code import CompiledRigidBody

            self._compiled = CompiledRigidBody(self.urdf_spec(), self)
        return self._compiled

    def gravity_c_code(self) -> GravityCode:
        """The URDF's gravity as C, generated by CasADi from adam-robotics' model
        (:func:`~flexjoint.model.gravity_code.urdf_gravity_code`), checked against this model's."""
        from .gravity_code import urdf_gravity_code

        return urdf_gravity_code(self.urdf_spec(), self)

    def impedance_c_code(self, frame: str | None = None) -> GravityCode:
        """``g``, ``dg/dq`` and, for a ``frame``, its pose, Jacobian and ``M(q)`` as C, generated by CasADi from
        adam-robotics' model (:func:`~flexjoint.model.impedance_code.urdf_impedance_code`), checked against this
        model's.

        Parameters
        ----------
        frame
            The frame of a Cartesian law, or ``None``.
        """
        from .impedance_code import urdf_impedance_code

        return urdf_impedance_code(self.urdf_spec(), self, frame)

    def collision_c_code(self) -> GravityCode:
        """``M(q)`` and ``C(q, dq)^T dq`` as C for the exported collision observer, generated by CasADi from
        adam-robotics' model (:func:`~flexjoint.model.collision_code.urdf_collision_code`), checked against this
        model's."""
        from .collision_code import urdf_collision_code

        return urdf_collision_code(self.urdf_spec(), self)

    def model_file_entry(self, base_dir: Path | None = None) -> dict[str, Any]:
        """``{"kind": "urdf", "path": ..., "gravity": [...]}``; the path relative to ``base_dir`` when given."""
        urdf = self.urdf.resolve()
        path = os.path.relpath(urdf, base_dir.resolve()) if base_dir is not None else str(urdf)
        entry: dict[str, Any] = {"kind": "urdf", "path": path, "gravity": [float(v) for v in self.model.gravity.linear]}
        if self.locked:
            entry["locked"] = dict(self.locked)
        return entry

    def describe(self) -> dict[str, Any]:
        """The model-file entry with the joints and the total mass [kg]."""
        return {**self.model_file_entry(None), "joints": list(self.joints), "total_mass_kg": self.total_mass()}

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PinocchioModel):
            return NotImplemented
        return (
            self.urdf.resolve() == other.urdf.resolve() and self.joints == other.joints and self.locked == other.locked
        )

    __hash__ = None  # type: ignore[assignment]
