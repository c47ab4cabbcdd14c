"""The inverse dynamics along a reference and its time derivative as C code, for the exported feed-forward.

The feed-forward of the elastic joints (:mod:`flexjoint.runtime.feedforward`) needs, at every sample of the
reference, ``F = M(q) qdd + C(q, dq) dq + g(q)`` and ``dF/dt`` along ``(q, dq, ddq, dddq)``. The exported C
(``fj_feedforward_step``, docs/export-c.md) takes them from::

    static void fj_inverse_dynamics(const double q[FJ_N], const double dq[FJ_N], const double ddq[FJ_N],
                                    const double dddq[FJ_N], double F[FJ_N], double dF[FJ_N])   [N m], [N m/s]

made by the same library route as the gravity (:mod:`.gravity_code`): for a URDF, adam-robotics builds ``M(q)``
and the bias force ``C(q, dq) dq + g(q)`` in CasADi (:func:`~flexjoint.model.symbolic.adam_model`), CasADi
differentiates ``F`` in forward mode along ``(dq, ddq, dddq)`` (``dF/dt = dF/dq dq + dF/d(dq) ddq + M dddq``)
and writes both as straight-line C, whose statements this module wraps. No rigid-body algorithm is written
here. The constant-inertia test-bed writes its closed form, ``F = M ddq + a sin q``, ``dF = M dddq + a cos(q) dq``.
Either is checked against the reference rigid body's
:meth:`~flexjoint.model.rigid.RigidBody.inverse_dynamics` and
:meth:`~flexjoint.model.rigid.RigidBody.inverse_dynamics_rate` (Pinocchio's RNEA and its derivatives) at
seeded states: 1e-9 of the largest entry, or the export stops.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._ccode import c_double
from ..errors import ValidationError
from .gravity_code import _function_body, check_terms
from .rigid import GravityCode, RigidBody

__all__ = ["INVERSE_DYNAMICS_FUNCTION", "check_inverse_dynamics", "feedforward_c_code"]

#: The name of CasADi's function whose statements ``fj_inverse_dynamics`` holds
INVERSE_DYNAMICS_FUNCTION = "fj_inverse_dynamics_casadi"
_SIGNATURE = ("static void fj_inverse_dynamics(const double q[FJ_N], const double dq[FJ_N], const double ddq[FJ_N],\n"
              "                                const double dddq[FJ_N], double F[FJ_N], double dF[FJ_N])")  # fmt: skip
_HELPERS = {"casadi_sq": "fj_inverse_dynamics_sq"}
_HELPER_SOURCE = "static double fj_inverse_dynamics_sq(double x)\n{\n    return x * x;\n}\n\n"


def feedforward_c_code(rigid: RigidBody) -> GravityCode | None:
    """``fj_inverse_dynamics`` of ``rigid`` (module doc), or ``None`` for a rigid body that is neither a URDF
    model nor a constant-inertia one.

    Parameters
    ----------
    rigid
        The robot's rigid body.

    Raises
    ------
    ValidationError
        Naming ``robot.rigid_body`` when adam-robotics cannot build the URDF or the generated terms differ from
        the reference's.
    """
    constant = rigid.constant_dynamics()
    if constant is not None:
        return _constant_code(*constant)
    urdf_spec = getattr(rigid, "urdf_spec", None)
    if urdf_spec is None:
        return None
    return _urdf_code(urdf_spec(), rigid)


def _constant_code(M: Any, a: Any) -> GravityCode:
    """``F = M ddq + a sin q`` and ``dF = M dddq + a cos(q) dq`` of the constant-inertia model, as C."""
    A, amp = np.asarray(M, dtype=float), np.asarray(a, dtype=float)
    n = A.shape[0]
    lines = []
    for i in range(n):
        row = " + ".join(f"{c_double(float(A[i, j]))} * ddq[{j}]" for j in range(n))
        rate = " + ".join(f"{c_double(float(A[i, j]))} * dddq[{j}]" for j in range(n))
        lines += [f"    F[{i}] = {row} + {c_double(float(amp[i]))} * sin(q[{i}]);",
                  f"    dF[{i}] = {rate} + {c_double(float(amp[i]))} * cos(q[{i}]) * dq[{i}];"]  # fmt: skip
    return GravityCode(f"{_SIGNATURE}\n{{\n" + "\n".join(lines) + "\n}\n",
                       "F = M ddq + a sin q and its rate, of the constant-inertia model")  # fmt: skip


def _urdf_code(spec: Any, reference: RigidBody) -> GravityCode:
    import casadi as cs

    from .symbolic import adam_model, casadi_c

    kd = adam_model(spec)
    n = spec.n
    q, dq, ddq, dddq = (cs.SX.sym(name, n) for name in ("q", "dq", "ddq", "dddq"))
    try:
        M = kd.mass_matrix(np.eye(4), q)[6:, 6:]
        bias = kd.bias_force(np.eye(4), q, np.zeros(6), dq)[6 : 6 + n]  # C(q, dq) dq + g(q), the base fixed
    except (ValueError, RuntimeError) as exc:  # adam-robotics 0.5 cannot build prismatic joints
        raise ValidationError("robot.rigid_body", "a URDF adam-robotics can build (revolute joints)",
                              f"{spec.urdf.name} (adam-robotics: {exc})") from None  # fmt: skip
    F = cs.mtimes(M, ddq) + bias
    dF = cs.jtimes(F, cs.vertcat(q, dq, ddq), cs.vertcat(dq, ddq, dddq))
    f = cs.Function(INVERSE_DYNAMICS_FUNCTION, [q, dq, ddq, dddq], [cs.densify(F), cs.densify(dF)], {"cse": True})
    check_inverse_dynamics(lambda *x: tuple(np.asarray(v, dtype=float).ravel() for v in f(*x)), reference)
    body = _function_body(casadi_c("fj_inverse_dynamics", [f]), INVERSE_DYNAMICS_FUNCTION, _HELPERS)
    lines = [f"{_SIGNATURE}\n{{", "    const double *arg[4];", "    double *res[2];", "    arg[0] = q;",
             "    arg[1] = dq;", "    arg[2] = ddq;", "    arg[3] = dddq;", "    res[0] = F;",
             "    res[1] = dF;"]  # fmt: skip
    source = "\n".join(lines) + "\n" + body + "}\n"
    if "fj_inverse_dynamics_sq(" in source:  # defined only where used (-Wunused-function)
        source = _HELPER_SOURCE + source
    return GravityCode(source, f"F = M(q) ddq + C(q, dq) dq + g(q) and dF/dt generated by CasADi "
                               f"{getattr(cs, '__version__', '')} (forward mode) from adam-robotics' symbolic model of "
                               f"{spec.urdf.name}")  # fmt: skip


def check_inverse_dynamics(terms: Any, reference: RigidBody, samples: int = 8) -> None:
    """``terms(q, dq, ddq, dddq) -> (F, dF)`` equal to the reference's ``inverse_dynamics`` and
    ``inverse_dynamics_rate`` at ``samples`` seeded states (``q`` in the joint ranges, the derivatives within 2 in
    SI units), to 1e-9 of the largest entry.

    Parameters
    ----------
    terms
        The generated function, called with ``q`` [rad], ``dq`` [rad/s], ``ddq`` [rad/s^2] and ``dddq``
        [rad/s^3], shape ``(n,)`` each.
    reference
        The rigid body the code must compute.
    samples
        Number of states.

    Raises
    ------
    ValidationError
        Naming ``robot.rigid_body``, with the term, the difference and the state.
    """
    lo, hi = reference.joint_ranges()
    rng = np.random.default_rng(0)
    for _ in range(samples):
        q = rng.uniform(lo, hi)
        dq, ddq, dddq = (rng.uniform(-2.0, 2.0, reference.n) for _ in range(3))
        F, dF = terms(q, dq, ddq, dddq)
        check_terms((("F = M ddq + C dq + g", F, reference.inverse_dynamics(q, dq, ddq)),
                     ("dF/dt", dF, reference.inverse_dynamics_rate(q, dq, ddq, dddq))),
                    f"q = {np.round(q, 4).tolist()} rad")  # fmt: skip
