"""Closed-loop simulation as the controller runs on the robot.

The plant is continuous (eq. 4-6 with friction eq. 14, motor side in motor
coordinates, link side through the rigid-body model); the controller is sampled at
``rate_hz`` (default 3 kHz) and its command held between samples (zero-order
hold). Per sample the controller sees what the robot measures:

* motor positions, quantised by the encoder resolution (motor coordinates);
* joint torques from the torque sensors, with white Gaussian noise;
* velocities and torque rates from differences of those readings, low-pass
  filtered (first order, ``derivative_cutoff_hz``), as a real controller computes
  them, or the true values (``derivative="ideal"``).

It computes eq. 33 + 22 + 19 (:class:`~flexjoint.runtime.StateFeedbackController`),
adds friction compensation, and saturates at the motor torque limits.

Friction compensation:

* ``"none"``;
* ``"exact"``: the true friction cancelled continuously (for analysis: the
  paper's assumption);
* ``"observer"``: a momentum observer per motor (as in De Luca's collision
  observers), ``r = L (J_m dtheta_m - p_0 - int (u_m - tau_jm + r) dt)``, with
  ``tau_jm = T^T (tau + D K^-1 dtau)`` from the torque sensors. Then
  ``dr/dt = L (-tau_fric - r)``: ``r`` follows minus the friction with first-order
  bandwidth ``L = 2 pi observer_bandwidth_hz``, and ``-r`` is added to the command.
  It needs no acceleration and only the motor model.

Integration: fixed-step classical Runge-Kutta, ``substeps`` per control period,
with the stiction logic of :mod:`~flexjoint.simulation.kernel`; the loop is
compiled with numba. Everything random is drawn from one seeded generator.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .._checks import FloatArray
from .._version import __version__
from ..design.gains import Gains
from ..errors import SimulationError, ValidationError
from ..model.rigid import ConstantInertia
from ..model.robot import FlexibleJointRobot
from ..runtime.controller import StateFeedbackController
from .result import SIGNALS, SimulationResult
from .scenario import Scenario

__all__ = ["COMPENSATIONS", "Sensors", "check_simulation_options", "simulate", "simulate_open_loop"]

COMPENSATIONS = ("none", "exact", "observer")


@dataclass(frozen=True)
class Sensors:
    """What the controller measures, and how it differentiates.

    Attributes
    ----------
    encoder_resolution : float
        Motor position quantum [rad] (motor coordinates, after the gear); 0 for none.
    torque_noise : float
        Standard deviation of the torque-sensor noise [N m]; 0 for none.
    derivative : str
        ``"filtered"`` (differences, first-order low-pass) or ``"ideal"`` (true values).
    derivative_cutoff_hz : float
        Cut-off of the derivative filter [Hz].
    """

    encoder_resolution: float = 2.0 * np.pi / 2**21
    torque_noise: float = 0.02
    derivative: str = "filtered"
    derivative_cutoff_hz: float = 1000.0

    @classmethod
    def ideal(cls) -> Sensors:
        """Exact measurements and derivatives: for checks against an ODE solver."""
        return cls(0.0, 0.0, "ideal", 1000.0)

    def check(self) -> None:
        """Validate the settings."""
        if self.derivative not in ("filtered", "ideal"):
            raise ValidationError("sensors.derivative", "'filtered' or 'ideal'", repr(self.derivative))
        for name in ("encoder_resolution", "torque_noise"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0.0):
                raise ValidationError(f"sensors.{name}", "a non-negative value", repr(v))
        if not (np.isfinite(self.derivative_cutoff_hz) and self.derivative_cutoff_hz > 0.0):
            raise ValidationError(
                "sensors.derivative_cutoff_hz", "a positive frequency [Hz]", repr(self.derivative_cutoff_hz)
            )


def check_simulation_options(
    *, compensation: str = "none", rate_hz: float = 3000.0, substeps: int = 2, observer_bandwidth_hz: float = 20.0
) -> None:
    """Validate the loop options of :func:`simulate` (the CLI checks them before it starts)."""
    if compensation not in COMPENSATIONS:
        raise ValidationError("compensation", f"one of {list(COMPENSATIONS)}", repr(compensation))
    if not (np.isfinite(rate_hz) and rate_hz > 0.0):
        raise ValidationError("rate_hz", "a positive controller rate [Hz]", repr(rate_hz))
    if int(substeps) < 1:
        raise ValidationError("substeps", "at least 1", repr(substeps))
    if not (np.isfinite(observer_bandwidth_hz) and observer_bandwidth_hz > 0.0):
        raise ValidationError("observer_bandwidth_hz", "a positive bandwidth [Hz]", repr(observer_bandwidth_hz))


def _state_name(robot: FlexibleJointRobot, index: int) -> str:
    n = robot.n
    block, i = divmod(index, n)
    name = ("theta_m", "dtheta_m", "q", "dq")[block]
    return f"{name}[{robot.joints[i]}]" if block >= 2 else f"{name}[motor {i + 1}]"


def simulate(
    robot: FlexibleJointRobot,
    gains: Gains,
    scenario: Scenario,
    *,
    rate_hz: float = 3000.0,
    substeps: int = 2,
    friction: bool = True,
    compensation: str = "none",
    observer_bandwidth_hz: float = 20.0,
    sensors: Sensors | None = None,
    torque_limits: bool = True,
    gravity_compensation: bool = True,
    seed: int = 0,
    progress: Any = None,
) -> SimulationResult:
    """Simulate the robot under the sampled controller (see module doc).

    Parameters
    ----------
    robot, gains, scenario
        Plant, controller and what to do.
    rate_hz
        Controller rate [Hz].
    substeps
        Runge-Kutta steps per control period.
    friction
        Include the model's motor friction (eq. 14) in the plant.
    compensation
        ``"none"``, ``"exact"`` or ``"observer"``.
    observer_bandwidth_hz
        Bandwidth of the friction observer [Hz].
    sensors
        Measurement model; default :class:`Sensors` (noise on).
    torque_limits
        Saturate the command at the motors' torque limits (when the model has them).
    gravity_compensation
        Use ``g(q_d)`` in ``theta_d`` and the feed-forward (eq. 33, 39).
    seed
        Seed of every random draw.
    progress
        Optional ``progress(t_done, t_total)`` [s], called after every simulated second
        of runs longer than one second.

    Raises
    ------
    SimulationError
        When the state diverges (with the time and the state that left first).
    """
    sens = Sensors() if sensors is None else sensors
    sens.check()
    check_simulation_options(
        compensation=compensation, rate_hz=rate_hz, substeps=substeps, observer_bandwidth_hz=observer_bandwidth_hz
    )
    n = robot.n
    dt = 1.0 / float(rate_hz)
    N = int(np.floor(scenario.duration / dt + 1e-9)) + 1
    t: FloatArray = np.arange(N, dtype=np.float64) * dt

    ctrl = StateFeedbackController(robot, gains, gravity_compensation=gravity_compensation)
    q_d: FloatArray = np.asarray(scenario.q_d(t), dtype=np.float64)
    tau_ext: FloatArray = np.asarray(scenario.tau_ext(t), dtype=np.float64)
    for name, arr in (("scenario.q_d", q_d), ("scenario.tau_ext", tau_ext)):
        if arr.shape != (N, n) or not np.all(np.isfinite(arr)):
            raise ValidationError(name, f"finite values of shape ({N}, {n})", f"shape {arr.shape}")
    u0, theta_d = ctrl.offsets(q_d)
    signals = _run(
        robot, ctrl.G, u0, tau_ext, np.asarray(scenario.q_start, dtype=float), dt, substeps=substeps,
        sensors=sens, friction=friction and
        compensation != "exact", observer_hz=observer_bandwidth_hz if compensation == "observer" and friction else 0.0,
        torque_limits=torque_limits, seed=seed, progress=progress,
    )  # fmt: skip
    signals = {"q_d": q_d, "theta_d": theta_d, **signals}
    metadata: dict[str, Any] = {
        "flexjoint_version": __version__,
        "model": robot.name,
        "controller": gains.method,
        "design": gains.spec,
        "lambda_J": gains.lambda_J,
        "scenario": {"name": scenario.name, "duration": scenario.duration, **scenario.events},
        "rate_hz": float(rate_hz),
        "substeps": int(substeps),
        "friction": bool(friction),
        "compensation": compensation,
        "observer_bandwidth_hz": float(observer_bandwidth_hz),
        "sensors": asdict(sens),
        "torque_limits": bool(torque_limits),
        "gravity_compensation": bool(gravity_compensation),
        "seed": int(seed),
    }
    return SimulationResult(t, {k: signals[k] for k in SIGNALS if k in signals}, robot.joints, metadata)


def _run(
    robot: FlexibleJointRobot,
    G: FloatArray,
    u0: FloatArray,
    tau_ext: FloatArray,
    q_start: FloatArray,
    dt: float,
    *,
    substeps: int,
    sensors: Sensors,
    friction: bool,
    observer_hz: float,
    torque_limits: bool,
    seed: int,
    progress: Any = None,
) -> dict[str, FloatArray]:
    """Run the compiled loop ``u_m = G y + u0[k]`` from rest at ``q_start``; return the plant's signals."""
    rb = robot.rigid_body
    n = robot.n
    N = u0.shape[0]
    # start at rest in the plant's equilibrium for q_start (eq. 39, 40 with the plant's K)
    theta0 = q_start + np.linalg.solve(robot.K, rb.gravity(q_start))
    x = np.concatenate([robot.transmission.T_inv @ theta0, np.zeros(n), q_start, np.zeros(n)])
    rng = np.random.default_rng(seed)
    noise = rng.normal(0.0, sensors.torque_noise, (N, n)) if sensors.torque_noise > 0 else np.zeros((N, n))
    fr = robot.friction
    limit = (
        robot.motors.torque_limit.copy()
        if torque_limits and robot.motors.torque_limit is not None
        else np.full(n, np.inf)
    )
    plant_friction = friction and not fr.is_zero()
    alpha = 1.0 - np.exp(-2.0 * np.pi * sensors.derivative_cutoff_hz * dt)
    L = 2.0 * np.pi * observer_hz
    tjm_model = np.hstack([robot.T.T, robot.T.T @ robot.D @ np.linalg.inv(robot.K)])

    from . import kernel

    constant = isinstance(rb, ConstantInertia)
    if isinstance(rb, ConstantInertia):
        M_inv, a = np.linalg.inv(rb.M), rb.a.copy()
    else:
        M_inv, a = np.eye(n), np.zeros(n)  # replaced every period
    P = kernel.pack_parameters(
        robot.T, robot.K, robot.D, M_inv, a, robot.motors.inertia, fr.coulomb, fr.viscous, fr.load
    )
    W = np.zeros((kernel._ROWS, n))
    S = np.zeros((kernel._S_ROWS, n))
    B = np.zeros((kernel._B_ROWS, 4 * n))
    rec_x = np.zeros((N, 4 * n))
    rec_u = np.zeros((N, n))
    rec_meas = np.zeros((N, 4 * n))
    rec_fric = np.zeros((N, n))
    rec_obs = np.zeros((N, n))
    rec_stuck = np.zeros((N, n))
    Jm = robot.motors.inertia.copy()

    # the rigid body of a period: held in P (constant inertia), or evaluated at the start of each
    # period and handed to the kernel with rb_update (the kernel copies it into P)
    rb_M_inv, rb_bias, rb_G_q = np.eye(n), np.zeros(n), np.zeros((n, n))
    args = (
        not constant, dt, int(substeps), P, W, S, B, Jm, np.ascontiguousarray(fr.viscous),
        float(fr.stick_velocity), plant_friction, np.ascontiguousarray(G), u0, tau_ext, limit, robot.K,
        float(sensors.encoder_resolution), noise, float(alpha), sensors.derivative == "ideal", float(L), tjm_model,
        rec_x, rec_u, rec_meas, rec_fric, rec_obs, rec_stuck,
    )  # fmt: skip
    loop: Any = kernel.run_loop
    link_terms = getattr(rb, "link_terms_views", None) or getattr(rb, "link_terms", None) or _link_terms_of(rb)
    q, dq = x[2 * n : 3 * n], x[3 * n :]  # views: x is updated in place
    if not constant:
        # one call per control period: skip numba's type dispatch after the first call (the
        # arguments' types never change within a run), which costs several microseconds a call
        first = link_terms(q, dq)
        loop(x, 0, 0, *first, *args)
        try:
            sig = tuple(kernel.run_loop.typeof_pyval(v) for v in (x, 0, 0, *first, *args))
            loop = kernel.run_loop.overloads[sig].entry_point  # type: ignore[attr-defined]
        except (KeyError, AttributeError):  # pragma: no cover - keep the dispatcher
            loop = kernel.run_loop

    chunk = max(1, round(1.0 / dt))  # one simulated second per progress report
    done = 0
    while done < N:
        stop = min(N, done + chunk)
        if constant:
            reached = int(loop(x, done, stop, rb_M_inv, rb_bias, rb_G_q, *args))
        else:
            # a configuration-dependent rigid body, evaluated once per control period
            reached = done
            for k in range(done, stop):
                reached = loop(x, k, k + 1, *link_terms(q, dq), *args)
                if reached <= k:
                    break
        if reached < stop:
            done = reached
            break
        done = stop
        if progress is not None and N > chunk:
            progress(done * dt, N * dt)
    if done < N:
        bad = int(np.flatnonzero(~np.isfinite(x) | (np.abs(x) > 1e8))[0])
        raise SimulationError(
            f"the simulation diverged at t = {done * dt:.4g} s: {_state_name(robot, bad)} left the finite range "
            f"(|x| > 1e8); the closed loop is unstable or the controller rate too low for it",
            time=done * dt,
            state=_state_name(robot, bad),
        )
    T = robot.T
    th_m, dth_m = rec_x[:, :n], rec_x[:, n : 2 * n]
    q, dq = rec_x[:, 2 * n : 3 * n], rec_x[:, 3 * n :]
    theta, dtheta = th_m @ T.T, dth_m @ T.T
    return {
        "q": q,
        "dq": dq,
        "theta_m": th_m,
        "dtheta_m": dth_m,
        "theta": theta,
        "dtheta": dtheta,
        "tau": (theta - q) @ robot.K.T,
        "tau_ext": tau_ext,
        "u_m": rec_u,
        "tau_fric_m": rec_fric if plant_friction else np.zeros((N, n)),
        "friction_estimate_m": rec_obs,
        "theta_m_measured": rec_meas[:, :n],
        "dtheta_m_estimated": rec_meas[:, n : 2 * n],
        "tau_measured": rec_meas[:, 2 * n : 3 * n],
        "dtau_estimated": rec_meas[:, 3 * n :],
        "stuck": rec_stuck,
    }


