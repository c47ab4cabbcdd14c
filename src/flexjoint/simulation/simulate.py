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

import inspect
import os
from collections.abc import Callable, Iterable, Mapping, Sized
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import asdict
from typing import Any, Literal, overload

import numpy as np

from .._checks import FloatArray, check_samples, check_seed
from .._version import __version__
from ..design.gains import Gains
from ..errors import SimulationError, ValidationError
from ..model.robot import FlexibleJointRobot
from ..model.sensors import Sensors
from ..runtime.controller import StateFeedbackController
from .health import loop_health
from .result import SIGNALS, SimulationResult
from .scenario import Scenario

__all__ = ["COMPENSATIONS", "DEFAULT_COMPENSATION", "check_simulation_options", "simulate", "simulate_batch",
           "simulate_open_loop"]  # fmt: skip

COMPENSATIONS = ("none", "exact", "observer")
#: The friction compensation of :func:`simulate`, the command line and :func:`~flexjoint.reports.compare.compare`
#: when none is given: the friction observer, as the robot runs it.
DEFAULT_COMPENSATION = "observer"


#: The memory of one control period of a run [bytes per joint]: the loop's records and inputs, the
#: result's signals and their table (what :func:`check_simulation_options` bounds)
BYTES_PER_PERIOD_AND_JOINT = 8 * 48
#: The fastest controller rate simulated [Hz]
MAX_RATE_HZ = 1e6
#: The most Runge-Kutta steps per period
MAX_SUBSTEPS = 1000


