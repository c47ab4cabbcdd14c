"""The motor-command noise a design gets from the sensors: the sampled linear loop and a discrete Lyapunov equation.

At a rest configuration ``q_d`` the loop is linear: the plant (eq. 4-6 in motor
coordinates, no friction, gravity linearised with ``G_q = dg/dq(q_d)``), held by a
zero-order hold over the control period ``dt`` and discretised exactly::

    x[k+1] = Phi x[k] + Gamma u[k],      x = [theta_m, dtheta_m, q, dq] (deviations)

and the controller as it runs (:mod:`flexjoint.simulation.kernel`): at sample ``k`` it
reads ``theta_m + e`` (encoder quantisation ``e``, modelled as white and uniform,
variance ``Delta_k^2 / 12`` for motor ``k``) and ``tau + w`` (torque-sensor noise ``w``,
variance ``sigma_j^2`` for joint ``j``; :class:`~flexjoint.model.sensors.Sensors`, one value
for every joint or one per joint), differentiates both with the first-order filtered differences
``v[k] = (1 - a) v[k-1] + (a / dt) (y[k] - y[k-1])`` (or takes the true derivatives,
``derivative="ideal"``), and commands ``u = G y`` (:mod:`flexjoint.design.control_law`).
With the controller's memory ``z[k] = y[k-1]`` (the previous readings and filter
outputs), ``y[k] = M_x x[k] + M_z z[k] + M_v v[k]`` for the noise ``v = [e, w]``, and
the augmented state ``s = [x; z]`` obeys::

    s[k+1] = A_s s[k] + B_s v[k],   A_s = [[Phi + Gamma G M_x, Gamma G M_z], [M_x, M_z]],
                                    B_s = [[Gamma G M_v], [M_v]]

Its stationary covariance solves the discrete Lyapunov equation
``P = A_s P A_s^T + B_s V B_s^T`` (``V = diag(Delta_1^2/12, ..., Delta_n^2/12, sigma_1^2, ...,
sigma_n^2)``), and the command's covariance is ``G (M P M^T + M_v V M_v^T) G^T`` with
``M = [M_x, M_z]``: its diagonal is the RMS of each motor's command at rest caused by the sensors alone. No simulation.

The sampled loop must be stable for a stationary covariance to exist (all
eigenvalues of ``A_s`` inside the unit circle); otherwise the result says so and
carries no numbers.

Quantisation is white only where the motor's own jitter spans the quantum. The result
gives that jitter (``position_jitter_rad``, the predicted standard deviation of
``theta_m``): where it is well below the encoder resolution (a motor that barely
moves at rest) the reading changes at few samples, and the white model over-predicts
the encoder's share; measured on medical-7dof's base motor (jitter 0.13 quanta) by
25 %, within 10 % on the motors whose jitter is a quantum or more.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from .._blocks import block_pattern, joint_components, states_of
from .._checks import FloatArray, as_vector
from ..errors import DesignError, ValidationError
from ..model.robot import FlexibleJointRobot
from ..model.sensors import Sensors
from .control_law import motor_command_matrix
from .gains import Gains

__all__ = ["CommandNoise", "command_noise", "continuous_plant", "sampled_loop"]


@dataclass(frozen=True, eq=False)
class CommandNoise:
    """The predicted command noise of a design at rest.

    Attributes
    ----------
    rms_Nm : numpy.ndarray or None, shape (n,)
        Standard deviation of each motor's command [N m] caused by the sensors
        (``None`` when the sampled loop is unstable).
    from_torque_sensors_Nm, from_encoders_Nm : numpy.ndarray or None, shape (n,)
        The same with only the torque-sensor noise or only the encoder quantisation [N m].
    torque_limit_Nm : numpy.ndarray or None, shape (n,)
        The motors' limits [N m] (``None`` when the model has none).
    position_jitter_rad : numpy.ndarray or None, shape (n,)
        Predicted standard deviation of each motor position ``theta_m`` [rad] (module doc).
    spectral_radius : float
        Largest ``|eig(A_s)|`` of the sampled loop: below 1 when it is stable.
    rate_hz : float
        The controller rate [Hz].
    q_d : numpy.ndarray, shape (n,)
        The rest configuration [rad].
    """

    rms_Nm: FloatArray | None
    from_torque_sensors_Nm: FloatArray | None
    from_encoders_Nm: FloatArray | None
    torque_limit_Nm: FloatArray | None
    position_jitter_rad: FloatArray | None
    spectral_radius: float
    rate_hz: float
    q_d: FloatArray

    @property
    def stable(self) -> bool:
        """The sampled linear loop is stable (a stationary noise exists)."""
        return bool(self.spectral_radius < 1.0)

    def fraction_of_limit(self) -> FloatArray | None:
        """``rms_Nm / torque_limit_Nm`` per motor [-], or ``None`` (no limits, or unstable)."""
        if self.rms_Nm is None or self.torque_limit_Nm is None:
            return None
        return np.asarray(self.rms_Nm / self.torque_limit_Nm)

    def to_dict(self) -> dict[str, Any]:
        """JSON content: per motor ``m1``, ``m2``, ... the RMS [N m], its sources, the limit and the fraction."""
        frac = self.fraction_of_limit()
        motors = []

        def at(a: FloatArray | None, k: int) -> float | None:
            return None if a is None else float(a[k])

        for k in range(self.q_d.shape[0]):
            motors.append(
                {
                    "motor": f"m{k + 1}",
                    "rms_Nm": at(self.rms_Nm, k),
                    "from_torque_sensors_Nm": at(self.from_torque_sensors_Nm, k),
                    "from_encoders_Nm": at(self.from_encoders_Nm, k),
                    "torque_limit_Nm": at(self.torque_limit_Nm, k),
                    "fraction_of_limit": at(frac, k),
                    "position_jitter_rad": at(self.position_jitter_rad, k),
                }
            )
        return {
            "stable": self.stable,
            "spectral_radius": self.spectral_radius,
            "rate_hz": self.rate_hz,
            "q_d": [float(v) for v in self.q_d],
            "motors": motors,
        }

    def text(self) -> str:
        """A readable block: per motor the RMS, its sources and the share of the torque limit."""
        if self.rms_Nm is None:
            return f"predicted command noise: none (the sampled loop at {self.rate_hz:.0f} Hz is unstable)"
        out = [f"Predicted command noise at rest (sensors only, sampled loop at {self.rate_hz:.0f} Hz)"]
        out.append(f"  {'motor':<6} {'rms [N m]':>10} {'torque sensors':>15} {'encoders':>9} {'of limit':>9}")
        frac = self.fraction_of_limit()
        for k in range(self.q_d.shape[0]):
            share = "-" if frac is None else f"{100 * frac[k]:.1f} %"
            enc = self.from_encoders_Nm[k] if self.from_encoders_Nm is not None else float("nan")
            tor = self.from_torque_sensors_Nm[k] if self.from_torque_sensors_Nm is not None else float("nan")
            out.append(f"  m{k + 1:<5} {self.rms_Nm[k]:>10.4g} {tor:>15.4g} {enc:>9.4g} {share:>9}")
        return "\n".join(out)


#: How many rest configurations and periods of one robot keep their discretised plant (:func:`_plant`).
_PLANTS_PER_ROBOT = 16


def continuous_plant(robot: FlexibleJointRobot, qd: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(A, B)``, shapes ``(4n, 4n)``, ``(4n, n)``: the plant at rest at ``qd``, ``dx/dt = A x + B u_m`` with
    ``x = [theta_m, dtheta_m, q, dq]`` (deviations, motor coordinates; module doc), no friction.

    Parameters
    ----------
    robot
        The plant.
    qd
        The rest configuration [rad], shape ``(n,)``.
    """
    n = robot.n
    T, K, D = robot.T, robot.K, robot.D
    Jm_inv = np.diag(1.0 / robot.motors.inertia)
    M_inv = np.linalg.inv(robot.mass_matrix(qd))
    G_q = robot.rigid_body.gravity_jacobian(qd)
    Z, I = np.zeros((n, n)), np.eye(n)
    # continuous plant, motor coordinates: x = [theta_m, dtheta_m, q, dq]
    KT, DT = K @ T, D @ T
    A = np.block(
        [
            [Z, I, Z, Z],
            [-Jm_inv @ T.T @ KT, -Jm_inv @ T.T @ DT, Jm_inv @ T.T @ K, Jm_inv @ T.T @ D],
            [Z, Z, Z, I],
            [M_inv @ KT, M_inv @ DT, -M_inv @ (K + G_q), -M_inv @ D],
        ]
    )
    B = np.vstack([Z, Jm_inv, Z, Z])
    return A, B