def _link_terms_of(rb: Any) -> Any:
    """``(M^-1, C dq + g, dg/dq)`` from the plain :class:`~flexjoint.model.rigid.RigidBody` protocol."""

    def terms(q: FloatArray, dq: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        return np.linalg.inv(rb.mass_matrix(q)), rb.nonlinear_effects(q, dq) + rb.gravity(q), rb.gravity_jacobian(q)

    return terms


def simulate_open_loop(
    robot: FlexibleJointRobot,
    u_m: FloatArray,
    *,
    rate_hz: float,
    tau_ext: FloatArray | None = None,
    sensors: Sensors | None = None,
    substeps: int = 4,
    friction: bool = True,
    torque_limits: bool = True,
    seed: int = 0,
) -> SimulationResult:
    """The robot under given motor torques ``u_m`` [N m], shape ``(N, n)``, held per sample (no controller).

    Starts at rest in the gravity equilibrium at ``q = 0``. Used for test-bed
    experiments (identification) and checks of the plant alone.
    """
    sens = Sensors() if sensors is None else sensors
    sens.check()
    check_simulation_options(rate_hz=rate_hz, substeps=substeps)
    n = robot.n
    u = np.ascontiguousarray(u_m, dtype=np.float64)
    if u.ndim != 2 or u.shape[1] != n or not np.all(np.isfinite(u)):
        raise ValidationError("u_m", f"finite motor torques of shape (N, {n})", f"shape {u.shape}")
    N = u.shape[0]
    ext = np.zeros((N, n)) if tau_ext is None else np.ascontiguousarray(tau_ext, dtype=np.float64)
    if ext.shape != (N, n):
        raise ValidationError("tau_ext", f"shape ({N}, {n})", f"shape {ext.shape}")
    dt = 1.0 / float(rate_hz)
    signals = _run(
        robot, np.zeros((n, 4 * n)), u, ext, np.zeros(n), dt, substeps=substeps, sensors=sens,
        friction=friction, observer_hz=0.0, torque_limits=torque_limits, seed=seed,
    )  # fmt: skip
    signals["q_d"] = np.zeros((N, n))
    signals["theta_d"] = np.zeros((N, n))
    metadata = {
        "flexjoint_version": __version__, "model": robot.name, "controller": "open loop",
        "rate_hz": float(rate_hz), "substeps": int(substeps), "friction": bool(friction),
        "sensors": asdict(sens), "torque_limits": bool(torque_limits), "seed": int(seed),
    }  # fmt: skip
    t: FloatArray = np.arange(N, dtype=np.float64) * dt
    return SimulationResult(t, {k: signals[k] for k in SIGNALS if k in signals}, robot.joints, metadata)
