"""The feed-forward of the elastic joints: the states and the motor torque that follow a reference exactly.

The link position is a flat output of the plant (eq. 4-6, link coordinates eq. 17)::

    tau + D K^-1 dtau = M(q) qdd + C(q, dq) dq + g(q) =: F(t)          (link side)
    u = J thdd + tau + D K^-1 dtau = J thdd + F                        (motor side)
    theta = q + K^-1 tau                                               (the joint spring)

Given ``q_d(t)`` and its derivatives up to the third (:mod:`flexjoint.simulation.reference`):

1. ``F`` and ``dF/dt`` by inverse dynamics along the reference (the rigid body's
   :meth:`~flexjoint.model.rigid.RigidBody.inverse_dynamics` and its time derivative:
   Pinocchio's RNEA and its analytic derivatives for a URDF, closed form for the
   constant-inertia test-bed);
2. the joint torque ``tau_d`` that satisfies ``tau + D K^-1 dtau = F`` *with* the joint
   damping: the linear ODE ``dtau = (D K^-1)^-1 (F - tau)`` integrated exactly over each
   sample for ``F`` linear between samples (a matrix exponential computed once), from the
   consistent start ``tau = F - D K^-1 dF``; then ``dtau_d`` from the ODE itself and
   ``ddtau_d = (D K^-1)^-1 (dF - dtau_d)``: no numerical differentiation;
3. ``theta_d = q_d + K^-1 tau_d`` and its two derivatives;
4. ``u_d = J theta_d'' + F`` in link coordinates, ``u_m,d = T^T u_d`` in motor coordinates
   (eq. 19 without friction: the friction observer or compensation adds that).

Dropping the damping (``tau_d = F``) would need ``F''`` and the fourth derivative of ``q_d``;
with it, the third suffices, and ``u_d`` is exact for the model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .._checks import FloatArray
from ..errors import ValidationError
from ..model.coupling import Transmission
from ..model.friction import Friction
from ..model.robot import FlexibleJointRobot

__all__ = ["FRICTION_SMOOTHING_SHARE", "ReferenceStates", "damping_filter", "friction_feedforward",
           "reference_states"]


@dataclass(frozen=True, eq=False)
class ReferenceStates:
    """The states and torques that follow a reference, sampled at ``t``; all ``(N, n)`` but ``t``.

    Link coordinates: ``q_d`` [rad], ``dq_d`` [rad/s], ``theta_d`` [rad], ``dtheta_d`` [rad/s],
    ``tau_d`` [N m], ``dtau_d`` [N m/s], ``ddtheta_d`` [rad/s^2], ``F`` (``M q'' + C q' + g``) [N m],
    ``u_d`` [N m].
    Motor coordinates: ``theta_m_d`` [rad], ``dtheta_m_d`` [rad/s], ``u_m_d`` [N m]; ``u_friction_m`` [N m] the
    friction feed-forward along the reference (:func:`friction_feedforward`), ``None`` without it.
    """

    t: FloatArray
    q_d: FloatArray
    dq_d: FloatArray
    theta_d: FloatArray
    dtheta_d: FloatArray
    tau_d: FloatArray
    dtau_d: FloatArray
    ddtheta_d: FloatArray
    F: FloatArray
    u_d: FloatArray
    theta_m_d: FloatArray
    dtheta_m_d: FloatArray
    u_m_d: FloatArray
    u_friction_m: FloatArray | None = None


def _along(robot: FlexibleJointRobot, q: FloatArray, dq: FloatArray, ddq: FloatArray, dddq: FloatArray):  # type: ignore[no-untyped-def]
    """``F`` and ``dF/dt`` at every sample; a run of equal rows at rest is evaluated once."""
    N, n = q.shape
    F, dF = np.empty((N, n)), np.zeros((N, n))
    rb = robot.rigid_body
    last: tuple[FloatArray, FloatArray] | None = None
    for k in range(N):
        moving = bool(np.any(dq[k]) or np.any(ddq[k]) or np.any(dddq[k]))
        if not moving and last is not None and np.array_equal(q[k], last[0]):
            F[k] = last[1]
            continue
        F[k] = rb.inverse_dynamics(q[k], dq[k], ddq[k])
        if moving:
            dF[k] = rb.inverse_dynamics_rate(q[k], dq[k], ddq[k], dddq[k])
            last = None
        else:
            last = (q[k].copy(), F[k].copy())
    return F, dF


#: The share of the friction model's stick band ``epsilon`` over which the friction feed-forward's Coulomb term
#: turns through zero (``tanh(dtheta_m / v_s)``, ``v_s = share * epsilon``): inside the band the plant sticks and
#: its friction is not the slip law, outside it is. On medical-7dof's tracking example 0.3 (0.3 mrad/s) left the
#: worst joint 0.042 mrad RMS, 10 mrad/s 0.11 mrad (the feed-forward still fading while the motor slipped).
FRICTION_SMOOTHING_SHARE = 0.3


def friction_feedforward(friction: Friction, transmission: Transmission, dtheta_d: FloatArray,
                         tau_d: FloatArray) -> FloatArray:  # fmt: skip
    """The model's motor friction along the reference [N m], motor coordinates, shape ``(N, n)``: eq. 14's slip
    branch at the reference's motor velocity, its sign smoothed through zero::

        u_f = (f_c + mu |tau_m,d|) tanh(dtheta_m,d / v_s) + f_v dtheta_m,d

    with ``dtheta_m,d = T^-1 dtheta_d``, ``tau_m,d = T^T tau_d`` and ``v_s`` :data:`FRICTION_SMOOTHING_SHARE` of
    the stick band. The stick branch is not fed forward: at rest the friction balances what drives the rotor.

    Parameters
    ----------
    friction
        The model's motor friction.
    transmission
        ``theta = T theta_m`` (its ``T`` and ``T^-1``).
    dtheta_d, tau_d
        The reference's motor velocity in link coordinates [rad/s] and joint torque [N m], shape ``(N, n)``.
    """
    v = np.asarray(dtheta_d, dtype=float) @ transmission.T_inv.T
    tau_m = np.asarray(tau_d, dtype=float) @ transmission.T
    breakaway = friction.coulomb + friction.load * np.abs(tau_m)
    v_s = FRICTION_SMOOTHING_SHARE * friction.stick_velocity
    return np.asarray(breakaway * np.tanh(v / v_s) + friction.viscous * v)


def damping_filter(K: FloatArray, D: FloatArray, h: float) -> tuple[FloatArray, ...]:
    """``(Phi, G0, G1, L, L^-1)`` of ``tau + L dtau = F`` (``L = D K^-1`` [s]) over a sample of ``h`` [s] with
    ``F`` linear over it: ``tau(h) = Phi tau(0) + G0 F(0) + G1 dF``, the blocks of one matrix exponential (the
    exported C's tables are these, :mod:`flexjoint.export.feedforward`).

    Parameters
    ----------
    K, D
        Joint stiffness [N m/rad] and damping [N m s/rad], shape ``(n, n)``.
    h
        The sample period [s].
    """
    n = K.shape[0]
    L = D @ np.linalg.inv(K)  # D K^-1 [s]
    Li = np.linalg.inv(L)
    # z = [tau, F, dF/dt] with F linear over a sample: z' = [[-Li, Li, 0], [0, 0, I], [0, 0, 0]] z
    Z, eye = np.zeros((n, n)), np.eye(n)
    E = scipy.linalg.expm(np.block([[-Li, Li, Z], [Z, Z, eye], [Z, Z, Z]]) * h)
    return E[:n, :n], E[:n, n : 2 * n], E[:n, 2 * n :], L, Li


def reference_states(
    robot: FlexibleJointRobot,
    t: object,
    derivatives: object,
    model: tuple[FloatArray, FloatArray, FloatArray] | None = None,
    friction: Friction | None = None,
) -> ReferenceStates:
    """The feed-forward of a reference (module doc).

    Parameters
    ----------
    robot
        The model.
    t
        Sample times [s], shape ``(N,)``, evenly spaced.
    derivatives
        ``q_d`` and its first three time derivatives at ``t`` (more are ignored), shape ``(>= 4, N, n)``:
        for example ``reference.derivatives(t)``.
    model
        ``(K, D, J)`` the feed-forward assumes (a controller's model, ``Gains.controller_model``);
        default the robot's. The rigid body is always the robot's.
    friction
        Add the friction feed-forward of this friction model (``u_friction_m``, :func:`friction_feedforward`);
        default none.

    Raises
    ------
    ValidationError
        For times that are not evenly spaced and increasing, or derivatives of the wrong shape.
    """
    tt = np.asarray(t, dtype=float).ravel()
    Dq = np.asarray(derivatives, dtype=float)
    n = robot.n
    if Dq.ndim != 3 or Dq.shape[0] < 4 or Dq.shape[1:] != (tt.size, n):
        raise ValidationError("derivatives", f"q_d and its first three derivatives, shape (4, {tt.size}, {n})",
                              f"shape {Dq.shape}")  # fmt: skip
    if tt.size < 2 or not np.all(np.isfinite(Dq[:4])):
        raise ValidationError("t", "at least two samples with finite derivatives", f"{tt.size} samples")
    h = float(tt[1] - tt[0])
    if not (h > 0.0 and np.allclose(np.diff(tt), h, rtol=1e-9, atol=0.0)):
        raise ValidationError("t", "evenly spaced increasing times [s]", f"steps from {np.min(np.diff(tt)):g} s")
    q, dq, ddq, dddq = (np.ascontiguousarray(Dq[k]) for k in range(4))
    F, dF = _along(robot, q, dq, ddq, dddq)
    K, D, J = (robot.K, robot.D, robot.J) if model is None else (np.asarray(m, dtype=float) for m in model)
    Phi, G0, G1, L, Li = damping_filter(K, D, h)
    tau = np.empty_like(F)
    tau[0] = F[0] - L @ dF[0]
    slope = np.diff(F, axis=0) / h
    for k in range(tt.size - 1):
        tau[k + 1] = Phi @ tau[k] + G0 @ F[k] + G1 @ slope[k]
    dtau = (F - tau) @ Li.T
    ddtau = (dF - dtau) @ Li.T
    K_inv = np.linalg.inv(K)
    theta = q + tau @ K_inv.T
    dtheta = dq + dtau @ K_inv.T
    ddtheta = ddq + ddtau @ K_inv.T
    u = ddtheta @ J.T + F
    tr = robot.transmission
    return ReferenceStates(
        t=tt,
        q_d=q.copy(),
        dq_d=dq.copy(),
        theta_d=theta,
        dtheta_d=dtheta,
        tau_d=tau,
        dtau_d=dtau,
        ddtheta_d=ddtheta,
        F=F,
        u_d=u,
        theta_m_d=theta @ tr.T_inv.T,
        dtheta_m_d=dtheta @ tr.T_inv.T,
        u_m_d=u @ tr.T,
        u_friction_m=None if friction is None else friction_feedforward(friction, tr, dtheta, tau),
    )
