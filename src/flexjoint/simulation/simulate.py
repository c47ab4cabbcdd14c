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

from dataclasses import asdict
from typing import Any

import numpy as np

from .._checks import FloatArray
from .._version import __version__
from ..design.gains import Gains
from ..errors import SimulationError, ValidationError
from ..model.robot import FlexibleJointRobot
from ..model.sensors import Sensors
from ..runtime.controller import StateFeedbackController
from .result import SIGNALS, SimulationResult
from .scenario import Scenario

__all__ = ["COMPENSATIONS", "DEFAULT_COMPENSATION", "check_simulation_options", "simulate", "simulate_open_loop"]

COMPENSATIONS = ("none", "exact", "observer")
#: The friction compensation of :func:`simulate`, the command line and :func:`~flexjoint.reports.compare.compare`
#: when none is given: the friction observer, as the robot runs it.
DEFAULT_COMPENSATION = "observer"


def check_simulation_options(
    *,
    compensation: str = DEFAULT_COMPENSATION,
    rate_hz: float = 3000.0,
    substeps: int = 2,
    observer_bandwidth_hz: float = 20.0,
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


def _limits(robot: FlexibleJointRobot, torque_limits: bool) -> list[float] | None:
    """The motor torque limits the run saturates at [N m], or ``None`` (no limits)."""
    lim = robot.motors.torque_limit
    return None if not torque_limits or lim is None else [float(v) for v in lim]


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
    compensation: str = DEFAULT_COMPENSATION,
    observer_bandwidth_hz: float = 20.0,
    sensors: Sensors | None = None,
    torque_limits: bool = True,
    gravity_compensation: bool = True,
    seed: int = 0,
    progress: Any = None,
    feedforward: bool = False,
    controller: Any = None,
    integration: str | None = None,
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
        ``"none"``, ``"exact"`` or ``"observer"`` (default, :data:`DEFAULT_COMPENSATION`).
    observer_bandwidth_hz
        Bandwidth of the friction observer [Hz].
    sensors
        Measurement model; default the robot's own (``robot.sensors``, from its model file).
    torque_limits
        Saturate the command at the motors' torque limits (when the model has them).
    gravity_compensation
        Use ``g(q_d)`` in ``theta_d`` and the feed-forward (eq. 33, 39).
    seed
        Seed of every random draw.
    feedforward
        Track the scenario's smooth reference (``scenario.reference``) with the feed-forward of
        :mod:`flexjoint.runtime.feedforward` (:meth:`StateFeedbackController.tracking_offsets`);
        without it, the regulator follows ``q_d`` as it moves.
    progress
        Optional ``progress(t_done, t_total)`` [s], called after every simulated second
        of runs longer than one second.
    integration
        For a configuration-dependent rigid body (a URDF): ``"fast"`` (default when a C compiler is
        present) evaluates compiled rigid-body terms inside the loop at each period's start and holds
        them, as ``"per-period"`` does from Python (the fallback, and today's loop); ``"exact"``
        evaluates them at every integrator stage (no frozen rigid body). Ignored for a
        constant-inertia robot.
    controller
        Software in the loop: a folder written by :func:`~flexjoint.export.export_c` (or its
        :class:`~flexjoint.export.CompiledController`), compiled with the system C compiler; its
        ``fj_set_reference`` (``fj_set_reference_state`` with ``feedforward``) and
        ``fj_motor_command`` (``fj_observer_command`` with the observer) run in place of the Python
        controller, called from the compiled loop. It must be made from ``gains``, and for the
        observer for this ``rate_hz`` and ``observer_bandwidth_hz``.

    Raises
    ------
    SimulationError
        When the state diverges (with the time and the state that left first).
    """
    sens = (robot.sensors if sensors is None else sensors).check()
    check_simulation_options(
        compensation=compensation, rate_hz=rate_hz, substeps=substeps, observer_bandwidth_hz=observer_bandwidth_hz
    )
    n = robot.n
    dt = 1.0 / float(rate_hz)
    N = int(np.floor(scenario.duration / dt + 1e-9)) + 1
    t: FloatArray = np.arange(N, dtype=np.float64) * dt

    ctrl = StateFeedbackController(robot, gains, gravity_compensation=gravity_compensation)
    observer_on = compensation == "observer" and friction
    compiled = None if controller is None else _compiled(controller, robot, gains, rate_hz=rate_hz,
        observer=observer_on, observer_bandwidth_hz=observer_bandwidth_hz,
        gravity_compensation=gravity_compensation)  # fmt: skip
    q_d: FloatArray = np.asarray(scenario.q_d(t), dtype=np.float64)
    tau_ext: FloatArray = np.asarray(scenario.tau_ext(t), dtype=np.float64)
    for name, arr in (("scenario.q_d", q_d), ("scenario.tau_ext", tau_ext)):
        if arr.shape != (N, n) or not np.all(np.isfinite(arr)):
            raise ValidationError(name, f"finite values of shape ({N}, {n})", f"shape {arr.shape}")
    if feedforward:
        if scenario.reference is None:
            raise ValidationError(
                "feedforward", "a scenario with a smooth reference (Scenario.from_reference, or --reference)",
                f"the scenario {scenario.name!r} without one",
            )  # fmt: skip
        from ..runtime.feedforward import reference_states

        states = reference_states(
            robot, t, scenario.reference.derivatives(t), model=gains.controller_model(robot.K, robot.D, robot.J)
        )
        u0, theta_d = ctrl.tracking_offsets(states)
        loop_reference = {"states": np.hstack([states.q_d, states.theta_d, states.dtheta_d, states.ddtheta_d,
                                               states.tau_d, states.dtau_d])}  # fmt: skip
    else:
        u0, theta_d = ctrl.offsets(q_d)
        loop_reference = {"q_d": q_d}
    external = None
    if compiled is not None:
        from .kernel import controller_function

        address, memory, keep = compiled.loop_controller(**loop_reference, observer=observer_on)
        external = (controller_function(address), memory, keep)
    signals, integration_used = _run(
        robot, ctrl.G, u0, tau_ext, np.asarray(scenario.q_start, dtype=float), dt, substeps=substeps,
        sensors=sens, friction=friction and compensation != "exact",
        observer_bandwidth_hz=observer_bandwidth_hz if observer_on and external is None else 0.0,
        torque_limits=torque_limits, seed=seed, progress=progress,
        controller=None if external is None else external[:2], integration=integration,
    )  # fmt: skip
    del external  # the C controller's memory lived until here
    signals = {"q_d": q_d, "theta_d": theta_d, **signals}
    metadata: dict[str, Any] = {
        "flexjoint_version": __version__,
        "model": robot.name,
        "controller": gains.method,
        "design": gains.design,
        "lambda_J": gains.lambda_J,
        "scenario": {"name": scenario.name, "duration": scenario.duration, **scenario.events},
        "rate_hz": float(rate_hz),
        "substeps": int(substeps),
        "friction": bool(friction),
        "compensation": compensation,
        "observer_bandwidth_hz": float(observer_bandwidth_hz),
        "sensors": asdict(sens),
        "torque_limits": bool(torque_limits),
        "torque_limit_Nm": _limits(robot, torque_limits),
        "gravity_compensation": bool(gravity_compensation),
        "feedforward": bool(feedforward),
        "seed": int(seed),
        "controller_code": None if compiled is None else str(compiled.directory),
        "integration": integration_used,
    }
    return SimulationResult(t, {k: signals[k] for k in SIGNALS if k in signals}, robot.joints, metadata)


def _run(
    robot: FlexibleJointRobot,
    gain: FloatArray,
    u0: FloatArray,
    tau_ext: FloatArray,
    q_start: FloatArray,
    dt: float,
    *,
    substeps: int,
    sensors: Sensors,
    friction: bool,
    observer_bandwidth_hz: float,
    torque_limits: bool,
    seed: int,
    progress: Any = None,
    controller: tuple[Any, int] | None = None,
    integration: str | None = None,
) -> tuple[dict[str, FloatArray], str]:
    """Run the compiled loop ``u_m = gain y + u0[k]`` from rest at ``q_start``; return the plant's signals
    and the integration mode used (``"constant"`` for a constant-inertia robot).

    ``observer_bandwidth_hz`` 0 runs without the friction observer; ``controller`` is an external
    controller for the loop (:func:`~flexjoint.simulation.kernel.pack`).
    """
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

    from . import kernel

    # the rigid body: held in the kernel for the whole run (constant M, a sin(q) gravity), or
    # evaluated at the start of each control period and handed to it (the kernel copies it in)
    held = rb.constant_dynamics()
    M_inv, a = (np.linalg.inv(held[0]), held[1].copy()) if held is not None else (np.eye(n), np.zeros(n))
    mode, rigid = _integration_mode(rb, integration, held is not None)
    data = kernel.pack(
        T=robot.T, K=robot.K, D=robot.D, M_inv=M_inv, gravity_amplitude=a, motor_inertia=robot.motors.inertia,
        coulomb=fr.coulomb, viscous=fr.viscous, load=fr.load, torque_limit=limit, gain=gain,
        joint_torque_model=np.hstack([robot.T.T, robot.T.T @ robot.D @ np.linalg.inv(robot.K)]),
        u0=u0, tau_ext=tau_ext, torque_noise=noise, dt=dt, substeps=int(substeps),
        stick_velocity=float(fr.stick_velocity), friction=plant_friction,
        encoder_resolution=float(sensors.encoder_resolution),
        derivative_filter_coefficient=sensors.filter_coefficient(dt),
        ideal_derivatives=sensors.derivative == "ideal", observer_bandwidth=2.0 * np.pi * observer_bandwidth_hz,
        rigid_body_per_period=held is None and rigid is None, controller=controller,
        rigid_body=None if rigid is None else (kernel.rigid_body_function(rigid.address), kernel_mode(mode)),
    )  # fmt: skip
    q, dq = x[2 * n : 3 * n], x[3 * n :]  # views: x is updated in place
    unused = (np.eye(n), np.zeros(n), np.zeros((n, n)))  # the rigid-body arguments of a held run
    period_terms = rb.period_terms
    # per period: the compiled entry point called directly (no dispatch, no wrapper: microseconds count here)
    per_period = held is None and rigid is None
    loop = kernel.fast_entry(x, period_terms(q, dq), data) if per_period else kernel.run_loop

    chunk = max(1, round(1.0 / dt))  # one simulated second per progress report
    done = 0
    while done < N:
        stop = min(N, done + chunk)
        if not per_period:
            reached = kernel.run(x, done, stop, unused, data)
        else:
            # a configuration-dependent rigid body, evaluated once per control period
            reached = done
            for k in range(done, stop):
                reached = loop(x, k, k + 1, *period_terms(q, dq), *data)  # type: ignore[arg-type]
                if reached <= k:
                    break
        if reached < stop:
            done = reached
            break
        full = stop - done == chunk  # not the few samples of a last, partial second: one line per second
        done = stop
        if progress is not None and N > chunk and full:
            progress(done * dt, N * dt)
    if done < N:
        bad = int(np.flatnonzero(~np.isfinite(x) | (np.abs(x) > 1e8))[0])
        raise SimulationError(
            f"the simulation diverged at t = {done * dt:.4g} s: {_state_name(robot, bad)} left the finite range "
            f"(|x| > 1e8); the closed loop is unstable or the controller rate too low for it",
            time=done * dt,
            state=_state_name(robot, bad),
        )
    rec = kernel.records(data)
    T = robot.T
    theta, dtheta = rec["theta_m"] @ T.T, rec["dtheta_m"] @ T.T
    signals = dict(rec)
    signals.update(
        {
            "theta": theta,
            "dtheta": dtheta,
            "tau": (theta - rec["q"]) @ robot.K.T,
            "tau_ext": tau_ext,
        }
    )
    if not plant_friction:
        signals["tau_fric_m"] = np.zeros((N, n))
    return signals, mode


INTEGRATIONS = ("fast", "exact", "per-period")


def kernel_mode(mode: str) -> int:
    """The kernel's ``CF_RIGID_BODY_MODE`` of a compiled integration mode."""
    from . import kernel

    return kernel.RB_COMPILED_EXACT if mode == "exact" else kernel.RB_COMPILED_PERIOD


def _integration_mode(rb: Any, integration: str | None, constant: bool) -> tuple[str, Any]:
    """``(mode, compiled rigid body or None)`` for a run (``simulate``'s ``integration``)."""
    if integration is not None and integration not in INTEGRATIONS:
        raise ValidationError("integration", f"one of {list(INTEGRATIONS)}", repr(integration))
    if constant:
        return "constant", None
    if integration == "per-period":
        return "per-period", None
    from ..errors import CompilerError

    try:
        compiled = rb.compiled_terms()
    except (CompilerError, ValidationError, OSError) as exc:  # no compiler, a URDF adam cannot build, no cache
        import warnings

        warnings.warn(f"{exc}; the rigid body is evaluated per control period from Python instead", stacklevel=3)
        compiled = None
    if compiled is None:
        if integration == "exact":
            raise ValidationError(
                "integration", "a rigid body with compiled terms for 'exact' (a URDF model and a C compiler)",
                f"a {type(rb).__name__} without them",
            )  # fmt: skip
        return "per-period", None
    return integration or "fast", compiled


def _compiled(
    controller: Any, robot: FlexibleJointRobot, gains: Gains, *, rate_hz: float, observer: bool,
    observer_bandwidth_hz: float, gravity_compensation: bool,
) -> Any:  # fmt: skip
    """The compiled controller of ``controller`` (a folder or a CompiledController), checked against the run."""
    from ..export import CompiledController, gains_hash

    c = controller if isinstance(controller, CompiledController) else CompiledController(controller)
    if c.n != robot.n:
        raise ValidationError(
            "controller", f"C code for {robot.n} joints", f"code for {c.n} (FJ_N) from {c.directory}"
        )
    if gains_hash(c.gains) != gains_hash(gains):
        raise ValidationError(
            "controller", "C code exported from the gains simulated", f"{c.directory}, made from other gains"
        )
    if not gravity_compensation:
        raise ValidationError("gravity_compensation", "True with exported C code (it compensates g(q_d))", "False")
    if observer:
        for name, want, got in (("rate_hz", c.rate_hz, rate_hz), ("observer_bandwidth_hz", c.observer_bandwidth_hz,
                                observer_bandwidth_hz)):  # fmt: skip
            if float(got) != want:
                raise ValidationError(
                    name, f"{want:g} Hz, what the C code's friction observer was exported for ({c.directory})",
                    f"{got:g}",
                )  # fmt: skip
    return c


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
    sens = (robot.sensors if sensors is None else sensors).check()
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
    signals, _ = _run(
        robot, np.zeros((n, 4 * n)), u, ext, np.zeros(n), dt, substeps=substeps, sensors=sens,
        friction=friction, observer_bandwidth_hz=0.0, torque_limits=torque_limits, seed=seed,
    )  # fmt: skip
    signals["q_d"] = np.zeros((N, n))
    signals["theta_d"] = np.zeros((N, n))
    metadata = {
        "flexjoint_version": __version__, "model": robot.name, "controller": "open loop",
        "rate_hz": float(rate_hz), "substeps": int(substeps), "friction": bool(friction),
        "sensors": asdict(sens), "torque_limits": bool(torque_limits),
        "torque_limit_Nm": _limits(robot, torque_limits), "seed": int(seed),
    }  # fmt: skip
    t: FloatArray = np.arange(N, dtype=np.float64) * dt
    return SimulationResult(t, {k: signals[k] for k in SIGNALS if k in signals}, robot.joints, metadata)
