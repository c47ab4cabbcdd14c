"""The control law as it runs on the robot: eq. 33 and 39, torque feedback eq. 22, and eq. 19.

From the measured motor positions and velocities ``theta_m, dtheta_m`` (motor
coordinates) and the joint torques and their derivatives ``tau, dtau`` (link
coordinates, from the torque sensors)::

    theta = T theta_m                                         (eq. 18)
    theta_d = q_d + K^-1 g(q_d)                               (eq. 39)
    w = K_P (theta_d - theta) - K_D dtheta - K_T K^-1 tau - K_S K^-1 dtau
        + (K + K_T) K^-1 g(q_d)                               (eq. 33)
    u = A w + (I - A)(tau + D K^-1 dtau),  A = J (lambda_J K)^-1   (eq. 22)
    u_m = T^T u (+ friction compensation)                     (eq. 19)

with ``K, D, J`` the gains' controller model (the robot's for MIMO, the diagonals
for SISO). Everything is linear in the measurements, so the law is precomputed
into one ``(n, 4n)`` matrix and an offset that depends on ``q_d`` only::

    u_m = G [theta_m; dtheta_m; tau; dtau] + u_0(q_d)

:meth:`StateFeedbackController.motor_command` evaluates the same law in its error form,
about the reference's own measurements ``y_ref`` and command ``u_ref = G y_ref + u_0``::

    u_m = u_ref + G (y - y_ref),    y_ref = [T^-1 q_d + T^-1 K^-1 g(q_d); 0; g(q_d); 0],  u_ref = T^T g(q_d)

(at rest on the reference, eq. 33 gives ``w = g`` and eq. 22 ``u = g``). The two are equal;
the error form is the well-conditioned one: ``G`` holds stiff position gains (1e4 to 1e5
N m/rad), so ``G y`` and ``u_0`` are large and cancel to a command of a few N m, losing
digits in the last bits of the positions. ``T^-1 q_d`` and ``T^-1 K^-1 g`` are kept apart
and summed column by column in a fixed order (:func:`ordered_product`), the order of the
exported C code, so that both compute the position error from bit-identical references.
A step is a few vector operations and one matrix-vector product into preallocated buffers.
"""

from __future__ import annotations

import numpy as np

from .._checks import FloatArray, as_vector
from ..design.control_law import motor_command_matrix, torque_shaping_gain
from ..design.gains import Gains
from ..errors import ValidationError
from ..model.robot import FlexibleJointRobot
from .feedforward import ReferenceStates

__all__ = ["StateFeedbackController", "ordered_product"]


def ordered_product(A: FloatArray, x: FloatArray) -> FloatArray:
    """``A @ x`` summed column by column from the first, without fused multiply-adds: the order of
    the exported C code (``s = 0; s += A[i][j] * x[j]`` for ``j = 0, 1, ...``), so both give the
    same bits. ``A`` of shape ``(m, k)``, ``x`` of shape ``(k,)``."""
    acc = A[:, 0] * x[0]
    for j in range(1, A.shape[1]):
        acc += A[:, j] * x[j]
    return acc