def _plant(robot: FlexibleJointRobot, qd: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """``(Phi, Gamma)``, shapes ``(4n, 4n)``, ``(4n, n)``: the plant at rest at ``qd`` held over ``dt`` (module doc).

    It does not depend on the gains, so a design search that predicts the noise of many designs discretises
    the plant once: it is cached on the robot (immutable), per configuration and period, as read-only arrays.
    """
    cache = robot.__dict__.setdefault("_sampled_plants", {})
    key = (np.ascontiguousarray(qd, dtype=float).tobytes(), float(dt))
    hit = cache.get(key)
    if hit is not None:
        return hit
    n = robot.n
    A, B = continuous_plant(robot, qd)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise ValidationError("robot", "a plant with finite matrices at rest at q_d", "non-finite entries")
    # zero-order hold, exactly: expm of [[A, B], [0, 0]] dt, for each group of joints the plant couples
    Phi, Gamma = np.zeros((4 * n, 4 * n)), np.zeros((4 * n, n))
    for joints in joint_components(block_pattern(A, n) | block_pattern(B, n)):
        st, m = states_of(joints, n, 4), len(joints)
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow is named below, without numpy's warning
            E = scipy.linalg.expm(np.block([[A[np.ix_(st, st)], B[np.ix_(st, joints)]], [np.zeros((m, 5 * m))]]) * dt)
        Phi[np.ix_(st, st)], Gamma[np.ix_(st, joints)] = E[: 4 * m, : 4 * m], E[: 4 * m, 4 * m :]
    if not (np.all(np.isfinite(Phi)) and np.all(np.isfinite(Gamma))):
        raise DesignError(
            "robot", f"a plant whose loop sampled at {1.0 / dt:g} Hz has finite entries",
            "entries beyond the float range (its stiffness, inertia or gravity numbers overflow the exact "
            "discretisation)",
        )  # fmt: skip
    Phi.flags.writeable = False
    Gamma.flags.writeable = False
    if len(cache) >= _PLANTS_PER_ROBOT:
        cache.pop(next(iter(cache)))
    cache[key] = (Phi, Gamma)
    return Phi, Gamma


def sampled_loop(
    robot: FlexibleJointRobot,
    gains: Gains | None,
    *,
    rate_hz: float = 3000.0,
    sensors: Sensors | None = None,
    q_d: object | None = None,
    command_matrix: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(A_s, B_s, C_u, D_u)`` of the sampled loop (module doc): ``u = C_u s + D_u v``.

    Shapes ``(8n, 8n)``, ``(8n, 2n)``, ``(n, 8n)``, ``(n, 2n)``; ``sensors`` default the robot's.
    ``command_matrix``, shape ``(n, 4n)``: the law's gain on ``[theta_m, dtheta_m, tau, dtau]`` in place of the
    gains' (a law linearised at ``q_d``: an impedance's, :func:`~flexjoint.design.impedance_linear.
    command_matrix`); ``gains`` is then ``None``.

    Raises
    ------
    DesignError
        When the sampled loop has an entry beyond the float range (a plant or gains whose numbers
        overflow the discretisation), naming the robot or the gains.
    """
    n = robot.n
    sens = (robot.sensors if sensors is None else sensors).check(n=robot.n, joints=robot.joints)
    if not (np.isfinite(rate_hz) and rate_hz > 0.0):
        raise ValidationError("rate_hz", "a positive controller rate [Hz]", repr(rate_hz))
    qd = robot.operating_point if q_d is None else as_vector(q_d, "q_d", n)
    dt = 1.0 / float(rate_hz)
    T, K = robot.T, robot.K
    Phi, Gamma = _plant(robot, qd, dt)
    Z, I = np.zeros((n, n)), np.eye(n)
    KT = K @ T
    C_th = np.hstack([I, Z, Z, Z])
    C_dth = np.hstack([Z, I, Z, Z])
    C_tau = np.hstack([KT, Z, -K, Z])
    C_dtau = np.hstack([Z, KT, Z, -K])
    if command_matrix is not None:
        Gu = np.asarray(command_matrix, dtype=float)
    elif gains is None:
        raise ValidationError("gains", "gains or a command matrix", "neither")
    else:
        with np.errstate(over="ignore", invalid="ignore"):
            Gu = motor_command_matrix(robot, gains)
    # y = M_x x + M_z z + M_v v, z = [theta_meas, vel, tau_meas, dtau] of the previous sample
    M_x = np.zeros((4 * n, 4 * n))
    M_z = np.zeros((4 * n, 4 * n))
    M_v = np.zeros((4 * n, 2 * n))
    th, vel, tau, dtau = (slice(i * n, (i + 1) * n) for i in range(4))
    M_x[th], M_v[th, :n] = C_th, I
    M_x[tau], M_v[tau, n:] = C_tau, I
    if sens.derivative == "ideal":
        M_x[vel], M_x[dtau] = C_dth, C_dtau
    else:
        a = sens.filter_coefficient(dt)
        M_x[vel], M_z[vel, vel], M_z[vel, th], M_v[vel, :n] = (a / dt) * C_th, (1 - a) * I, -(a / dt) * I, (a / dt) * I
        M_x[dtau], M_z[dtau, dtau], M_z[dtau, tau] = (a / dt) * C_tau, (1 - a) * I, -(a / dt) * I
        M_v[dtau, n:] = (a / dt) * I
    with np.errstate(over="ignore", invalid="ignore"):
        A_s = np.block([[Phi + Gamma @ Gu @ M_x, Gamma @ Gu @ M_z], [M_x, M_z]])
        B_s = np.vstack([Gamma @ Gu @ M_v, M_v])
        C_u, D_u = Gu @ np.hstack([M_x, M_z]), Gu @ M_v
    if not all(np.all(np.isfinite(X)) for X in (A_s, B_s, C_u, D_u)):
        raise DesignError(
            "gains", f"gains whose loop sampled at {float(rate_hz):g} Hz has finite entries",
            "entries beyond the float range (the gains or lambda_J overflow the motor command)",
        )  # fmt: skip
    return A_s, B_s, C_u, D_u


def _components(A_s: FloatArray, B_s: FloatArray, C_u: FloatArray, n: int) -> list[NDArray[np.intp]]:
    """The joints, in groups that the sampled loop couples (:mod:`flexjoint._blocks`): two joints are coupled when
    any entry of ``A_s``, ``B_s`` (a joint's two noise inputs) or ``C_u`` (its motor's command) links them. A
    rigid body's dense ``M(q)`` couples every joint (one group, the whole loop as it is)."""
    coupled = block_pattern(A_s, n) | block_pattern(B_s, n) | block_pattern(C_u, n).T
    return joint_components(coupled)


def command_noise(
    robot: FlexibleJointRobot,
    gains: Gains | None,
    *,
    rate_hz: float = 3000.0,
    sensors: Sensors | None = None,
    q_d: object | None = None,
    sources: bool = True,
    command_matrix: FloatArray | None = None,
) -> CommandNoise:
    """The stationary RMS of each motor command caused by the sensors, at rest at ``q_d`` (module doc).

    Parameters
    ----------
    robot, gains
        Plant and controller.
    rate_hz
        Controller rate [Hz].
    sensors
        The measurement model; default the robot's (``robot.sensors``).
    q_d
        Rest configuration [rad], default the robot's operating point (``home``, else zeros).
    sources
        Also split the RMS into the torque sensors' and the encoders' shares (two more
        Lyapunov equations; a design search leaves them out).
    command_matrix
        A law's gain on the sensors in place of the gains' (:func:`sampled_loop`); ``gains`` is then ``None``.

    Raises
    ------
    DesignError
        When the sampled loop has an entry beyond the float range (:func:`sampled_loop`).
    """
    n = robot.n
    sens = (robot.sensors if sensors is None else sensors).check(n=robot.n, joints=robot.joints)
    A_s, B_s, C_u, D_u = sampled_loop(robot, gains, rate_hz=rate_hz, sensors=sens, q_d=q_d,
                                      command_matrix=command_matrix)  # fmt: skip
    # joints that neither the plant nor the law couples are independent loops: one small problem each
    parts = [states_of(idx, n, 8) for idx in _components(A_s, B_s, C_u, n)]
    rho = max(float(np.max(np.abs(np.linalg.eigvals(A_s[np.ix_(s, s)])))) for s in parts)
    lim = robot.motors.torque_limit
    qd = robot.operating_point if q_d is None else as_vector(q_d, "q_d", n)
    if rho >= 1.0:
        return CommandNoise(None, None, None, lim, None, rho, float(rate_hz), qd)
    var_e = sens.encoder_resolutions(n) ** 2 / 12.0  # per motor
    var_w = sens.torque_noises(n) ** 2  # per joint
    none = np.zeros(n)

    def variances(v_e: FloatArray, v_w: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Stationary variances of the commands [N m^2] and of the motor positions [rad^2] for the noise
        variances ``v_e`` (each motor's encoder) and ``v_w`` (each joint's torque sensor)."""
        V = np.diag(np.concatenate([v_e, v_w]))
        Q = B_s @ V @ B_s.T
        cmd, pos = np.zeros(n), np.zeros(n)
        for st in parts:
            joints = st[st < n]
            # the bilinear transform at every size (scipy solves fewer than 10 states by Kronecker products,
            # ill-conditioned here: the loop mixes N m and rad; the whole loop of a joint pair is 16 states)
            P = scipy.linalg.solve_discrete_lyapunov(A_s[np.ix_(st, st)], Q[np.ix_(st, st)], method="bilinear")
            Cu = C_u[np.ix_(joints, st)]
            cmd[joints] = np.diag(Cu @ P @ Cu.T)
            pos[joints] = np.diag(P)[: len(joints)]
        cmd += np.diag(D_u @ V @ D_u.T)
        return np.maximum(cmd, 0.0), np.maximum(pos, 0.0)

    def rms(v: FloatArray) -> FloatArray:
        return np.asarray(np.sqrt(v))

    if sources:  # the loop is linear in the noise: the two sources' variances add
        (enc, enc_pos), (tor, tor_pos) = variances(var_e, none), variances(none, var_w)
        total, position = enc + tor, enc_pos + tor_pos
    else:
        total, position = variances(var_e, var_w)
    return CommandNoise(
        rms_Nm=rms(total),
        from_torque_sensors_Nm=rms(tor) if sources else None,
        from_encoders_Nm=rms(enc) if sources else None,
        torque_limit_Nm=None if lim is None else lim.copy(),
        position_jitter_rad=rms(position),
        spectral_radius=rho,
        rate_hz=float(rate_hz),
        q_d=qd,
    )