def check_simulation_options(
    *,
    compensation: str = DEFAULT_COMPENSATION,
    rate_hz: float = 3000.0,
    substeps: int = 2,
    observer_bandwidth_hz: float = 20.0,
    seed: int = 0,
    duration: float | None = None,
    n: int = 1,
) -> None:
    """Validate the loop options of :func:`simulate` (the CLI checks them before it starts); with ``duration``
    [s] and ``n`` joints, the run's size too (:func:`~flexjoint._checks.check_samples`)."""
    if compensation not in COMPENSATIONS:
        raise ValidationError("compensation", f"one of {list(COMPENSATIONS)}", repr(compensation))
    if not (np.isfinite(rate_hz) and rate_hz > 0.0):
        raise ValidationError("rate_hz", "a positive controller rate [Hz]", repr(rate_hz))
    if rate_hz > MAX_RATE_HZ:
        raise ValidationError("rate_hz", f"a controller rate up to {MAX_RATE_HZ:g} Hz", repr(rate_hz))
    if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise ValidationError("substeps", "at least 1", repr(substeps))
    if substeps > MAX_SUBSTEPS:
        raise ValidationError("substeps", f"at most {MAX_SUBSTEPS}", repr(substeps))
    check_seed(seed)
    if duration is not None:
        check_samples(duration, rate_hz, BYTES_PER_PERIOD_AND_JOINT * n)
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

    Returns
    -------
    SimulationResult
        With ``metadata["health"]``: the signs of an unstable or overdriven loop that stayed finite
        (a motor at its torque limit in more than 5 % of the periods, a joint running away), each
        naming the motor or joint and the time (:mod:`~flexjoint.simulation.health`); empty when
        none. They raise nothing.

    Raises
    ------
    SimulationError
        When the state diverges (with the time and the state that left first).
    """
    return _prepare(
        robot, gains, scenario, rate_hz=rate_hz, substeps=substeps, friction=friction, compensation=compensation,
        observer_bandwidth_hz=observer_bandwidth_hz, sensors=sensors, torque_limits=torque_limits,
        gravity_compensation=gravity_compensation, seed=seed, feedforward=feedforward, controller=controller,
        integration=integration,
    ).run(progress)  # fmt: skip


#: the arguments of :func:`simulate` a run of :func:`simulate_batch` may set
_RUN_KEYS = tuple(name for name in inspect.signature(simulate).parameters if name != "progress")
ERRORS = ("raise", "return")


@overload
def simulate_batch(
    robot: FlexibleJointRobot, gains: Gains, scenario: Scenario, runs: int | Iterable[Mapping[str, Any]], *,
    workers: int | None = ..., errors: Literal["raise"] = ..., progress: Callable[[int, int], None] | None = ...,
    **options: Any,
) -> list[SimulationResult]: ...  # fmt: skip


@overload
def simulate_batch(
    robot: FlexibleJointRobot, gains: Gains, scenario: Scenario, runs: int | Iterable[Mapping[str, Any]], *,
    workers: int | None = ..., errors: Literal["return"], progress: Callable[[int, int], None] | None = ...,
    **options: Any,
) -> list[SimulationResult | SimulationError]: ...  # fmt: skip


def simulate_batch(
    robot: FlexibleJointRobot,
    gains: Gains,
    scenario: Scenario,
    runs: int | Iterable[Mapping[str, Any]],
    *,
    workers: int | None = None,
    errors: str = "raise",
    progress: Callable[[int, int], None] | None = None,
    **options: Any,
) -> list[SimulationResult] | list[SimulationResult | SimulationError]:
    """Many simulations in one call, spread over the cores; one result per run, in the order of ``runs``.

    Run ``i`` is :func:`simulate` with ``robot``, ``gains``, ``scenario`` and ``options``, overridden by the
    entries of ``runs[i]`` (any of :func:`simulate`'s arguments but ``progress``: ``seed``, ``gains``, a
    perturbed ``robot``, another ``scenario``, ...). Each run gives the same result as :func:`simulate`
    with those arguments, bit for bit.

    The runs are prepared one after the other (the reference, the controller's offsets: milliseconds),
    then their compiled loops run in ``workers`` threads side by side: the loop releases the GIL, so a
    batch of URDF robots in ``fast`` or ``exact`` mode, or of constant-inertia robots, keeps every core
    busy with no copy of the data and no process to start. Runs in ``per-period`` mode call Python (and
    the rigid body's shared buffers) every period: they run one after the other in this thread.

    Parameters
    ----------
    robot, gains, scenario
        What every run shares unless it overrides it.
    runs
        One mapping of overrides per run (a list, or any iterable: a generator is drawn one run at a
        time, each as the previous ones run), or a number: that many runs with seeds ``seed, seed + 1,
        ...`` (``seed`` from ``options``, default 0).
    workers
        Threads [-]; default one per core.
    errors
        ``"raise"``: the first divergence (in run order) raises its :class:`~flexjoint.errors.SimulationError`;
        ``"return"``: it takes that run's place in the list.
    progress
        ``progress(done, total)`` after every finished run.
    **options
        Further arguments of :func:`simulate` for every run.
    """
    if errors not in ERRORS:
        raise ValidationError("errors", f"one of {list(ERRORS)}", repr(errors))
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1):
        raise ValidationError("workers", "a positive number of threads", repr(workers))
    if isinstance(runs, (int, np.integer)) and not isinstance(runs, bool):
        if runs < 1:
            raise ValidationError("runs", "a positive number of runs, or one mapping of overrides per run",
                                  repr(runs))  # fmt: skip
        first = int(options.get("seed", 0))
        runs = [{"seed": first + i} for i in range(int(runs))]
    elif isinstance(runs, (str, bytes, Mapping)) or not isinstance(runs, Iterable):
        raise ValidationError("runs", "a positive number of runs, or one mapping of overrides per run",
                              repr(runs)[:80])  # fmt: skip
    for name in options:
        if name not in _RUN_KEYS or name in ("robot", "gains", "scenario"):
            raise ValidationError(name, f"an argument of simulate ({', '.join(_RUN_KEYS[3:])})", "an unknown option")
    common: dict[str, Any] = {"robot": robot, "gains": gains, "scenario": scenario, **options}
    total = len(runs) if isinstance(runs, Sized) else 0  # 0: not known before the runs are drawn
    prepared: list[_Simulation] = []
    out: list[dict[str, FloatArray] | SimulationError | None] = []
    finished = 0

    def one(i: int) -> None:
        try:
            out[i] = prepared[i].loop.run()
        except SimulationError as exc:
            out[i] = exc

    def tick() -> None:
        nonlocal finished
        finished += 1
        if progress is not None:
            progress(finished, max(total, len(prepared)))

    n_threads = workers if workers is not None else os.cpu_count() or 1
    if total:
        n_threads = min(total, n_threads)
    serial: list[int] = []
    # each run goes to the threads as soon as it is prepared: preparing the next (and whatever makes the
    # overrides of a lazy ``runs``) overlaps the loops already running
    with ThreadPoolExecutor(max_workers=max(1, n_threads), thread_name_prefix="flexjoint-batch") as pool:
        futures = []
        for i, run in enumerate(runs):
            if not isinstance(run, Mapping):
                raise ValidationError(f"runs[{i}]", "a mapping of simulate's arguments", type(run).__name__)
            unknown = [k for k in run if k not in _RUN_KEYS]
            if unknown:
                raise ValidationError(f"runs[{i}]", f"arguments of simulate ({', '.join(_RUN_KEYS)})",
                                      f"{unknown[0]!r}")  # fmt: skip
            args = {**common, **run}
            prepared.append(_prepare(args.pop("robot"), args.pop("gains"), args.pop("scenario"), **args))
            out.append(None)
            if n_threads > 1 and prepared[i].loop.mode != "per-period":
                futures.append(pool.submit(one, i))
            else:
                serial.append(i)
        if not prepared:
            raise ValidationError("runs", "at least one run", "none")
        for i in serial:
            one(i)
            tick()
        for fut in as_completed(futures):
            fut.result()
            tick()
    results: list[SimulationResult | SimulationError] = []
    for i, (p, got) in enumerate(zip(prepared, out, strict=True)):
        if isinstance(got, SimulationError):
            if errors == "raise":
                raise SimulationError(f"run {i} of the batch: {got}", time=got.time, state=got.state)
            results.append(got)
        else:
            assert got is not None
            results.append(p.result(got))
    return results


class _Simulation:
    """A packed simulation (:func:`_prepare`): its loop, and how its result is made from the loop's signals."""

    def __init__(self, loop: _Loop, finish: Any, keep: Any = None) -> None:
        self.loop, self._finish, self._keep = loop, finish, keep  # keep: the C controller's memory

    def run(self, progress: Any = None) -> SimulationResult:
        """Run the loop (raises :class:`~flexjoint.errors.SimulationError`) and make the result."""
        return self.result(self.loop.run(progress))

    def result(self, signals: dict[str, FloatArray]) -> SimulationResult:
        """The result of this simulation from its loop's signals."""
        out: SimulationResult = self._finish(signals, self.loop.mode)
        self._keep = None  # the C controller's memory lived until here
        return out


def _prepare(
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
    feedforward: bool = False,
    controller: Any = None,
    integration: str | None = None,
) -> _Simulation:
    """Everything :func:`simulate` does before and after its loop; the loop packed, not run."""
    sens = (robot.sensors if sensors is None else sensors).check()
    check_simulation_options(
        compensation=compensation, rate_hz=rate_hz, substeps=substeps, observer_bandwidth_hz=observer_bandwidth_hz,
        seed=seed, duration=scenario.duration, n=robot.n,
    )  # fmt: skip
    n = robot.n
    dt = 1.0 / float(rate_hz)
    N = int(np.floor(scenario.duration / dt + 1e-9)) + 1
    t: FloatArray = np.arange(N, dtype=np.float64) * dt

    # the integration mode first: building the compiled rigid body also gives the offsets' g(q_d) (one call),
    # so that a run's offsets do not depend on whether an earlier run built it
    rb = robot.rigid_body
    integration_mode = _integration_mode(rb, integration, rb.constant_dynamics() is not None)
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
    loop = _pack(
        robot, ctrl.G, u0, tau_ext, np.asarray(scenario.q_start, dtype=float), dt, substeps=substeps,
        sensors=sens, friction=friction and compensation != "exact",
        observer_bandwidth_hz=observer_bandwidth_hz if observer_on and external is None else 0.0,
        torque_limits=torque_limits, seed=seed,
        controller=None if external is None else external[:2], integration=integration_mode,
    )  # fmt: skip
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
    }

    limit = metadata["torque_limit_Nm"]

    def finish(signals: dict[str, FloatArray], mode: str) -> SimulationResult:
        signals = {"q_d": q_d, "theta_d": theta_d, **signals}
        health = loop_health(t, q_d, signals["q"], signals["u_m"], None if limit is None else np.asarray(limit),
                             robot.joints)  # fmt: skip
        return SimulationResult(t, {k: signals[k] for k in SIGNALS if k in signals}, robot.joints,
                                {**metadata, "integration": mode, "health": health})  # fmt: skip

    return _Simulation(loop, finish, external)


def _pack(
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
    controller: tuple[Any, int] | None = None,
    integration: tuple[str, Any] | None = None,
) -> _Loop:
    """The compiled loop ``u_m = gain y + u0[k]`` from rest at ``q_start``, packed (:class:`_Loop`).

    ``observer_bandwidth_hz`` 0 runs without the friction observer; ``controller`` is an external
    controller for the loop (:func:`~flexjoint.simulation.kernel.pack`); ``integration`` the mode and
    compiled rigid body of :func:`_integration_mode` (default: the robot's default mode).
    """
    rb = robot.rigid_body
    n = robot.n
    N = u0.shape[0]
    # start at rest in the plant's equilibrium for q_start (eq. 39, 40 with the plant's K)
    theta0 = q_start + np.linalg.solve(robot.K, rb.gravity(q_start))
    x = np.concatenate([robot.transmission.T_inv @ theta0, np.zeros(n), q_start, np.zeros(n)])
    noise = sensors.torque_noise_samples(N, n, seed)
    fr = robot.friction
    limit = (
        robot.motors.torque_limit.copy()
        if torque_limits and robot.motors.torque_limit is not None
        else np.full(n, np.inf)
    )
    plant_friction = friction and not fr.is_zero()

    from . import kernel

    # the rigid body: held in the kernel for the whole run (constant M, a sin(q) gravity), compiled code
    # evaluated in the loop, or evaluated at the start of each period from Python and handed to it
    held = rb.constant_dynamics()
    M_inv, a = (np.linalg.inv(held[0]), held[1].copy()) if held is not None else (np.eye(n), np.zeros(n))
    mode, rigid = _integration_mode(rb, None, held is not None) if integration is None else integration
    data = kernel.pack(
        T=robot.T, K=robot.K, D=robot.D, M_inv=M_inv, gravity_amplitude=a, motor_inertia=robot.motors.inertia,
        coulomb=fr.coulomb, viscous=fr.viscous, load=fr.load, torque_limit=limit, gain=gain,
        joint_torque_model=np.hstack([robot.T.T, robot.T.T @ robot.D @ np.linalg.inv(robot.K)]),
        u0=u0, tau_ext=tau_ext, torque_noise=noise, dt=dt, substeps=int(substeps),
        stick_velocity=float(fr.stick_velocity), friction=plant_friction,
        encoder_resolution=float(sensors.encoder_resolution),
        derivative_filter_coefficient=sensors.filter_coefficient(dt),
        ideal_derivatives=sensors.derivative == "ideal", observer_bandwidth=2.0 * np.pi * observer_bandwidth_hz,
        rigid_body_per_period=mode == "per-period", controller=controller,
        rigid_body=None if rigid is None else (kernel.rigid_body_function(rigid.address), kernel_mode(mode)),
        inertia_scale=1.0 if rigid is None else rigid.inertia_scale,
        gravity_scale=1.0 if rigid is None else rigid.gravity_scale,
    )  # fmt: skip
    return _Loop(robot, x, data, dt, mode, plant_friction, tau_ext)


class _Loop:
    """One packed run of the compiled loop (:func:`_pack`): run it, in any thread, then read its signals.

    Runs of the compiled modes (``constant``, ``fast``, ``exact``) spend all their time in
    :func:`~flexjoint.simulation.kernel.run_loop`, which releases the GIL: a batch runs them in threads
    side by side (:func:`simulate_batch`). A ``per-period`` run calls Python every control period.
    """

    def __init__(self, robot: FlexibleJointRobot, x: FloatArray, data: Any, dt: float, mode: str,
                 plant_friction: bool, tau_ext: FloatArray) -> None:  # fmt: skip
        self.robot, self.x, self.data, self.dt, self.mode = robot, x, data, dt, mode
        self._plant_friction, self._tau_ext = plant_friction, tau_ext

    @property
    def periods(self) -> int:
        """Control periods of the run."""
        return int(self.data.IN.shape[1])

    def run(self, progress: Any = None) -> dict[str, FloatArray]:
        """Run every period (``progress(t_done, t_total)`` [s] once per simulated second of a run longer than
        one); return the plant's signals. Raises :class:`~flexjoint.errors.SimulationError` on divergence."""
        from . import kernel

        x, data, dt, N = self.x, self.data, self.dt, self.periods
        n = self.robot.n
        q, dq = x[2 * n : 3 * n], x[3 * n :]  # views: x is updated in place
        unused = (np.eye(n), np.zeros(n), np.zeros((n, n)))  # the rigid-body arguments of a held run
        per_period = self.mode == "per-period"
        period_terms = self.robot.rigid_body.period_terms
        # per period: the compiled entry point called directly (no dispatch, no wrapper: microseconds count here)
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
                    reached = loop(x, k, k + 1, *period_terms(q, dq), *data)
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
                f"the simulation diverged at t = {done * dt:.4g} s: {_state_name(self.robot, bad)} left the finite "
                f"range (|x| > 1e8); the closed loop is unstable or the controller rate too low for it",
                time=done * dt,
                state=_state_name(self.robot, bad),
            )
        return self.signals()

    def signals(self) -> dict[str, FloatArray]:
        """The plant's signals of the run (:func:`~flexjoint.simulation.kernel.records` and those derived)."""
        from . import kernel

        robot = self.robot
        rec = kernel.records(self.data)
        T = robot.T
        theta, dtheta = rec["theta_m"] @ T.T, rec["dtheta_m"] @ T.T
        signals = dict(rec)
        signals.update(
            {
                "theta": theta,
                "dtheta": dtheta,
                "tau": (theta - rec["q"]) @ robot.K.T,
                "tau_ext": self._tau_ext,
            }
        )
        if not self._plant_friction:
            signals["tau_fric_m"] = np.zeros((self.periods, robot.n))
        return signals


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
    check_simulation_options(rate_hz=rate_hz, substeps=substeps, seed=seed)
    n = robot.n
    u = np.ascontiguousarray(u_m, dtype=np.float64)
    if u.ndim != 2 or u.shape[1] != n or not np.all(np.isfinite(u)):
        raise ValidationError("u_m", f"finite motor torques of shape (N, {n})", f"shape {u.shape}")
    N = u.shape[0]
    ext = np.zeros((N, n)) if tau_ext is None else np.ascontiguousarray(tau_ext, dtype=np.float64)
    if ext.shape != (N, n):
        raise ValidationError("tau_ext", f"shape ({N}, {n})", f"shape {ext.shape}")
    dt = 1.0 / float(rate_hz)
    signals = _pack(
        robot, np.zeros((n, 4 * n)), u, ext, np.zeros(n), dt, substeps=substeps, sensors=sens,
        friction=friction, observer_bandwidth_hz=0.0, torque_limits=torque_limits, seed=seed,
    ).run()  # fmt: skip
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
