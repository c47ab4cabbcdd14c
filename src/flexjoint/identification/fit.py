"""Identification of the joint parameters from test-bed data (Sec. V of [LeTien2007]).

Three linear least-squares problems (:mod:`flexjoint.identification.linear`), each with
ordinary standard errors ``sqrt(diag(sigma^2 (X^T X)^-1))`` (``sigma^2`` the residual
variance, scaled for correlated residuals: :mod:`flexjoint.identification._regression`);
the regressors are the signals after one zero-phase low-pass and their central-difference
derivatives (the same linear filter for every signal, so that no signal lags another and
every linear relation of the model survives the filtering):

1. **Elasticity** per group, eq. 6 (:mod:`flexjoint.identification.elasticity`):
   ``tau_i = K_i Delta_i + o_i`` with ``Delta = T theta_m - q``; ``K_i`` full and
   symmetric. Needs the joints of a group deflected independently (both motors excited).
2. **Link side** (constant-inertia test-bed), eq. 5 (:mod:`flexjoint.identification.link_side`):
   ``tau = M qdd + a sin(q) - D dDelta``; ``M`` symmetric, ``a`` per joint, ``D``
   symmetric per group. ``D`` shows only through ``dDelta``, which is small: it needs
   excitation near the resonances and long records.
3. **Motor side** per motor ``k``, eq. 4 with eq. 14 while slipping
   (:mod:`flexjoint.identification.motor_side`), integrated over short windows in which the
   motor slips in one direction (momentum form):
   ``J_m (v_b - v_a) = k_t int i - int y - (f_c s + mu s |tau_m|) (t_b - t_a) - f_v (theta_b - theta_a)``
   with ``y = (T^T (tau - o + D dDelta))_k`` (its damping part integrates exactly to
   ``T^T D (Delta_b - Delta_a)``, whose entries are fitted alongside) and ``s`` the sign of the
   velocity. It needs no acceleration and no filter (friction switches with the velocity's sign,
   which no filter commutes with), and windows touching the stick band are left out. The
   torque sensor gives the scale, so the torque constant ``k_t`` is identifiable. In a
   closed-loop record it is fitted by instrumental variables (the feedback carries the noise).

The measurement model (:mod:`flexjoint.model.measurement`): each torque sensor has
a constant offset ``o_j``, a regressor of problem 1 (it then holds ``K`` times any
misalignment of the encoders' zeros too: the two cannot be told apart); each
measured column is ``d_s`` late against the commanded current. The delays enter
nonlinearly: they are searched by variable projection (:mod:`flexjoint.identification.delays`:
for each trial, every column is read ``d_s`` later by band-limited interpolation and the
three linear problems are solved), within a bound. Problems 1 and 2 see only the delays of
the columns against each other; problem 3, which holds the current, fixes them against
the current.

After the fit, the residual of problem 1 on the samples, ``tau - o - K Delta``, is
checked for whiteness (:mod:`flexjoint.identification.residuals`); a coloured
residual or a delay at its bound is a fault the model does not cover, and the
result says so and is not trustworthy. The parameters are named and judged in
:mod:`flexjoint.identification.table`; the result is an :class:`Identification`
(:mod:`flexjoint.identification.result`).

Assumptions: the model's joints, groups and couplings ``T`` are known; ``M`` is
constant (the test-bed); measurement noise is white and small against the
excitation; the current is the commanded one, and the time reference.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .._checks import FloatArray
from ..errors import DataError, ValidationError
from ..model.friction import Friction
from ..model.measurement import MAX_DELAY_S, MeasurementChain, delay_columns
from ..model.rigid import RigidBody
from ..model.robot import FlexibleJointRobot, JointGroup, Motors
from ._regression import nearest_pd
from ._signals import edge_samples
from .advice import POOR_EXCITATION, advise
from .data import Measurements
from .delays import (
    DELAY_FLOOR,
    DELAY_RESOLUTION,
    MAX_DELAY_SAMPLES,
    Advance,
    bound_warning,
    check_max_delay,
    columns_at_bound,
    search_delays,
)
from .linear import LinearFit, Stages
from .motor_side import SHIFT_MARGIN
from .residuals import colour_ratio, excitation_band
from .result import Identification, Parameter, uncertainty_from_identification
from .table import MORE_EXCITATION, OFFSET_RESOLUTION, ParameterTable

__all__ = [
    "COLOUR_LIMIT",
    "DELAY_FLOOR",
    "DELAY_RESOLUTION",
    "MAX_DELAY_SAMPLES",
    "OFFSET_RESOLUTION",
    "POOR_EXCITATION",
    "Identification",
    "Parameter",
    "check_max_delay",
    "identify",
    "uncertainty_from_identification",
]

#: In-band over out-of-band power of a residual above which it is not white (:func:`colour_ratio`).
COLOUR_LIMIT = 3.0


def identify(
    data: Measurements,
    robot: FlexibleJointRobot,
    *,
    cutoff_hz: float = 50.0,
    min_speed: float = 0.01,
    motor_window_s: float = 0.01,
    offsets: bool = True,
    delays: bool = True,
    max_delay_samples: float = MAX_DELAY_SAMPLES,
    rigid_body: bool = False,
) -> Identification:
    """Identify ``K``, ``D``, motor inertia, torque constant, friction, ``M`` and gravity, with the
    torque-sensor offsets and the signal delays of the measurement model.

    A record of segments (:attr:`~flexjoint.identification.data.Measurements.filled`) is fitted with its gaps
    left out; a stuck or clipped torque sensor's span is reported and left out the same way
    (:mod:`flexjoint.identification.faults`); each parameter the data determine is compared with the model's
    value, and one a unit factor off makes the result untrustworthy with a warning naming the likely unit and
    signals (:mod:`flexjoint.identification.plausibility`). A record longer than :data:`MAX_SEARCH_SAMPLES`
    has its delays searched on its middle.

    Parameters
    ----------
    data
        Checked measurements (:func:`~flexjoint.identification.data.load_measurements`).
    robot
        The known structure (joints, groups, couplings); its numbers are starting
        knowledge only and are replaced by the identified ones.
    cutoff_hz
        Cut-off of the zero-phase low-pass (4th-order Butterworth, forward and back)
        applied to every signal before differentiation [Hz]: above the excitation band,
        below the noise.
    min_speed
        Motor samples slower than this [rad/s] are left out of the motor-side fit: ten times the usual stick
        band (1e-3 rad/s), clear of static friction. (0.05 left a UR5's shoulder, held by a soft controller, too
        few windows of varied speed: its viscous friction 12 % off, within 0.1 % at 0.01.)
    motor_window_s
        Length of the integration windows of the motor-side fit [s].
    offsets
        Estimate a constant offset per torque sensor (:mod:`flexjoint.model.measurement`).
    delays
        Estimate a delay per measured column against the commanded current.
    max_delay_samples
        Bound of the delays [samples], either sign; a delay found at the bound is
        reported as a fault the measurement model does not cover.
    rigid_body
        For a model with its URDF: also estimate the rigid-body correction the data can see, a payload's mass
        [kg] and first moments [kg m] on the last link (``payload.*`` parameters, with their standard errors and
        a warning for each the data do not determine). It is reported, not written into the URDF.

    Raises
    ------
    ValidationError
        For a cut-off at or above 0.45 times the sample rate, a bound of the delays outside
        (0, 1000], too few samples for the filter, a motor with too few windows of slip, or
        motor data that give a non-positive inertia or torque constant.
    """
    from .faults import leave_out

    n = robot.n
    rate = data.rate_hz
    pad = _check_record(data, cutoff_hz, delays, max_delay_samples)
    moving = 4.0 * float(np.max(robot.sensors.encoder_resolutions(n)))  # a few motor-encoder counts [rad]
    data, faults = leave_out(data, robot.T, moving)  # a stuck or clipped torque sensor: its span left out, as a gap
    if rigid_body and robot.rigid_body.constant_dynamics() is not None:
        raise ValidationError("rigid_body", "a model with its URDF (a constant-inertia test-bed fits its M and "
                              "gravity anyway)", "a constant-inertia model")  # fmt: skip
    problem = LinearFit(data, robot, cutoff_hz, min_speed, motor_window_s, pad, offsets, rigid_body)
    columns = delay_columns(n)
    if delays:
        def on_part(seg: Measurements) -> LinearFit:
            return LinearFit(seg, robot, cutoff_hz, min_speed, motor_window_s, pad, offsets, rigid_body)

        s, s_se, signals = _searched(data, problem, on_part, pad, float(max_delay_samples))
    else:
        s, s_se = np.zeros(3 * n), np.zeros(3 * n)
        signals = (data.theta_m, data.tau, data.q)
    st = problem.solve(*signals, errors=True)

    table = ParameterTable()
    table.warnings += faults
    table.add_joint_parameters(st, robot)
    for k, why in enumerate(problem.motor_side.missing):
        if why is not None:  # a motor that did not slip keeps the model's values: say so, with the reason
            table.warnings.append(f"motor {k + 1}: its torque constant, inertia and friction are the model's, not "
                                  f"identified ({why}): excite it more")  # fmt: skip
    offset_map = table.add_offsets(st, robot, data.tau) if offsets else {}
    delay_map = table.add_delays(s, s_se, columns, rate) if delays else {}
    at_bound = columns_at_bound(s, columns, max_delay_samples) if delays else []
    warnings = table.warnings
    warnings += [bound_warning(col, max_delay_samples, rate) for col in at_bound]

    band = excitation_band(data.excitation, rate)  # the excitation's band, not the feedback's
    assert st.raw_elastic is not None
    colour = _residual_colour(st.raw_elastic, rate, band, at_bound, warnings)
    trustworthy = not at_bound and all(r is None or r <= COLOUR_LIMIT for r in colour.values())
    units = _unit_warnings(table.parameters, robot, data)
    warnings += units
    if not trustworthy or units:  # a model that does not fit inflates the errors too: more excitation would not help
        cause = ("a check failed: a unit mistake" if units else "the residual checks failed: the model's mismatch")
        warnings[:] = [w.replace(MORE_EXCITATION, f"{cause}, not the excitation, is the likely cause")
                       for w in warnings]  # fmt: skip
    trustworthy = trustworthy and not units
    poor = {p.name for p in table.parameters if not p.excited}
    identified = _identified_robot(robot, data, st, offset_map, delay_map, warnings, poor)
    params = table.parameters
    out = Identification(params, identified, warnings, problem.edge, offset_map, delay_map, trustworthy, colour,
                         band, elastic_residual=st.raw_elastic, rate_hz=rate, record=data)  # fmt: skip
    out.advice = advise(params, band, identified, data, robot) if trustworthy else None
    return out


def _searched(data: Measurements, problem: LinearFit, on_part: Callable[[Measurements], LinearFit], pad: int,
              bound: float) -> tuple[FloatArray, FloatArray, tuple[FloatArray, FloatArray, FloatArray]]:  # fmt: skip
    """The delays [samples], their standard errors and the columns with the delays taken out: searched on the
    record (``problem``'s), or on the middle of a long one (:func:`search_part`, a fit of its own by ``on_part``)."""
    part = search_part(data)
    if part is None:
        search_problem = problem
        found = [Advance(x, pad) for x in (data.theta_m, data.tau, data.q)]
    else:  # a long record: the delays from its middle, the rest of the fit from all of it
        seg = data.part(*part)
        search_problem = on_part(seg)
        found = [Advance(x, pad) for x in (seg.theta_m, seg.tau, seg.q)]
    s, s_se = search_delays(search_problem, found, bound)
    del found, search_problem  # their spectra and filtered signals: a tenth of a GB per minute at 3 kHz
    problem.forget()
    n = data.n  # one column block at a time: one FFT's memory (corrected() holds the three)
    th_c, tau_c, q_c = (Advance(x, pad)(s[i * n : (i + 1) * n]) for i, x in
                        enumerate((data.theta_m, data.tau, data.q)))  # fmt: skip
    return s, s_se, (th_c, tau_c, q_c)


#: Most samples the delay search reads (:func:`search_part`): some 130 s at 3 kHz, whose delays' standard errors
#: from the noise are already below :data:`DELAY_FLOOR`, the search's own resolution.
MAX_SEARCH_SAMPLES = 400_000


def search_part(data: Measurements) -> tuple[int, int] | None:
    """The samples ``[start, stop)`` the delays are searched on: None for the whole record, the middle
    :data:`MAX_SEARCH_SAMPLES` of a longer one (the search's signals take some 600 bytes a sample: 1.1 GB for a
    600 s record at 3 kHz; the final fit reads every sample with the delays found).

    Parameters
    ----------
    data
        The measurements.
    """
    N = data.t.shape[0]
    if N <= MAX_SEARCH_SAMPLES:
        return None
    a = (N - MAX_SEARCH_SAMPLES) // 2
    return a, a + MAX_SEARCH_SAMPLES


def _unit_warnings(params: list[Parameter], robot: FlexibleJointRobot, data: Measurements) -> list[str]:
    """The likely unit mistakes: each parameter the data determine (excited, and not consistent with zero: a
    small off-diagonal entry may be any fraction of the model's) against the model's value (:mod:`.plausibility`),
    the signals named with the column and unit they were read from."""
    from .plausibility import nominal_parameters, signals_of, unit_warnings

    nominal = nominal_parameters(robot)
    values = [(p.name, p.value, nominal[p.name]) for p in params
              if p.name in nominal and p.excited and abs(p.value) > 3.0 * p.std_error]  # fmt: skip

    return unit_warnings(values, lambda kind, name: signals_of(robot, kind, name), data.stated)


def _check_record(data: Measurements, cutoff_hz: float, delays: bool, max_delay_samples: float) -> int:
    """Check the arguments of :func:`identify` against the record; the samples a column may be shifted by."""
    rate = data.rate_hz
    if not (0.0 < cutoff_hz < 0.45 * rate):
        raise ValidationError(
            "cutoff_hz", f"a cut-off between 0 and {0.45 * rate:.0f} Hz (0.45 x the sample rate)", repr(cutoff_hz)
        )
    check_max_delay(max_delay_samples)
    pad = int(np.ceil(max_delay_samples)) + SHIFT_MARGIN if delays else 0
    edge = edge_samples(rate, cutoff_hz, pad)
    if data.t.shape[0] <= 4 * edge:
        raise ValidationError(
            "data", f"more than {4 * edge} samples for the {cutoff_hz:g} Hz filter", str(data.t.shape[0])
        )
    return pad


def _residual_colour(residual: FloatArray, rate_hz: float, band: tuple[float, float], at_bound: list[str],
                     warnings: list[str]) -> dict[str, float | None]:  # fmt: skip
    """The whiteness check: is what ``tau - o - K Delta`` (``residual`` [N m], shape ``(N, n)``) leaves on
    the samples white, like sensor noise? Per ``tau_j``, :func:`colour_ratio` in the excitation ``band`` [Hz];
    a warning appended for each above :data:`COLOUR_LIMIT` (but for a column whose delay is at its bound)."""
    colour: dict[str, float | None] = {}
    for j in range(residual.shape[1]):
        col = f"tau_{j + 1}"
        ratio = colour_ratio(residual[:, j], rate_hz, band)
        colour[col] = ratio
        if ratio is not None and ratio > COLOUR_LIMIT and col not in at_bound:
            warnings.append(
                f"{col}: the residual of the elasticity fit (tau - offset - K Delta) has {ratio:.3g} times the "
                f"noise floor's power in the excitation band {band[0]:.3g}-{band[1]:.3g} Hz (white: 1, limit "
                f"{COLOUR_LIMIT:g}): the model misses something in this sensor or its group (a delay beyond the "
                "bound, a nonlinear or hysteretic stiffness, backlash, a sensor fault); the standard errors count "
                "only noise and are not trustworthy"
            )
    return colour


def _identified_robot(robot: FlexibleJointRobot, data: Measurements, st: Stages, offsets: dict[str, float],
                      delays: dict[str, float], warnings: list[str],
                      poor: frozenset[str] | set[str] = frozenset()) -> FlexibleJointRobot:  # fmt: skip
    """The identified robot: physically admissible values (projected, with a warning, where not); a group whose
    damping the data leave poorly determined (an entry in ``poor``) keeps the model's ``D``, with a warning: a
    damping several times off (a closed-loop record left a wrist's 7 times the truth) would mislead the design."""
    n = robot.n
    groups = []
    for g, Kg, Dg in zip(robot.groups, st.K, st.D, strict=True):
        names = [f"D[{g.joints[a]},{g.joints[b]}]" for a in range(g.size) for b in range(a, g.size)]
        if any(name in poor for name in names):
            warnings.append(f"the damping D of group {list(g.joints)} is poorly determined by the data: the model file "
                            "keeps the model's (the estimates are in the table)")  # fmt: skip
            Dg = g.damping
        if np.linalg.eigvalsh(Kg)[0] <= 0:
            warnings.append(f"the identified K of group {list(g.joints)} is not positive definite: projected")
            Kg = nearest_pd(Kg, 1e-6 * float(np.max(np.abs(Kg))))
        if np.linalg.eigvalsh(Dg)[0] <= 0:
            warnings.append(f"the identified D of group {list(g.joints)} is not positive definite: projected")
            Dg = nearest_pd(Dg, 1e-6 * max(float(np.max(np.abs(Dg))), 1e-9))
        groups.append(JointGroup(g.joints, g.indices, g.coupling, Kg, Dg, g.coupling_kind))
    rigid = robot.rigid_body  # an arm keeps its URDF, its locked joints and its home
    if st.M is not None:  # a constant-inertia test-bed: its M and gravity amplitudes were identified
        M = st.M
        if np.linalg.eigvalsh(M)[0] <= 0:
            warnings.append("the identified M is not positive definite: projected")
            M = nearest_pd(M, 1e-6 * float(np.max(np.abs(M))))
        rigid = RigidBody.from_constant_dynamics(M, st.a)
    kt, inertia, fc, fv, mu = np.array(st.motor.T, dtype=float)
    nominal_kt = robot.motors.torque_constant
    for i in np.flatnonzero((inertia <= 0) | (kt <= 0)):
        if nominal_kt is None or not {f"torque_constant[{i + 1}]", f"J_m[{i + 1}]"} <= set(poor):
            break  # well determined (or nothing to keep): a sign is wrong
        # a motor the loop held too still: the estimates are noise (the iiwa's wrist held at 196 Hz: J_m < 0)
        warnings.append(f"motor {i + 1}: the data leave its torque constant and inertia undetermined (k_t = "
                        f"{kt[i]:.3g} N m/A, J_m = {inertia[i]:.3g} kg m^2): the model file keeps the model's motor, "
                        "its friction too: excite it more, or hold it more softly")  # fmt: skip
        kt[i], inertia[i] = nominal_kt[i], robot.motors.inertia[i]
        fc[i], fv[i], mu[i] = robot.friction.coulomb[i], robot.friction.viscous[i], robot.friction.load[i]
    bad = np.flatnonzero((inertia <= 0) | (kt <= 0))
    if bad.size:
        k = int(bad[0])
        raise DataError(f"{data.source}: current_{k + 1} / theta_m_{k + 1}",
                        "a motor that accelerates with its current (positive J_m and torque constant)",
                        f"J_m[{k + 1}] = {inertia[k]:.3g} kg m^2, k_t[{k + 1}] = {kt[k]:.3g} N m/A: a sign reversed "
                        "(current, theta_m or tau) or two columns swapped?")  # fmt: skip
    friction = Friction.create(
        np.clip(fc, 0, None), np.clip(fv, 0, None), np.clip(mu, 0, None), robot.friction.stick_velocity, n=n
    )
    motors = Motors.create(inertia, kt, robot.motors.torque_limit, friction)
    bounded = {k: float(np.clip(v, -MAX_DELAY_S, MAX_DELAY_S)) for k, v in delays.items()}
    chain = MeasurementChain.create(n, offsets, bounded)
    return FlexibleJointRobot(
        f"{robot.name}-identified", robot.joints, tuple(groups), motors, rigid, f"identified from {data.source}",
        robot.sensors, robot.home, chain,
    )  # fmt: skip
