"""Rigid-body dynamics of the link side, eq. 5 and properties E.1-E.3 of [LeTien2007].

The link side obeys ``M(q) qdd + C(q, dq) dq + g(q) = tau + D K^-1 dtau`` (eq. 5).
:class:`RigidBody` is the one interface through which every layer of flexjoint
reaches the link dynamics: the design (inertia at the worst case), the certificate
(``alpha`` of gravity), the controller (``g(q_d)``), the simulator (the terms of a
control period) and the reports. Implementations: :class:`ConstantInertia` (the
test-bed), :class:`~flexjoint.model.pinocchio_model.PinocchioModel` (a URDF), or a
user's own subclass, which needs only the five abstract members; the others have
defaults written against them. :class:`GravityCode` is the C of ``g(q)`` that
:meth:`RigidBody.gravity_c_code` returns for the exported controller. This module imports
no implementation but its own :class:`ConstantInertia`: the code generators import it.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._ccode import c_double
from .._checks import FloatArray, as_matrix, as_vector, check_positive_definite, check_range, check_smallest_eigenvalue
from ..errors import ValidationError

__all__ = ["ConstantInertia", "GravityCode", "RigidBody", "constant_inertia_gravity_code", "constant_momentum_code"]

#: Relative step of the central differences of the default :meth:`RigidBody.gravity_jacobian`.
GRAVITY_JACOBIAN_STEP = 1e-6
#: Time step [s] of the central difference of the default :meth:`RigidBody.inverse_dynamics_rate`.
INVERSE_DYNAMICS_STEP = 1e-5


@dataclass(frozen=True)
class GravityCode:
    """C99 source of ``static void fj_gravity(const double q[FJ_N], double g[FJ_N])`` [rad] -> [N m]:
    what :meth:`RigidBody.gravity_c_code` returns.

    Attributes
    ----------
    source : str
        The function, ready to paste after ``#include <math.h>`` and ``FJ_N``.
    origin : str
        One line on how it was made (for the file's comment).
    """

    source: str
    origin: str


class RigidBody(abc.ABC):
    """What the link-side dynamics provide (link coordinates, SI units, ``q`` of shape ``(n,)``).

    Subclasses implement :attr:`n`, :meth:`mass_matrix`, :meth:`nonlinear_effects`,
    :meth:`gravity` and :meth:`potential_energy`; everything else has a default that
    uses those and may be overridden for speed or exactness.
    """

    @property
    @abc.abstractmethod
    def n(self) -> int:
        """Number of joints."""

    @abc.abstractmethod
    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """``M(q)`` [kg m^2], shape ``(n, n)``, symmetric positive definite (E.1).

        Parameters
        ----------
        q
            Link positions [rad], shape ``(n,)``.
        """

    @abc.abstractmethod
    def nonlinear_effects(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """``C(q, dq) dq`` [N m], shape ``(n,)``: Coriolis and centrifugal torques, no gravity.

        Parameters
        ----------
        q, dq
            Link positions [rad] and velocities [rad/s], shape ``(n,)`` each.
        """

    @abc.abstractmethod
    def gravity(self, q: FloatArray) -> FloatArray:
        """``g(q) = dU_g/dq`` [N m], shape ``(n,)`` (E.3).

        Parameters
        ----------
        q
            Link positions [rad], shape ``(n,)``.
        """

    @abc.abstractmethod
    def potential_energy(self, q: FloatArray) -> float:
        """``U_g(q)`` [J], with ``g = dU_g/dq``.

        Parameters
        ----------
        q
            Link positions [rad], shape ``(n,)``.
        """

    @staticmethod
    def from_constant_dynamics(mass_matrix: object, gravity_amplitude: object | None = None) -> RigidBody:
        """The rigid body whose :meth:`constant_dynamics` is ``(M, a)``: ``M qdd + a sin(q) = ...``, a
        :class:`ConstantInertia`, for a layer that estimates ``M`` and ``a`` (identification)
        without naming the class.

        Parameters
        ----------
        mass_matrix
            ``M`` [kg m^2], shape ``(n, n)``, symmetric positive definite.
        gravity_amplitude
            ``a`` [N m], shape ``(n,)``; default zeros.
        """
        return ConstantInertia(mass_matrix, gravity_amplitude)

    # ------------------------------------------------------------ with defaults
    def gravity_jacobian(self, q: FloatArray) -> FloatArray:
        """``dg/dq`` [N m/rad], shape ``(n, n)``, symmetric (the Hessian of ``U_g``).

        Default: central differences of :meth:`gravity` with the step
        ``GRAVITY_JACOBIAN_STEP * max(1, |q_j|)``, symmetrised.

        Parameters
        ----------
        q
            Link positions [rad], shape ``(n,)``.
        """
        qv = np.asarray(q, dtype=float)
        n = self.n
        G = np.empty((n, n))
        for j in range(n):
            h = GRAVITY_JACOBIAN_STEP * max(1.0, abs(float(qv[j])))
            qp, qm = qv.copy(), qv.copy()
            qp[j] += h
            qm[j] -= h
            G[:, j] = (np.asarray(self.gravity(qp)) - np.asarray(self.gravity(qm))) / (2.0 * h)
        return 0.5 * (G + G.T)

    def coriolis_transpose(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """``C(q, dq)^T dq`` [N m], shape ``(n,)``, with the ``C`` of ``dM/dt = C + C^T``: the term of the link
        momentum's rate ``dp/dt = C^T dq - g(q) + tau`` (``p = M(q) dq``) that a momentum observer needs.

        Default: ``dM/dt dq - C dq``, ``dM/dt`` along ``dq`` by central differences of :meth:`mass_matrix` (step
        ``1e-6 / max(1, |dq|)`` in time).

        Parameters
        ----------
        q, dq
            Link positions [rad] and velocities [rad/s], shape ``(n,)`` each.
        """
        qv, v = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        h = 1e-6 / max(1.0, float(np.linalg.norm(v)))
        M_dot = (np.asarray(self.mass_matrix(qv + h * v)) - np.asarray(self.mass_matrix(qv - h * v))) / (2.0 * h)
        return np.asarray(M_dot @ v - np.asarray(self.nonlinear_effects(qv, v)))

    def inverse_dynamics(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        """``M(q) ddq + C(q, dq) dq + g(q)`` [N m], shape ``(n,)``: the link torque a motion needs.

        Parameters
        ----------
        q, dq, ddq
            Link positions [rad], velocities [rad/s] and accelerations [rad/s^2], shape ``(n,)`` each.
        """
        return np.asarray(self.mass_matrix(q) @ np.asarray(ddq, dtype=float) + self.nonlinear_effects(q, dq)
                          + self.gravity(q))  # fmt: skip

    def payload_regressor(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray | None:
        """Joint torques [N m] per unit payload mass [kg], first moments ``m c`` [kg m] and second moments about
        the last link's joint frame [kg m^2] (``xx, xy, yy, xz, yz, zz``), shape ``(n, 10)``; ``None`` without bodies.

        Parameters
        ----------
        q, dq, ddq
            Link positions [rad], velocities [rad/s] and accelerations [rad/s^2], shape ``(n,)`` each.
        """
        return None

    def inverse_dynamics_rate(self, q: FloatArray, dq: FloatArray, ddq: FloatArray, dddq: FloatArray) -> FloatArray:
        """The time derivative of :meth:`inverse_dynamics` along the motion [N m/s], shape ``(n,)``.

        Default: a central difference along the motion, ``(F(x + h v) - F(x - h v)) / 2h`` with
        ``x = (q, dq, ddq)``, ``v = (dq, ddq, dddq)`` and ``h = INVERSE_DYNAMICS_STEP`` [s]
        (error ``O(h^2)``, tested against the analytic derivatives of the built-in bodies).

        Parameters
        ----------
        q
            Link positions [rad], shape ``(n,)``.
        dq
            Link velocities [rad/s], shape ``(n,)``.
        ddq
            Link accelerations [rad/s^2], shape ``(n,)``.
        dddq
            Link jerks [rad/s^3], shape ``(n,)``.
        """
        h = INVERSE_DYNAMICS_STEP
        x = [np.asarray(v, dtype=float) for v in (q, dq, ddq)]
        v = [np.asarray(w, dtype=float) for w in (dq, ddq, dddq)]
        plus = self.inverse_dynamics(*(a + h * b for a, b in zip(x, v, strict=True)))
        minus = self.inverse_dynamics(*(a - h * b for a, b in zip(x, v, strict=True)))
        return np.asarray((plus - minus) / (2.0 * h))

    def joint_limits(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper position limits [rad], shape ``(n,)`` each; default none (``-inf``, ``inf``)."""
        return np.full(self.n, -np.inf), np.full(self.n, np.inf)

    def effort_limits(self) -> FloatArray:
        """The largest torque each joint takes [N m] (link side), shape ``(n,)``, ``inf`` where the
        model gives none; default none (all ``inf``). A URDF's ``<limit effort>``: the default of the
        motors' torque limit when the model file has none (:mod:`flexjoint.model.limits`)."""
        return np.full(self.n, np.inf)

    def velocity_limits(self) -> FloatArray:
        """The largest speed of each joint [rad/s] (link side), shape ``(n,)``, ``inf`` where the model
        gives none; default none (all ``inf``). A URDF's ``<limit velocity>``: the built-in scenarios'
        default moves keep within a share of it (:mod:`flexjoint.simulation.moves`)."""
        return np.full(self.n, np.inf)

    def joint_ranges(self) -> tuple[FloatArray, FloatArray]:
        """The box the analyses search [rad], shape ``(n,)`` each: :meth:`joint_limits`, with
        ``[-pi, pi]`` where a joint has no finite limit (the worst case of the design,
        ``alpha`` of the certificate)."""
        lo, hi = self.joint_limits()
        lo = np.where(np.isfinite(lo), lo, -np.pi)
        hi = np.where(np.isfinite(hi), hi, np.pi)
        return np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)

    def gravity_batch(self, q: FloatArray) -> FloatArray:
        """``g`` of many configurations [N m]: ``q`` of shape ``(N, n)`` to shape ``(N, n)``.

        Default: :meth:`gravity` once per run of equal consecutive rows (a reference
        rests most of the time).

        Parameters
        ----------
        q
            Link positions [rad], one configuration per row, shape ``(N, n)``.
        """
        Q = np.asarray(q, dtype=float)
        if Q.shape[0] == 0:
            return np.zeros_like(Q)
        starts = np.flatnonzero(np.concatenate(([True], np.any(Q[1:] != Q[:-1], axis=1))))
        rows = np.array([self.gravity(Q[k]) for k in starts]).reshape(starts.size, Q.shape[1])
        counts = np.diff(np.append(starts, Q.shape[0])).astype(np.intp)  # rows per run
        return np.repeat(rows, counts, axis=0)

    def link_terms(self, q: FloatArray, dq: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(M^-1, C dq + g, dg/dq)`` at one state: shapes ``(n, n)``, ``(n,)``, ``(n, n)``, fresh arrays.

        Parameters
        ----------
        q, dq
            Link positions [rad] and velocities [rad/s], shape ``(n,)`` each.
        """
        return (
            np.asarray(np.linalg.inv(self.mass_matrix(q)), dtype=float),
            np.asarray(self.nonlinear_effects(q, dq)) + np.asarray(self.gravity(q)),
            np.asarray(self.gravity_jacobian(q)),
        )

    def period_terms(self, q: FloatArray, dq: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`link_terms` for the simulator's per-period update of a configuration-dependent body.

        The simulator reads only the **upper triangle** of ``M^-1`` and uses the arrays
        before the next call, so an implementation may return its own buffers (as the
        Pinocchio model does). Default: :meth:`link_terms`.

        Parameters
        ----------
        q, dq
            Link positions [rad] and velocities [rad/s], shape ``(n,)`` each.
        """
        return self.link_terms(q, dq)

    def constant_dynamics(self) -> tuple[FloatArray, FloatArray] | None:
        """``(M, a)`` when the link side is exactly ``M qdd + a sin(q) = ...`` elementwise (constant
        ``M`` [kg m^2], no Coriolis terms, gravity ``g_i = a_i sin q_i`` [N m]): the simulator then
        holds it for a whole run. Default ``None``: evaluated per control period."""
        return None

    @property
    def constant_inertia(self) -> bool:
        """True when ``M`` does not depend on ``q``: the design takes it at ``q = 0`` without a
        worst-case search. Default: whether :meth:`constant_dynamics` is given."""
        return self.constant_dynamics() is not None

    def exact_gravity_lipschitz(self) -> float | None:
        """``alpha`` of eq. 12 [N m/rad] when known in closed form; default ``None`` (searched)."""
        return None

    def compiled_terms(self) -> Any:
        """Compiled ``M(q)``, ``C dq + g`` and ``dg/dq`` for the simulation loop
        (:class:`~flexjoint.model.rigid_body_code.CompiledRigidBody`), or ``None`` (the default):
        the simulator then evaluates this class per control period from Python. May raise
        :class:`~flexjoint.errors.CompilerError` (no compiler), which the simulator reports and
        falls back from."""
        return None

    def gravity_c_code(self) -> GravityCode | None:
        """C99 source of ``static void fj_gravity(const double q[FJ_N], double g[FJ_N])`` ([rad] -> [N m])
        for the exported controller (:func:`flexjoint.export.export_c`), or ``None`` (the default) when
        this rigid body has none: override it to export a robot with your own rigid body
        (:func:`constant_inertia_gravity_code` writes ``a_i sin(q_i)``; :mod:`flexjoint.model.gravity_code`
        has the URDF's generator)."""
        return None

    def impedance_c_code(self, frame: str | None = None) -> GravityCode | None:
        """C99 source of the rigid-body functions of the exported impedance laws (:mod:`flexjoint.export.impedance`):
        ``fj_gravity`` (as :meth:`gravity_c_code`), ``static void fj_gravity_jacobian(const double q[FJ_N], double
        G[FJ_N * FJ_N])`` (``dg/dq`` [N m/rad], row-major) and, for a ``frame``, ``static void fj_frame_terms(const
        double q[FJ_N], double p[3], double R[9], double J[6 * FJ_N], double M[FJ_N * FJ_N])`` (the pose [m] of
        :meth:`frame_pose`, its Jacobian of :meth:`frame_jacobian` and ``M(q)`` [kg m^2], row-major); or ``None``
        (the default) when this rigid body has no generator.

        Parameters
        ----------
        frame
            The frame of a Cartesian law (a name of :meth:`frames`), or ``None`` for a joint law.
        """
        return None

    def collision_c_code(self) -> GravityCode | None:
        """C99 source of ``static void fj_momentum_terms(const double q[FJ_N], const double dq[FJ_N], double M[FJ_N *
        FJ_N], double c[FJ_N])`` for the exported collision observer (docs/export-c.md): ``M(q)`` [kg m^2],
        row-major, and ``c = C(q, dq)^T dq`` [N m] of :meth:`coriolis_transpose` ([rad], [rad/s] in), next to the
        export's ``fj_gravity``. Default: the constant ``M`` and ``c = 0`` of :meth:`constant_dynamics` when given,
        else ``None`` (the export refuses it)."""
        constant = self.constant_dynamics()
        return None if constant is None else constant_momentum_code(constant[0])

    def frames(self) -> tuple[str, ...]:
        """The frames a Cartesian controller, a wrench or a wall may name (a URDF's links and joints); default
        none: a rigid body without kinematics."""
        return ()

    def frame_pose(self, q: FloatArray, frame: str) -> tuple[FloatArray, FloatArray]:
        """The position [m], shape ``(3,)``, and orientation (rotation matrix), shape ``(3, 3)``, of ``frame`` in
        the base frame at ``q`` [rad].

        Parameters
        ----------
        q
            Link positions [rad], shape ``(n,)``.
        frame
            A name of :meth:`frames`.

        Raises
        ------
        ValidationError
            By default (a rigid body without kinematics), and for a frame it does not have, naming ``frame``.
        """
        raise ValidationError("frame", "a rigid body with kinematics (a URDF model)", type(self).__name__)

    def frame_jacobian(self, q: FloatArray, frame: str) -> FloatArray:
        """The Jacobian of ``frame`` at ``q``, shape ``(6, n)``: ``[v; omega] = J dq``, the linear velocity [m/s]
        of the frame's origin and the angular velocity [rad/s], both in the base frame's axes.

        Parameters
        ----------
        q
            Link positions [rad], shape ``(n,)``.
        frame
            A name of :meth:`frames`.

        Raises
        ------
        ValidationError
            As :meth:`frame_pose`.
        """
        raise ValidationError("frame", "a rigid body with kinematics (a URDF model)", type(self).__name__)

    def model_file_entry(self, base_dir: Path | None = None) -> dict[str, Any]:
        """The ``rigid_body`` entry of a model file (paths relative to ``base_dir``).

        Parameters
        ----------
        base_dir
            Folder of the model file the entry is written to; a path inside the entry (a URDF) is written
            relative to it; ``None`` for absolute paths.

        Raises
        ------
        ValidationError
            By default: a model file cannot describe a user's own rigid body.
        """
        raise ValidationError("robot.rigid_body", "a rigid body that a model file can describe (ConstantInertia or a "
                              "URDF PinocchioModel)", type(self).__name__)  # fmt: skip

    def describe(self) -> dict[str, Any]:
        """A short JSON-able description for reports: ``{"kind": ...}`` and what the kind has."""
        try:
            return self.model_file_entry(None)
        except ValidationError:
            return {"kind": type(self).__name__}


#: The smallest link inertia of a constant ``M`` [kg m^2] in any direction: the lightest motor's
#: (:class:`~flexjoint.model.robot.Motors`); 1e-300 made the locked frequencies 1e150 Hz
MIN_LINK_INERTIA = 1e-9


class ConstantInertia(RigidBody):
    """Constant mass matrix and pendulum-like gravity: the linear test-bed of the paper.

    ``M(q) = M``, ``C(q, dq) dq = 0`` and ``g_i(q) = a_i sin(q_i)``, so that
    ``U_g(q) = sum_i a_i (1 - cos q_i)`` and ``q = 0`` is the hanging rest position.

    Parameters
    ----------
    mass_matrix
        ``M`` [kg m^2], shape ``(n, n)``, symmetric positive definite: entries up to 1e6, at least
        :data:`MIN_LINK_INERTIA` in every direction.
    gravity_amplitude
        ``a`` [N m], shape ``(n,)``: the largest gravity torque of each joint.
    """

    def __init__(self, mass_matrix: object, gravity_amplitude: object | None = None) -> None:
        M = check_range(as_matrix(mass_matrix, "mass_matrix"), "mass_matrix", "a link inertia", "kg m^2", 1e6)
        M = check_positive_definite(M, "mass_matrix")
        check_smallest_eigenvalue(M, "mass_matrix", "a link inertia", "kg m^2", MIN_LINK_INERTIA)
        n = M.shape[0]
        a = np.zeros(n) if gravity_amplitude is None else as_vector(gravity_amplitude, "gravity_amplitude", n)
        check_range(a, "gravity_amplitude", "a gravity torque", "N m", 1e7)
        self.M: FloatArray = M
        self.a: FloatArray = a
        self._zeros = np.zeros(n)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.M.shape[0])

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """The constant ``M`` [kg m^2], shape ``(n, n)``.

        Parameters
        ----------
        q
            Link positions [rad], shape ``(n,)``; unused (``M`` is constant).
        """
        return self.M

    def nonlinear_effects(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """Zero: a constant mass matrix has no Coriolis or centrifugal terms.

        Parameters
        ----------
        q
            Link positions [rad], shape ``(n,)``; unused.
        dq
            Link velocities [rad/s], shape ``(n,)``; unused.
        """
        return self._zeros

    def gravity(self, q: FloatArray) -> FloatArray:
        """``g_i(q) = a_i sin(q_i)`` [N m], shape ``(n,)``.

        Parameters
        ----------
        q
            Link positions [rad], shape ``(n,)``.
        """
        return self.a * np.sin(q)

    def coriolis_transpose(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """Zero: a constant mass matrix has no Coriolis terms.

        Parameters
        ----------
        q, dq
            Link positions [rad] and velocities [rad/s], shape ``(n,)``; unused.
        """
        return self._zeros

    def gravity_jacobian(self, q: FloatArray) -> FloatArray:
        """``diag(a_i cos q_i)`` [N m/rad], shape ``(n, n)``.

        Parameters
        ----------
        q
            Link positions [rad], shape ``(n,)``.
        """
        return np.diag(self.a * np.cos(q))

    def inverse_dynamics_rate(self, q: FloatArray, dq: FloatArray, ddq: FloatArray, dddq: FloatArray) -> FloatArray:
        """``M dddq + diag(a cos q) dq`` [N m/s], in closed form.

        Parameters
        ----------
        q
            Link positions [rad], shape ``(n,)``.
        dq
            Link velocities [rad/s], shape ``(n,)``.
        ddq
            Link accelerations [rad/s^2], shape ``(n,)``.
        dddq
            Link jerks [rad/s^3], shape ``(n,)``.
        """
        return np.asarray(self.M @ np.asarray(dddq, dtype=float) + self.a * np.cos(q) * np.asarray(dq, dtype=float))

    def potential_energy(self, q: FloatArray) -> float:
        """``U_g(q) = sum_i a_i (1 - cos q_i)`` [J].

        Parameters
        ----------
        q
            Link positions [rad], shape ``(n,)``.
        """
        return float(np.sum(self.a * (1.0 - np.cos(q))))

    def gravity_batch(self, q: FloatArray) -> FloatArray:
        """``a_i sin(q_i)`` row by row [N m], shape ``(N, n)``, vectorised.

        Parameters
        ----------
        q
            Link positions [rad], one configuration per row, shape ``(N, n)``.
        """
        return self.a[None, :] * np.sin(np.asarray(q, dtype=float))

    def constant_dynamics(self) -> tuple[FloatArray, FloatArray]:
        """``(M, a)``: this model is exactly the form the simulator holds for a run."""
        return self.M, self.a

    def exact_gravity_lipschitz(self) -> float:
        """Exact ``alpha`` of eq. 12: ``max_i |a_i|`` [N m/rad]."""
        return float(np.max(np.abs(self.a))) if self.a.size else 0.0

    def gravity_c_code(self) -> GravityCode:
        """``g_i = a_i sin(q_i)`` as C (:func:`constant_inertia_gravity_code`)."""
        return constant_inertia_gravity_code(self.a)

    def impedance_c_code(self, frame: str | None = None) -> GravityCode:
        """``g_i = a_i sin(q_i)`` and ``dg/dq = diag(a_i cos(q_i))`` as C; no kinematics for a ``frame``.

        Parameters
        ----------
        frame
            ``None`` (a constant-inertia model has no frames).

        Raises
        ------
        ValidationError
            Naming ``frame`` when one is given.
        """
        if frame is not None:
            raise ValidationError("frame", "a rigid body with kinematics (a URDF model)", type(self).__name__)
        grav = constant_inertia_gravity_code(self.a)
        n = self.n
        entry = {(i, i): f"{c_double(float(a))} * cos(q[{i}])" for i, a in enumerate(self.a)}
        lines = [f"    G[{i * n + j}] = {entry.get((i, j), '0.0')};" for i in range(n) for j in range(n)]
        jac = "static void fj_gravity_jacobian(const double q[FJ_N], double G[FJ_N * FJ_N])\n{\n" + "\n".join(lines)
        return GravityCode(grav.source + "\n" + jac + "\n}\n", "g_i(q) = a_i sin(q_i), dg/dq = diag(a_i cos(q_i)) of "
                           "the constant-inertia model")  # fmt: skip

    def model_file_entry(self, base_dir: Path | None = None) -> dict[str, Any]:
        """``{"kind": "constant", "mass_matrix": M, "gravity_amplitude": a}`` (nested lists).

        Parameters
        ----------
        base_dir
            Folder of the model file the entry is written to; a path inside the entry (a URDF) is written
            relative to it; ``None`` for absolute paths. (The constant entry has no path.)
        """
        M: Any = float(self.M[0, 0]) if self.M.shape == (1, 1) else [[float(v) for v in row] for row in self.M]
        return {"kind": "constant", "mass_matrix": M, "gravity_amplitude": [float(v) for v in self.a]}

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ConstantInertia):
            return NotImplemented
        return bool(np.array_equal(self.M, other.M) and np.array_equal(self.a, other.a))

    __hash__ = None  # type: ignore[assignment]


def constant_inertia_gravity_code(a: object) -> GravityCode:
    """``g_i(q) = a_i sin(q_i)`` as C, with the amplitudes ``a`` [N m], shape ``(n,)`` (the test-bed's gravity)."""
    lines = [f"    g[{i}] = {c_double(v)} * sin(q[{i}]);" for i, v in enumerate(np.asarray(a, dtype=float))]
    return GravityCode(
        "static void fj_gravity(const double q[FJ_N], double g[FJ_N])\n{\n" + "\n".join(lines) + "\n}\n",
        "g_i(q) = a_i sin(q_i) of the constant-inertia model",
    )


def constant_momentum_code(M: object) -> GravityCode:
    """``fj_momentum_terms`` (:meth:`RigidBody.collision_c_code`) of a constant ``M`` [kg m^2], ``(n, n)``: ``M``
    itself and ``C^T dq = 0``."""
    A = np.asarray(M, dtype=float)
    n = A.shape[0]
    lines = [f"    M[{i * n + j}] = {c_double(float(A[i, j]))};" for i in range(n) for j in range(n)]
    body = "\n".join(["    (void)q;", "    (void)dq;", *lines, *(f"    c[{i}] = 0.0;" for i in range(n))])
    return GravityCode("static void fj_momentum_terms(const double q[FJ_N], const double dq[FJ_N], double M[FJ_N * "
                       f"FJ_N], double c[FJ_N])\n{{\n{body}\n}}\n", "M constant and C(q, dq)^T dq = 0 of the "
                       "constant-inertia model")  # fmt: skip
