"""Synthetic experiments: what a robot's sensors record under an excitation current, open-loop or held.

:func:`simulate_experiment` runs the robot under a commanded current (from
:func:`~flexjoint.identification.excitation.multisine`) and returns what the test-bed or the
arm would log:

* **open loop** (no ``gains``): the current alone drives the motors, from rest in the gravity
  equilibrium at ``q = 0``. That is a test-bed experiment: a whole arm would fall under gravity.
* **closed loop** (``gains``): a state-feedback controller holds the robot at ``q_start``
  (default the model's ``home``) and the excitation rides on its command, ``u_m = u_ctrl +
  k_t i_exc``, saturated at the motors' limits, as a real arm is excited. The log holds the
  whole commanded current ``i = u_m / k_t`` and the controller's share ``i - i_exc``
  (:attr:`~flexjoint.identification.data.Measurements.controller_current`), so that the fit
  tells the excitation from the feedback. The controller sees the sensors of the model
  (quantised encoders, noisy torque sensors), and the log records what it saw.

Either way the recording has the torque-sensor offsets and signal delays of the measurement
chain (:mod:`flexjoint.model.measurement`: they describe the recording, the controller reads
the true sensors) and a link encoder of its own quantum. An experiment that drives a joint out
of its limits is refused (:class:`~flexjoint.errors.SimulationError`, naming the joint and the
time): a real arm would stop there.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._checks import FloatArray, as_vector
from ..errors import SimulationError, ValidationError
from ..model.measurement import MeasurementChain
from ..model.modal import free_frequencies_hz
from ..model.robot import FlexibleJointRobot
from ..model.sensors import Sensors
from .data import Measurements

__all__ = ["DELAY_FINE_STEPS", "LINK_ENCODER_RESOLUTION", "ExperimentRun", "closed_loop_peaks", "held_position",
           "hold_settings", "loop_advice", "loop_excitation", "run_experiment", "simulate_experiment"]

#: Link encoder quantum of the synthetic test-bed [rad].
LINK_ENCODER_RESOLUTION = 2.0 * np.pi / 2**20

#: Time steps per sample of the open-loop simulation behind a recording with delays: a late column is read
#: between them (linear interpolation: (2 pi f dt / 8)^2 / 8 relative, 3e-5 at 40 Hz and 2 kHz).
DELAY_FINE_STEPS = 8

#: Share of the periods at a torque limit above which a closed-loop experiment warns.
SATURATION_SHARE = 0.001


@dataclass(frozen=True)
class ExperimentRun:
    """What a simulated experiment recorded, with what the experimenter should know.

    Attributes
    ----------
    measurements : Measurements
        The log (``controller_current`` set for a closed-loop experiment).
    warnings : tuple of str
        The motors whose command reached its torque limit (the record is then what the
        drive did, still fit for identification, but the excitation was clipped).
    """

    measurements: Measurements
    warnings: tuple[str, ...] = ()


def simulate_experiment(
    robot: FlexibleJointRobot,
    t: FloatArray,
    current: FloatArray,
    *,
    gains: object | None = None,
    q_start: object | None = None,
    sensors: Sensors | None = None,
    link_encoder_resolution: float | None = None,
    substeps: int = 4,
    seed: int = 0,
    measurement: MeasurementChain | None = None,
    fine_steps: int = DELAY_FINE_STEPS,
) -> Measurements:
    """What the robot's sensors record under a commanded excitation current (module doc).

    Parameters
    ----------
    robot
        The plant (the "true" robot), with its motors' torque constants [N m/A] (1 when unknown).
    t
        Sample times [s], shape ``(N,)``, regularly spaced; the sample rate (their median step's
        inverse) is the controller's rate in a closed-loop experiment.
    current
        Commanded excitation currents [A], motor coordinates, shape ``(N, n)``.
    gains
        State-feedback gains (:class:`~flexjoint.design.gains.Gains`) of the controller that holds the
        robot while it is excited; ``None`` for an open-loop experiment.
    q_start
        Where the controller holds the robot [rad], shape ``(n,)``; default the model's operating point
        (``home``, else zeros). Only with ``gains``.
    sensors
        Encoder quantisation and torque-sensor noise of the recording; default the robot's own
        (``robot.sensors``).
    link_encoder_resolution
        Quantum of the link-side encoders [rad], one for all; ``0`` records ``q`` unquantised; default the
        sensors' (``sensors.link_encoder_resolution``, one per joint).
    substeps
        Runge-Kutta steps per sample (open loop with delays: shared out over the ``fine_steps`` finer steps).
    seed
        Seed of the torque-sensor noise.
    measurement
        Torque-sensor offsets [N m] and signal delays [s] of the recording
        (:class:`~flexjoint.model.measurement.MeasurementChain`); default the robot's own.
    fine_steps
        Simulation steps per sample of an open-loop recording with delays, a whole number from 1 to 64 (a
        late column read between them, linearly); 0: at the sample rate, each late column read band-limited
        (:class:`~flexjoint.identification.delays.Advance`), with a fourth of the memory of 4.

    Returns
    -------
    Measurements
        The recorded ``t``, ``current`` (the whole commanded current), ``theta_m``, ``tau`` and ``q``, and
        for a closed-loop experiment the controller's share of the current; source ``"<simulated experiment>"``.

    Raises
    ------
    ValidationError
        For a current of another shape, a ``q_start`` without ``gains``, or a bad setting (named).
    SimulationError
        When the run diverges, or drives a joint out of its limits (naming it and the time).
    """
    return _run(robot, t, current, gains=gains, q_start=q_start, sensors=sensors,
                link_encoder_resolution=link_encoder_resolution, substeps=substeps, seed=seed, measurement=measurement,
                fine_steps=fine_steps).measurements  # fmt: skip


def run_experiment(robot: FlexibleJointRobot, t: FloatArray, current: FloatArray, **options: Any) -> ExperimentRun:
    """:func:`simulate_experiment` with the experiment's warnings (:class:`ExperimentRun`).

    Parameters
    ----------
    robot, t, current
        As for :func:`simulate_experiment`.
    **options
        Its keyword options (``gains``, ``q_start``, ``sensors``, ``link_encoder_resolution``, ``substeps``,
        ``seed``, ``measurement``, ``fine_steps``).
    """
    return _run(robot, t, current, **options)


def _run(
    robot: FlexibleJointRobot,
    t: FloatArray,
    current: FloatArray,
    *,
    gains: object | None = None,
    q_start: object | None = None,
    sensors: Sensors | None = None,
    link_encoder_resolution: float | None = None,
    substeps: int = 4,
    seed: int = 0,
    measurement: MeasurementChain | None = None,
    fine_steps: int = DELAY_FINE_STEPS,
) -> ExperimentRun:
    """The experiment of :func:`simulate_experiment`, with its warnings."""
    n = robot.n
    t = np.asarray(t, dtype=float)
    current = np.asarray(current, dtype=float)
    if t.ndim != 1 or current.shape != (t.shape[0], n):
        raise ValidationError("current", f"shape ({t.shape[0]}, {n})", str(current.shape))
    chain = robot.measurement if measurement is None else measurement
    if not isinstance(chain, MeasurementChain):
        raise ValidationError("measurement", "a flexjoint.model.MeasurementChain", type(chain).__name__)
    chain = MeasurementChain.create(n, chain.offsets, chain.delays_s)
    sens = (robot.sensors if sensors is None else sensors).check()
    kt = robot.motors.torque_constant if robot.motors.torque_constant is not None else np.ones(n)
    rate = 1.0 / float(np.median(np.diff(t)))
    warnings: list[str] = []
    if gains is None:
        if q_start is not None:
            raise ValidationError("q_start", "no start position without gains (an open-loop experiment starts at "
                                  "q = 0)", repr(q_start))  # fmt: skip
        theta_m, tau, q, controller = _open_loop(robot, current * kt[None, :], rate, sens, substeps, seed, chain,
                                                 fine_steps)  # fmt: skip
        total = current.copy()
    else:
        theta_m, tau, q, u_m = _closed_loop(robot, gains, current * kt[None, :], rate, q_start, sens, substeps,
                                            seed, chain, warnings)  # fmt: skip
        total = u_m / kt[None, :]
        controller = total - current
    _check_limits(robot, t, q)
    tau = tau + chain.offset_vector(n)[None, :]
    res = sens.link_encoder_resolutions(n) if link_encoder_resolution is None else np.full(n, link_encoder_resolution)
    q = np.where(res > 0, np.round(q / np.where(res > 0, res, 1.0)) * res, q)
    m = Measurements(t.copy(), total, theta_m, tau, q, "<simulated experiment>", controller_current=controller)
    return ExperimentRun(m, tuple(warnings))


def _open_loop(robot: FlexibleJointRobot, u_m: FloatArray, rate: float, sens: Sensors, substeps: int,
               seed: int, chain: MeasurementChain, fine_steps: int) -> tuple[FloatArray, FloatArray, FloatArray, None]:
    """The open-loop recording: ``theta_m``, ``tau`` (no offsets yet), ``q`` (unquantised), no controller."""
    from ..simulation.simulate import simulate_open_loop

    n = robot.n
    delays = chain.delay_vector(n)
    if not np.any(delays):
        res = simulate_open_loop(robot, u_m, rate_hz=rate, sensors=sens, substeps=substeps, seed=seed)
        return res.theta_m_measured, res.tau_measured, res.q, None
    if isinstance(fine_steps, bool) or not isinstance(fine_steps, int) or not 0 <= fine_steps <= 64:
        raise ValidationError("fine_steps", "a whole number of steps per sample from 0 to 64", repr(fine_steps))
    if fine_steps == 0:  # at the sample rate, each late column read band-limited (as the closed loop's are)
        from .delays import Advance

        res = simulate_open_loop(robot, u_m, rate_hz=rate, sensors=Sensors.ideal(), substeps=substeps, seed=seed)
        pad = int(np.ceil(float(np.max(np.abs(delays))) * rate)) + 8

        def read(x: FloatArray, d: FloatArray) -> FloatArray:  # x(t - d), the rest before t = 0
            return Advance(x, pad)(-d * rate) if np.any(d) else x

        theta_m = sens.quantise(read(res.theta_m, delays[:n]))
        tau = read(res.tau, delays[n : 2 * n]) + sens.torque_noise_samples(u_m.shape[0], n, seed)
        return theta_m, tau, read(res.q, delays[2 * n :]), None
    f = fine_steps
    fine = simulate_open_loop(robot, np.repeat(u_m, f, axis=0), rate_hz=f * rate, sensors=Sensors.ideal(),
                              substeps=max(1, -(-substeps // f)), seed=seed)  # fmt: skip
    t_rel = np.arange(u_m.shape[0]) / rate

    def late(x: FloatArray, d: FloatArray) -> FloatArray:
        return np.column_stack([np.interp(t_rel - d[k], fine.t, x[:, k]) for k in range(n)])

    theta_m = sens.quantise(late(fine.theta_m, delays[:n]))  # the sensors of the kernel, on the late signals
    tau = late(fine.tau, delays[n : 2 * n]) + sens.torque_noise_samples(u_m.shape[0], n, seed)
    return theta_m, tau, late(fine.q, delays[2 * n :]), None


def _closed_loop(robot: FlexibleJointRobot, gains: object, u_exc: FloatArray, rate: float, q_start: object | None,
                 sens: Sensors, substeps: int, seed: int, chain: MeasurementChain,
                 warnings: list[str]) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:  # fmt: skip
    """The closed-loop recording: ``theta_m``, ``tau`` (no offsets yet), ``q`` (unquantised) and the command
    ``u_m`` [N m] after saturation; a warning appended per motor that reached its torque limit."""
    from ..design.gains import Gains
    from ..simulation.prepare import prepare
    from ..simulation.scenario import hold
    from ..simulation.settings import SimulationSettings

    if not isinstance(gains, Gains):
        raise ValidationError("gains", "state-feedback gains (flexjoint.design.Gains)", type(gains).__name__)
    n = robot.n
    N = u_exc.shape[0]
    start = robot.operating_point if q_start is None else as_vector(q_start, "q_start", n)
    settings = SimulationSettings(rate_hz=rate, substeps=substeps, sensors=sens, seed=seed)
    scenario = hold(robot, t_start=0.0, duration=(N - 1) / rate, q_start=start)
    res = prepare(robot, gains, scenario, settings, motor_torque=u_exc).run()
    u_m = res.u_m
    lim = robot.motors.torque_limit
    if lim is not None:
        at = np.abs(u_m) >= lim[None, :] * (1.0 - 1e-12)
        for k in np.flatnonzero(at.mean(axis=0) > SATURATION_SHARE):
            first = float(res.t[np.flatnonzero(at[:, k])[0]])
            warnings.append(f"motor {k + 1}: the command reached its torque limit of {lim[k]:g} N m in "
                            f"{100 * at[:, k].mean():.2g} % of the periods (first at t = {first:.4g} s): the "
                            "excitation was clipped there; lower its amplitude on this motor")  # fmt: skip
    delays = chain.delay_vector(n)
    if not np.any(delays):
        return res.theta_m_measured, res.tau_measured, res.q, u_m
    from .delays import Advance

    pad = int(np.ceil(float(np.max(np.abs(delays))) * rate)) + 8

    def late(x: FloatArray, d: FloatArray) -> FloatArray:  # band-limited: x(t - d), the rest before t = 0
        return Advance(x, pad)(-d * rate)

    noise = res.tau_measured - res.tau  # what the controller's torque sensors read besides the torque
    theta_m = sens.quantise(late(res.theta_m, delays[:n]))
    return theta_m, late(res.tau, delays[n : 2 * n]) + noise, late(res.q, delays[2 * n :]), u_m


def _check_limits(robot: FlexibleJointRobot, t: FloatArray, q: FloatArray) -> None:
    """Refuse a record in which a joint left its position limits (naming the first, with the time)."""
    lo, hi = robot.rigid_body.joint_limits()
    out = (q < lo[None, :]) | (q > hi[None, :])
    if not out.any():
        return
    k, j = (int(v) for v in np.argwhere(out)[0])
    raise SimulationError(
        f"the experiment drove joint {robot.joints[j]} out of its limits [{lo[j]:.4g}, {hi[j]:.4g}] rad "
        f"(q = {q[k, j]:.4g} rad at t = {t[k]:.4g} s): lower the excitation, or hold the robot with a controller "
        "(gains) away from its limits",
        time=float(t[k]), state=f"q[{robot.joints[j]}]",
    )  # fmt: skip


#: Share of each joint group's free resonances the holding controller's bandwidth is at most (:func:`hold_settings`).
HOLD_SHARE = 1.0 / 3.0

#: Damping ratios [-] a held mode may take where its own fails (:func:`hold_settings`): a damping the budget
#: fitter lowered to quieten a fast mode amplifies the torque sensors' noise once the mode is softened (the
#: Panda's wrist at 56 Hz: 33 % of its limit at 0.31, 4 % at 0.7).
HOLD_DAMPING_RATIOS = (0.5, 0.7, 0.85, 1.0)


def hold_settings(robot: FlexibleJointRobot, default: Any, rate_hz: float = 3000.0,
                  q_start: object | None = None) -> dict[str, Any]:
    """The bandwidth rule of the controller that holds an arm in a closed-loop experiment: the options
    ``bandwidth_hz``, ``damping_ratio``, ``lambda_J`` and ``q`` of :func:`~flexjoint.workflow.design`.

    Why: within its bandwidth a controller cancels the excitation that rides on its command, so a stiff design
    leaves the motors too still to slip (no friction to fit). A soft one lets them move, but one well below a
    mode's free resonance amplifies the excitation into the command near its own bandwidth: that peak caps the
    excitation the motor can be given, and the model's error moves it. On a UR5's wrist (free resonance 80 Hz)
    held at the default 16 Hz, a hidden truth 30 % off the nominal model drove the command to the torque limit
    with the excitation scaled on the nominal one, and left ``k_t`` 30 % uncertain; held at 22-27 Hz, 0.5 %. So
    the modes are those of the pose the experiment holds (``q_start``: a link's inertia moves with the pose),
    and each group's modes of ``default`` (a bandwidth design, as the default rule's) are moved towards
    :data:`HOLD_SHARE` of their free resonances there (softened or stiffened), along the geometric path from
    their own bandwidths, in steps of an eighth, as far as the loop sampled at ``rate_hz`` at that pose stays
    stable (spectral radius below 0.999) and the group's motors' predicted command noise at rest within the
    budget, or the default's own where more (:func:`~flexjoint.design.command_noise.command_noise`):
    medical-7dof's wrist pair at a third of its resonances commanded 7 % of its limit as noise, clipped the
    excitation, and its validation failed. Then all groups together, scaled back until the whole loop passes;
    ``default``'s own settings where it was made otherwise or nothing passes.

    Parameters
    ----------
    robot
        The nominal model.
    default
        The gains of its default design (:class:`~flexjoint.design.gains.Gains`, ``fj.design(robot).gains``).
    rate_hz
        The controller's rate [Hz].
    q_start
        Where the experiment holds the robot [rad], shape ``(n,)``; default its operating point (``home``, else
        zeros). Medical-7dof's base link is 0.012 kg m^2 upright (free resonance 115 Hz), far heavier bent
        (18 Hz).

    Raises
    ------
    ValidationError
        For a ``q_start`` of the wrong shape or with non-finite entries.
    """
    from .._checks import as_vector
    from ..design.budget import DEFAULT_COMMAND_BUDGET
    from ..design.command_noise import command_noise
    from ..design.state_feedback import design_mimo

    record = getattr(default, "design", {}) or {}
    own, zeta = record.get("bandwidth_hz"), record.get("damping_ratio")
    keep = {"bandwidth_hz": own, "damping_ratio": zeta, "lambda_J": default.lambda_J}
    if not isinstance(own, list) or any(not isinstance(v, (int, float)) for v in own):
        return keep
    q = robot.operating_point if q_start is None else as_vector(q_start, "q_start", robot.n)
    # the design's modes run as its modal inertias M_Q, ascending: from the group's fastest mode to its slowest
    everyone = np.ones(robot.n, dtype=bool)
    coupled = bool(record.get("coupled"))
    if coupled:  # one problem of all joints with the full M(q): every mode drives every motor
        free = np.sort(free_frequencies_hz(robot.K, robot.J, robot.mass_matrix(q)))[::-1]
        group, motor_sets = np.arange(robot.n), [everyone] * robot.n
    else:
        modes = robot.modal_analysis(q)
        free = np.array([f for gm in modes for f in np.sort(gm.free_hz)[::-1]])
        group = np.repeat(np.arange(len(modes)), [len(gm.free_hz) for gm in modes])
        motor_sets = [np.isin(np.arange(robot.n), robot.groups[gm.group].indices) for gm in modes]
    start, target = np.asarray(own, dtype=float), HOLD_SHARE * free
    # the command noise each motor may have: the budget, or the default design's own at the pose where more
    allowed = command_noise(robot, default, rate_hz=rate_hz, q_d=q).fraction_of_limit()
    if allowed is not None:
        allowed = np.maximum(allowed, DEFAULT_COMMAND_BUDGET)

    def excess(share: FloatArray, z: FloatArray, motors: np.ndarray) -> float:
        """The largest ratio of a motor's command noise to what it may have (inf where the loop is unstable)."""
        bw = start ** (1.0 - share) * target**share
        gains = design_mimo(robot, bandwidth_hz=list(bw), damping_ratio=list(z), lambda_J=default.lambda_J, q=q,
                            coupled=coupled)  # fmt: skip
        noise = command_noise(robot, gains, rate_hz=rate_hz, q_d=q)
        got = noise.fraction_of_limit()
        if not noise.spectral_radius < 0.999:
            return np.inf
        return 0.0 if allowed is None or got is None else float(np.max(got[motors] / allowed[motors]))

    steps = (1.0, 0.875, 0.75, 0.625, 0.5, 0.375, 0.25, 0.125, 0.0)
    # group by group, as far along its path as the loop and its motors' noise allow with the others at their
    # targets (the default's bandwidths at the pose can be unstable there), at its own damping or, where that
    # fails, the one of HOLD_DAMPING_RATIOS of least noise; then all of them scaled back until the whole loop is
    # stable and every motor within its noise
    reach, z = np.ones(start.size), np.broadcast_to(np.asarray(zeta, dtype=float), start.shape).copy()
    for g, motors in enumerate(motor_sets):  # a group's motors drive its joints alone
        mine = group == g
        for a in steps:
            share = np.where(mine, a, reach)
            if excess(share, z, motors) <= 1.0:
                reach[mine] = a
                break
            tried = [(excess(share, np.where(mine, c, z), motors), c) for c in HOLD_DAMPING_RATIOS]
            least, best = min(tried)
            if least <= 1.0:
                reach[mine], z[mine] = a, best
                break
        else:
            reach[mine] = 0.0
    for scale in steps[:-1]:
        if excess(scale * reach, z, everyone) <= 1.0:
            bw = [float(v) for v in start ** (1.0 - scale * reach) * target ** (scale * reach)]
            return {"bandwidth_hz": bw, "damping_ratio": [float(v) for v in z], "lambda_J": default.lambda_J,
                    "q": [float(v) for v in q], **({"coupled": True} if coupled else {})}  # fmt: skip
    return keep