class StateFeedbackController:
    """The full motor command of [LeTien2007] for given gains, precomputed.

    Parameters
    ----------
    robot
        The robot the controller runs on (for ``T`` and gravity ``g(q_d)``).
    gains
        The gains; their controller model is used when present.
    q_d
        Initial desired link position [rad], shape ``(n,)``; default the robot's operating point (``home``, else zeros).
    gravity_compensation
        Include ``g(q_d)`` in ``theta_d`` (eq. 39) and the feedforward of eq. 33.

    Attributes
    ----------
    G : numpy.ndarray, shape (n, 4n)
        The gain on ``[theta_m, dtheta_m, tau, dtau]``.
    u0 : numpy.ndarray, shape (n,)
        The offset for the current ``q_d`` [N m].
    theta_d : numpy.ndarray, shape (n,)
        Desired motor position in link coordinates [rad] (eq. 39).
    y_ref : numpy.ndarray, shape (4n,)
        The measurements on the reference, ``[theta_m; dtheta_m; tau; dtau]`` (module doc).
    u_ref : numpy.ndarray, shape (n,)
        The command on the reference [N m], motor coordinates: ``G y_ref + u0``.
    """

    def __init__(
        self,
        robot: FlexibleJointRobot,
        gains: Gains,
        q_d: object | None = None,
        *,
        gravity_compensation: bool = True,
    ) -> None:
        n = robot.n
        if gains.n != n:
            raise ValidationError("gains", f"gains for {n} joints", f"gains for {gains.n} joints")
        self.robot = robot
        self.gains = gains
        self.n = n
        self.gravity_compensation = gravity_compensation
        K_c, _, _ = gains.controller_model(robot.K, robot.D, robot.J)
        T = robot.T
        Kc_inv = np.linalg.inv(K_c)
        A = torque_shaping_gain(robot, gains)
        eye = np.eye(n)
        self.G = motor_command_matrix(robot, gains)
        self._TtA = T.T @ A
        self._Kc_inv = Kc_inv
        self._KcKT_Kc_inv = (K_c + gains.K_T) @ Kc_inv
        # u0 = A_q q_d + A_g g(q_d): eq. 33 and 39 folded into two matrices
        self._A_q = self._TtA @ gains.K_P
        self._A_g = self._TtA @ (gains.K_P @ Kc_inv + self._KcKT_Kc_inv)
        # [theta_d; u0] = _R [q_d; g(q_d)]: one product per reference
        self._R = np.block([[eye, Kc_inv], [self._A_q, self._A_g]])
        self._qg = np.empty(2 * n)
        self._y = np.empty(4 * n)
        self._u = np.empty(n)
        # the error form (module doc): references kept as [T^-1 q_d (or theta_d); dtheta_m; tau; dtau] and T^-1 K^-1 g
        self._T_inv = robot.transmission.T_inv
        self._T_inv_Kc_inv = self._T_inv @ Kc_inv
        self._Tt = T.T.copy()
        self._ref_q = np.zeros(4 * n)
        self._ref_g = np.zeros(n)
        self.u_ref = np.zeros(n)
        self.u0 = np.zeros(n)
        self.theta_d = np.zeros(n)
        self.q_d = np.zeros(n)
        self.set_reference(robot.operating_point if q_d is None else q_d)

    def set_reference(self, q_d: object) -> None:
        """Set the desired link position ``q_d`` [rad], shape ``(n,)``: updates ``theta_d`` and ``u0``.

        ``u0 = T^T A (K_P theta_d + (K + K_T) K^-1 g(q_d))`` with ``theta_d = q_d + K^-1 g(q_d)``,
        evaluated as ``A_q q_d + A_g g(q_d)`` with both matrices precomputed: a trajectory
        calls this every control period.

        Parameters
        ----------
        q_d
            Desired link position [rad], shape ``(n,)``.
        """
        qd = np.asarray(q_d, dtype=float)
        if qd.shape != (self.n,) or not np.isfinite(qd).all():
            qd = as_vector(q_d, "q_d", self.n)  # raises with the full message
        self.q_d = qd.copy()
        qg = self._qg
        qg[: self.n] = qd
        qg[self.n :] = self.robot.rigid_body.gravity(qd) if self.gravity_compensation else 0.0
        out = self._R @ qg  # theta_d = q_d + K^-1 g(q_d) (eq. 39); u0 = A_q q_d + A_g g(q_d)
        self.theta_d, self.u0 = out[: self.n], out[self.n :]
        g_d = qg[self.n :]
        n = self.n
        self._ref_q[:n] = ordered_product(self._T_inv, qd)
        self._ref_q[n : 2 * n] = 0.0
        self._ref_q[2 * n : 3 * n] = g_d
        self._ref_q[3 * n :] = 0.0
        self._ref_g[:] = ordered_product(self._T_inv_Kc_inv, g_d)
        self.u_ref = ordered_product(self._Tt, g_d)  # at rest on the reference: u = g (eq. 33, 22), u_m = T^T g

    def offsets(self, q_d: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``u0`` [N m] and ``theta_d`` [rad] for a whole reference, ``q_d`` of shape ``(N, n)``.

        Row ``k`` equals what :meth:`set_reference` computes for ``q_d[k]``; used by the
        simulator to precompute a trajectory's offsets in one pass.

        Parameters
        ----------
        q_d
            Desired link positions [rad], one control period per row, shape ``(N, n)``.
        """
        qd = np.asarray(q_d, dtype=float)
        if qd.ndim != 2 or qd.shape[1] != self.n:
            raise ValidationError("q_d", f"shape (N, {self.n})", f"shape {qd.shape}")
        g_d = self.robot.rigid_body.gravity_batch(qd) if self.gravity_compensation else np.zeros_like(qd)
        theta_d = qd + g_d @ self._Kc_inv.T
        ff = g_d @ self._KcKT_Kc_inv.T
        u0 = (theta_d @ self.gains.K_P.T + ff) @ self._TtA.T
        return u0, theta_d

    def set_reference_state(
        self,
        q_d: object,
        theta_d: object,
        dtheta_d: object,
        ddtheta_d: object,
        tau_d: object,
        dtau_d: object,
        friction_m: object | None = None,
    ) -> None:
        """Tracking mode, one control period: set ``u0`` (and ``theta_d``) for the reference state of this
        period (link coordinates [rad], [rad/s], [rad/s^2], [N m], [N m/s]); row ``k`` of
        :meth:`tracking_offsets` is what this computes for row ``k`` of its states (``friction_m`` its row
        of ``u_friction_m``).

        Parameters
        ----------
        q_d
            Desired link position [rad], shape ``(n,)``.
        theta_d, dtheta_d, ddtheta_d
            Motor position [rad], velocity [rad/s] and acceleration [rad/s^2] of the reference, link
            coordinates, shape ``(n,)`` each.
        tau_d, dtau_d
            Joint torque [N m] and its rate [N m/s] along the reference, shape ``(n,)`` each.
        friction_m
            The friction feed-forward of this period [N m], motor coordinates, shape ``(n,)``
            (:func:`~flexjoint.runtime.feedforward.friction_feedforward`); default none.
        """
        n = self.n
        rows = [as_vector(v, name, n) for v, name in ((q_d, "q_d"), (theta_d, "theta_d"), (dtheta_d, "dtheta_d"),
                (ddtheta_d, "ddtheta_d"), (tau_d, "tau_d"), (dtau_d, "dtau_d"))]  # fmt: skip
        one = ReferenceStates(
            t=np.zeros(1), q_d=rows[0][None], dq_d=np.zeros((1, n)), theta_d=rows[1][None], dtheta_d=rows[2][None],
            tau_d=rows[4][None], dtau_d=rows[5][None], ddtheta_d=rows[3][None], F=np.zeros((1, n)),
            u_d=np.zeros((1, n)), theta_m_d=np.zeros((1, n)), dtheta_m_d=np.zeros((1, n)), u_m_d=np.zeros((1, n)),
        )  # fmt: skip
        u0, theta = self.tracking_offsets(one)
        friction = np.zeros(n) if friction_m is None else as_vector(friction_m, "friction_m", n)
        self.q_d, self.theta_d, self.u0 = rows[0].copy(), theta[0], u0[0] + friction
        _, D_c, J_c = self.gains.controller_model(self.robot.K, self.robot.D, self.robot.J)
        self._ref_q[:n] = ordered_product(self._T_inv, rows[1])
        self._ref_q[n : 2 * n] = ordered_product(self._T_inv, rows[2])
        self._ref_q[2 * n : 3 * n] = rows[4]
        self._ref_q[3 * n :] = rows[5]
        self._ref_g[:] = 0.0
        # on the reference state, eq. 22 and 23: u = J theta_d'' + tau_d + D K^-1 dtau_d, u_m = T^T u
        w = ordered_product(J_c, rows[3]) + rows[4] + ordered_product(D_c @ self._Kc_inv, rows[5])
        self.u_ref = ordered_product(self._Tt, w) + friction

    def tracking_offsets(self, states: ReferenceStates) -> tuple[FloatArray, FloatArray]:
        """``u0`` [N m] and ``theta_d`` [rad], shape ``(N, n)`` each, of the tracking law for reference states.

        Eq. 33 acting on the errors to the reference state, plus the feed-forward through the
        torque shaping of eq. 22 (``w_d = lambda_J K theta_d'' + tau_d + D K^-1 dtau_d``, the
        shaped motor side of eq. 23 along the reference)::

            w = K_P (theta_d - theta) + K_D (dtheta_d - dtheta) + K_T K^-1 (tau_d - tau)
                + K_S K^-1 (dtau_d - dtau) + w_d

        The measured parts are the regulator's ``G``; the rest is ``u0[k] = T^T A (...)``. With a
        constant reference (``tau_d = g(q_d)``, no velocities) this is :meth:`offsets` exactly.
        ``states`` should be computed with the gains' controller model
        (``reference_states(robot, t, D, model=gains.controller_model(robot.K, robot.D, robot.J))``); their
        friction feed-forward ``u_friction_m``, when computed, is added to ``u0``.

        Parameters
        ----------
        states
            The reference states, ``N`` samples (:class:`~flexjoint.runtime.feedforward.ReferenceStates`).
        """
        g = self.gains
        K_c, D_c, _ = g.controller_model(self.robot.K, self.robot.D, self.robot.J)
        Ki = self._Kc_inv
        w_d = g.lambda_J * states.ddtheta_d @ K_c.T + states.tau_d + states.dtau_d @ (D_c @ Ki).T
        w = (
            states.theta_d @ g.K_P.T + states.dtheta_d @ g.K_D.T + states.tau_d @ (g.K_T @ Ki).T
            + states.dtau_d @ (g.K_S @ Ki).T + w_d
        )  # fmt: skip
        u0 = w @ self._TtA.T
        return (u0 if states.u_friction_m is None else u0 + states.u_friction_m), states.theta_d.copy()

    def motor_command(self, theta_m: FloatArray, dtheta_m: FloatArray, tau: FloatArray, dtau: FloatArray) -> FloatArray:
        """The motor torques ``u_m`` [N m], motor coordinates, shape ``(n,)``.

        Parameters
        ----------
        theta_m, dtheta_m
            Motor positions [rad] and velocities [rad/s], motor coordinates, shape ``(n,)``.
        tau, dtau
            Joint torques [N m] and their rates [N m/s], link coordinates, shape ``(n,)``.

        Returns
        -------
        numpy.ndarray
            A buffer owned by the controller, overwritten by the next call: copy it to keep it.
        """
        n = self.n
        e = self._y  # y - y_ref, the position error as (theta_m - T^-1 q_d) - T^-1 K^-1 g (module doc)
        ref = self._ref_q
        np.subtract(theta_m, ref[:n], out=e[:n])
        e[:n] -= self._ref_g
        np.subtract(dtheta_m, ref[n : 2 * n], out=e[n : 2 * n])
        np.subtract(tau, ref[2 * n : 3 * n], out=e[2 * n : 3 * n])
        np.subtract(dtau, ref[3 * n :], out=e[3 * n :])
        np.dot(self.G, e, out=self._u)
        self._u += self.u_ref
        return self._u

    @property
    def y_ref(self) -> FloatArray:
        """``[theta_m; dtheta_m; tau; dtau]`` on the reference (module doc), shape ``(4n,)``."""
        out = self._ref_q.copy()
        out[: self.n] += self._ref_g
        return out

    def modal_command(self, theta: FloatArray, dtheta: FloatArray, tau: FloatArray, dtau: FloatArray) -> FloatArray:
        """``w`` of eq. 33 [N m], link coordinates, computed term by term (for checks, not speed).

        Parameters
        ----------
        theta, dtheta
            Motor positions [rad] and velocities [rad/s], link coordinates, shape ``(n,)``.
        tau, dtau
            Joint torques [N m] and their rates [N m/s], link coordinates, shape ``(n,)``.
        """
        K_c, _, _ = self.gains.controller_model(self.robot.K, self.robot.D, self.robot.J)
        g = self.gains
        g_d = self.robot.rigid_body.gravity(self.q_d) if self.gravity_compensation else np.zeros(self.n)
        Ki = np.linalg.inv(K_c)
        return np.asarray(
            g.K_P @ (self.theta_d - theta)
            - g.K_D @ dtheta
            - g.K_T @ Ki @ tau
            - g.K_S @ Ki @ dtau
            + (K_c + g.K_T) @ Ki @ g_d
        )