#: Share of each motor's torque limit the whole command of a closed-loop experiment is designed to peak at.
COMMAND_SHARE = 0.5


def closed_loop_peaks(robot: FlexibleJointRobot, gains: object, t: FloatArray, shape: FloatArray, *,
                      q_start: object | None = None, share: float = COMMAND_SHARE, rounds: int = 2,
                      seed: int = 0) -> FloatArray:  # fmt: skip
    """Per-motor peak currents [A], shape ``(n,)``, for an excitation of the given ``shape`` (shape ``(N, n)``, any
    scale per motor) riding on the controller of ``gains``: scaled so that each motor's whole command (the
    controller's share with the excitation) peaks at ``share`` of its torque limit in a closed-loop experiment on
    ``robot`` (the nominal model), each peak at most the motor's limit.

    The controller cancels the excitation within its bandwidth, so the peak a motor can be given depends on the
    loop: it is found by ``rounds`` simulated experiments (:func:`run_experiment`), each scaling every motor by
    the ratio of its target to its simulated peak (the loop is nearly linear: two rounds settle it to a few %).

    Parameters
    ----------
    robot, gains
        The nominal model and the controller that holds it.
    t, shape
        Sample times [s], shape ``(N,)``, and the excitation's waveform per motor (e.g. :func:`~.excitation.multisine`).
    q_start
        Where the controller holds the robot [rad]; default its ``home``.
    share
        The whole command's target peak as a share of each motor's torque limit, in ``(0, 1)`` [-].
    rounds
        Simulated experiments, at least 1.
    seed
        Seed of the sensor noise of the simulated experiments.

    Raises
    ------
    ValidationError
        For a ``share`` outside ``(0, 1)``, a model without torque limits, or a bad shape.
    SimulationError
        When a simulated experiment diverges or leaves the joint limits.
    """
    n = robot.n
    lim = robot.motors.torque_limit
    if lim is None:
        raise ValidationError("robot", "a model with motor torque limits (the excitation is scaled to them)", "none")
    if not (isinstance(share, (int, float)) and 0.0 < share < 1.0):
        raise ValidationError("share", "a share of the torque limits in (0, 1)", repr(share))
    kt = robot.motors.torque_constant if robot.motors.torque_constant is not None else np.ones(n)
    top = lim / kt  # [A] at the torque limit
    unit = np.asarray(shape, dtype=float) / np.maximum(np.max(np.abs(shape), axis=0), 1e-300)[None, :]
    peak = 0.4 * share * top  # a first guess well inside the limits
    for _ in range(max(1, int(rounds))):
        run = run_experiment(robot, t, unit * peak[None, :], gains=gains, q_start=q_start, seed=seed)
        got = np.max(np.abs(run.measurements.current), axis=0)  # the whole command [A]
        peak = np.minimum(peak * share * top / np.maximum(got, 1e-12 * top), top)
    return np.asarray(peak, dtype=float)


def loop_excitation(robot: FlexibleJointRobot, gains: object, t: FloatArray, shape: FloatArray, *,
                    q_start: object | None = None, seed: int = 0) -> FloatArray:  # fmt: skip
    """The excitation current [A], shape ``(N, n)``: ``shape`` with each motor's column scaled to the peak
    :func:`closed_loop_peaks` gives it in the loop of ``gains`` (what ``flexjoint excite --gains`` writes).

    Parameters
    ----------
    robot, gains, t, shape, q_start, seed
        As for :func:`closed_loop_peaks`.
    """
    peaks = closed_loop_peaks(robot, gains, t, shape, q_start=q_start, seed=seed)
    return np.asarray(shape / np.max(np.abs(shape), axis=0)[None, :] * peaks[None, :], dtype=float)


def loop_advice(advice: Any, robot: FlexibleJointRobot, data: Measurements, gains_file: str | None) -> Any:
    """The next experiment's advice (:class:`~flexjoint.identification.advice.ExperimentAdvice` or ``None``) for
    ``data``: for a closed-loop record held by the controller of ``gains_file`` (the gains JSON as the user named
    it), the same advice in that loop, where the record held the robot (:func:`held_position`,
    :meth:`~flexjoint.identification.advice.ExperimentAdvice.in_loop`); otherwise ``advice`` as it is.

    Parameters
    ----------
    advice
        ``Identification.advice``.
    robot, data
        The model and the record identified.
    gains_file
        The gains JSON of the controller that held the robot, or ``None``.
    """
    if advice is None or not data.closed_loop or gains_file is None:
        return advice
    return advice.in_loop(gains_file, held_position(robot, data))


def held_position(robot: FlexibleJointRobot, data: Measurements) -> list[float] | None:
    """Where a closed-loop record held the robot [rad]: its first link position (rounded to 0.1 mrad), or ``None``
    where that is the model's operating point within a milliradian (an experiment at ``home``).

    Parameters
    ----------
    robot
        The model of the record.
    data
        The record.
    """
    q0 = np.asarray(data.q[0], dtype=float)
    return None if np.max(np.abs(q0 - robot.operating_point)) < 1e-3 else [float(v) for v in np.round(q0, 4)]
