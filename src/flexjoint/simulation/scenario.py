"""Scenarios: the desired link position ``q_d(t)`` and an external link-side torque over time.

Built-ins: a step of ``q_d``, a smooth point-to-point motion (quintic, zero velocity
and acceleration at both ends), rest-to-rest motions through a sequence of
waypoints (the whole arm through its workspace), and an external torque
disturbance on the link side with ``q_d`` held. :meth:`Scenario.custom` takes any reference function.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .._checks import FloatArray, as_vector
from ..errors import ValidationError
from ..model.robot import FlexibleJointRobot
from .moves import SMOOTH_STRETCH as SMOOTH_STRETCH  # its former home: still importable from here
from .moves import default_trajectory_amplitude, default_waypoints, per_joint, smooth_move_time
from .reference import Reference, rest_to_rest, through_waypoints

__all__ = [
    "SCENARIOS",
    "Scenario",
    "disturbance",
    "make_scenario",
    "point_to_point",
    "reference_scenario",
    "smooth_scenario",
    "step",
    "trajectory",
]

Signal = Callable[[FloatArray], FloatArray]


def _zeros(n: int) -> Signal:
    return lambda t: np.zeros((t.shape[0], n))


@dataclass(frozen=True, eq=False)
class Scenario:
    """What the robot is asked to do.

    Attributes
    ----------
    name : str
        Its name (``"step"``, ``"trajectory"``, ...), in the result's metadata.
    duration : float
        [s].
    q_d : callable
        ``q_d(t)`` [rad]: times of shape ``(N,)`` to positions of shape ``(N, n)``.
    tau_ext : callable
        External link-side torque [N m], same signature.
    q_start : numpy.ndarray, shape (n,)
        The robot starts at rest at this link position [rad], its motors where the
        joint torques hold it against gravity (``K (theta - q) = g(q)``).
    events : dict
        Scenario parameters for the metrics and the record. Every built-in scenario has
        ``t_start`` [s], when it first acts (the step, the start of the motion, the
        disturbance's onset: the metrics start there), and its own parameters (``amplitude``,
        ``move_time``, ``t_off``, ``torque``, ``moves``, ...).
    reference : Reference or None
        The smooth reference behind ``q_d`` with its derivatives up to the fourth
        (:mod:`.reference`), which tracking with feed-forward needs; ``None`` for the
        built-in regulator scenarios.
    environment : tuple
        What acts on the arm from outside and depends on its configuration
        (:class:`~flexjoint.simulation.environment.Wrench`, :class:`~flexjoint.simulation.environment.Wall`):
        evaluated per control period at the plant's state, added to ``tau_ext``; empty for none.
    set_point_motion : callable or None
        ``set_point_motion(t)``: times ``(N,)`` to displacements ``(N, 3)`` [m] (base axes) of a Cartesian
        impedance's set position from its designed pose (a move into a wall); ``None``: held.
    """

    name: str
    duration: float
    q_d: Signal
    tau_ext: Signal
    q_start: FloatArray
    events: dict[str, Any] = field(default_factory=dict)
    reference: Reference | None = None
    environment: tuple[Any, ...] = ()
    set_point_motion: Signal | None = None

    @classmethod
    def from_reference(
        cls,
        robot: FlexibleJointRobot,
        reference: Reference,
        *,
        duration: float | None = None,
        q_start: object | None = None,
        name: str = "reference",
    ) -> Scenario:
        """Follow a smooth reference (:mod:`.reference`); the robot starts at rest at its first value.

        ``duration`` default: to the reference's end. A ``q_start`` that is not the reference's
        first value is refused (the robot starts at rest where the reference begins).

        Parameters
        ----------
        robot
            The robot (:class:`~flexjoint.model.robot.FlexibleJointRobot`); the reference must be made for its
            joints, in its link order, and start within its joint limits.
        reference
            The smooth reference (:class:`~.reference.Reference`, e.g. from :func:`~.reference.through_waypoints`
            or :func:`~.reference.load_reference`): ``q_d`` and :attr:`reference`; its ``t_start`` [s] is
            ``events["t_start"]``.
        duration
            Scenario duration [s], at least :data:`MIN_DURATION`; default the reference's ``t_end`` (after it
            the reference rests at its last value).
        q_start
            Start position [rad], shape ``(n,)``: only checked, it must be the reference's first value (within
            1e-6 rad); default that value.
        name
            The scenario's name (``Scenario.name``, in the result's metadata).

        Returns
        -------
        Scenario
            Without external torque, ``reference`` attached for tracking with feed-forward.

        Raises
        ------
        ValidationError
            For a reference of other joints, a ``q_start`` that is not its start, a start outside the joint
            limits, or a duration that is not positive or shorter than :data:`MIN_DURATION`.
        """
        if reference.joints != robot.joints:
            raise ValidationError(
                "reference", f"a reference for the joints {list(robot.joints)}", str(list(reference.joints))
            )
        start = reference.start
        if q_start is not None:
            given = robot.configuration(q_start, "q_start")
            if not np.allclose(given, start, atol=1e-6, rtol=0.0):
                raise ValidationError(
                    "q_start", f"the reference's first sample {(np.round(start, 6) + 0.0).tolist()} rad",
                    f"{(np.round(given, 6) + 0.0).tolist()} rad",
                )  # fmt: skip
        robot.check_within_limits(start, "reference start")
        total = reference.t_end if duration is None else float(duration)
        _check_duration(total)
        if total < MIN_DURATION:
            raise ValidationError("duration", f"a reference of at least {MIN_DURATION:g} s (a few control periods)",
                                  f"{total:.3g} s")  # fmt: skip
        events = {"t_start": reference.t_start, "kind": reference.kind}
        return cls(name, total, reference, _zeros(robot.n), start, events, reference)

    @classmethod
    def custom(
        cls,
        robot: FlexibleJointRobot,
        q_d: Signal,
        duration: float,
        *,
        tau_ext: Signal | None = None,
        name: str = "custom",
        q_start: object | None = None,
    ) -> Scenario:
        """A user's reference ``q_d(t)`` [rad] (vectorised: ``(N,) -> (N, n)``) and optional torque.

        The robot starts at rest at ``q_start`` [rad] (default ``q_d(0)``).

        Parameters
        ----------
        robot
            The robot (:class:`~flexjoint.model.robot.FlexibleJointRobot`); ``n`` is its number of joints.
        q_d
            The desired link position [rad]: a function of the times [s], shape ``(N,)``, returning positions
            of shape ``(N, n)`` in link order (checked at ``t = 0``).
        duration
            Scenario duration [s], positive.
        tau_ext
            External link-side torque [N m], a function with the signature of ``q_d``; default zeros.
        name
            The scenario's name (``Scenario.name``, in the result's metadata).
        q_start
            Start position [rad], shape ``(n,)``, finite (not checked against the joint limits): the robot
            starts at rest there; default ``q_d(0)``.

        Returns
        -------
        Scenario
            With empty ``events`` (the metrics start at ``t = 0``) and no :attr:`reference`.

        Raises
        ------
        ValidationError
            For a duration that is not positive, a ``q_d`` of the wrong shape, or a ``q_start`` that is not
            finite or of the wrong shape.
        """
        _check_duration(duration)
        q0 = np.asarray(q_d(np.zeros(1)), dtype=float)
        if q0.shape != (1, robot.n):
            raise ValidationError("q_d", f"a function of t (N,) returning shape (N, {robot.n})", f"shape {q0.shape}")
        start = q0[0] if q_start is None else as_vector(q_start, "q_start", robot.n)
        return cls(name, float(duration), q_d, tau_ext or _zeros(robot.n), start, {})


#: The shortest scenario made from a reference [s]: a few control periods
MIN_DURATION = 1e-3


def _check_duration(duration: float) -> None:
    if not (np.isfinite(duration) and duration > 0.0):
        raise ValidationError("duration", "a positive duration [s]", repr(duration))


def _q_start(robot: FlexibleJointRobot, q_start: object | None) -> FloatArray:
    """The start position [rad], shape ``(n,)``: ``q_start`` within the joint limits, default the robot's
    operating point (``home``, else zeros)."""
    if q_start is None and robot.home is None:
        # zeros may be outside a joint's range: say how to choose a start
        return robot.check_within_limits(
            np.zeros(robot.n), "q_start (default 0: set home in the model file, or --q-start)"
        )
    return robot.configuration(q_start, "q_start")


def _t_start(function: str, old: str, value: float | None, t_start: float) -> float:
    """``t_start``, or ``value`` given under its former name ``old`` (with a DeprecationWarning)."""
    if value is None:
        return t_start
    warnings.warn(f"{function}({old}=...) is now t_start=", DeprecationWarning, stacklevel=3)
    return value


def step(
    robot: FlexibleJointRobot,
    *,
    amplitude: object = 0.02,
    t_start: float = 0.05,
    duration: float = 1.0,
    q_start: object | None = None,
    t_step: float | None = None,
) -> Scenario:
    """A step of ``q_d`` by ``amplitude`` [rad] (per joint or one for all) at ``t_start`` [s].

    ``t_step``, the former name of ``t_start``, still works (with a :class:`DeprecationWarning`).

    Parameters
    ----------
    robot
        The robot (:class:`~flexjoint.model.robot.FlexibleJointRobot`); ``n`` is its number of joints.
    amplitude
        Height of the step [rad]: one for every joint, or one per joint, shape ``(n,)``; the end position
        ``q_start + amplitude`` must be within the joint limits.
    t_start
        When ``q_d`` steps [s] (``events["t_start"]``: the metrics start there).
    duration
        Scenario duration [s], positive.
    q_start
        Start position [rad], shape ``(n,)``, within the joint limits: the robot starts at rest there (motors
        where the joint torques hold it against gravity); default the operating point (``home``, else zeros).
    t_step
        Former name of ``t_start`` (deprecated); when given, it is used instead of ``t_start``.

    Returns
    -------
    Scenario
        Named ``"step"``, without external torque; ``events`` has ``t_start`` and ``amplitude`` (shape ``(n,)``).

    Raises
    ------
    ValidationError
        For a duration that is not positive, an amplitude of the wrong shape, or a start or end position
        outside the joint limits.

    Examples
    --------
    >>> import numpy as np
    >>> import flexjoint as fj
    >>> scenario = fj.step(fj.load_model("testbed-45"))
    >>> scenario.name, scenario.duration, scenario.events["t_start"]  # [s]
    ('step', 1.0, 0.05)
    >>> scenario.q_d(np.array([0.0, 0.1])).tolist()  # q_d [rad] at t = 0 and 0.1 s
    [[0.0, 0.0], [0.02, 0.02]]
    """
    t_start = _t_start("step", "t_step", t_step, t_start)
    _check_duration(duration)
    q0 = _q_start(robot, q_start)
    amp = per_joint(robot, amplitude, "amplitude")
    robot.check_within_limits(q0 + amp, "q_start + amplitude")

    def q_d(t: FloatArray) -> FloatArray:
        return q0[None, :] + (t[:, None] >= t_start) * amp[None, :]

    return Scenario("step", float(duration), q_d, _zeros(robot.n), q0, {"t_start": t_start, "amplitude": amp})


def trajectory(
    robot: FlexibleJointRobot,
    *,
    amplitude: object | None = None,
    t_start: float = 0.05,
    move_time: float = 0.4,
    duration: float = 1.0,
    q_start: object | None = None,
    smooth: bool = False,
) -> Scenario:
    """Point-to-point motion by ``amplitude`` [rad] in ``move_time`` [s], quintic (rest to rest).

    ``smooth``: the degree-9 move of :mod:`.reference` instead, continuous up to the fourth
    derivative, with its :class:`~.reference.Reference` attached (for tracking with feed-forward).

    Parameters
    ----------
    robot
        The robot (:class:`~flexjoint.model.robot.FlexibleJointRobot`); ``n`` is its number of joints.
    amplitude
        Length of the move [rad]: one for every joint, or one per joint, shape ``(n,)``, taken as given; the
        end position ``q_start + amplitude`` must be within the joint limits. Default 0.1 rad, less where the
        move would peak faster than :data:`~.moves.VELOCITY_SHARE` of the joint's velocity limit
        (:mod:`.moves`: quintic or smooth, the same default).
    t_start
        When the move starts [s] (``events["t_start"]``: the metrics start there).
    move_time
        Length of the move [s], positive: it ends at rest at ``t_start + move_time``.
    duration
        Scenario duration [s], positive.
    q_start
        Start position [rad], shape ``(n,)``, within the joint limits: the robot starts at rest there (motors
        where the joint torques hold it against gravity); default the operating point (``home``, else zeros).
    smooth
        The degree-9 move of :func:`~.reference.rest_to_rest`, its reference attached, instead of the
        quintic (``events["smooth"]`` is then ``True``).

    Returns
    -------
    Scenario
        Named ``"trajectory"``, without external torque; ``events`` has ``t_start``, ``amplitude`` (shape
        ``(n,)``) and ``move_time``.

    Raises
    ------
    ValidationError
        For a duration or a move time that is not positive, an amplitude of the wrong shape, or a start or
        end position outside the joint limits.

    Examples
    --------
    >>> import numpy as np
    >>> import flexjoint as fj
    >>> scenario = fj.trajectory(fj.load_model("testbed-45"))
    >>> scenario.events["t_start"], scenario.events["move_time"]  # [s]
    (0.05, 0.4)
    >>> scenario.q_d(np.array([0.05, 0.25, 0.45])).round(3).tolist()  # q_d [rad]: start, half-way, end
    [[0.0, 0.0], [0.05, 0.05], [0.1, 0.1]]
    """
    _check_duration(duration)
    if not move_time > 0.0:
        raise ValidationError("move_time", "a positive time [s]", repr(move_time))
    q0 = _q_start(robot, q_start)
    amp = default_trajectory_amplitude(robot, move_time) if amplitude is None else None
    amp = per_joint(robot, amplitude, "amplitude") if amp is None else amp
    robot.check_within_limits(q0 + amp, "q_start + amplitude")

    def q_d(t: FloatArray) -> FloatArray:
        s = np.clip((t - t_start) / move_time, 0.0, 1.0)
        blend = s**3 * (10.0 - 15.0 * s + 6.0 * s**2)
        return q0[None, :] + blend[:, None] * amp[None, :]

    events = {"t_start": t_start, "amplitude": amp, "move_time": move_time}
    if smooth:
        ref = rest_to_rest(robot, q0, q0 + amp, t_start=t_start, move_time=move_time)
        return Scenario("trajectory", float(duration), ref, _zeros(robot.n), q0, {**events, "smooth": True}, ref)
    return Scenario("trajectory", float(duration), q_d, _zeros(robot.n), q0, events)


def disturbance(
    robot: FlexibleJointRobot,
    *,
    torque: object = 0.5,
    t_start: float = 0.05,
    t_off: float = 0.5,
    duration: float = 1.0,
    q_start: object | None = None,
    t_on: float | None = None,
) -> Scenario:
    """An external link-side torque [N m] (per joint or one for all) from ``t_start`` to ``t_off`` [s].

    ``t_on``, the former name of ``t_start``, still works (with a :class:`DeprecationWarning`).
    ``q_d`` is held at ``q_start`` throughout.

    Parameters
    ----------
    robot
        The robot (:class:`~flexjoint.model.robot.FlexibleJointRobot`); ``n`` is its number of joints.
    torque
        The external link-side torque [N m]: one for every joint, or one per joint, shape ``(n,)``.
    t_start
        When the torque comes on [s] (``events["t_start"]``: the metrics start there).
    t_off
        When it goes off [s]: it acts while ``t_start <= t < t_off`` (never when ``t_off <= t_start``).
    duration
        Scenario duration [s], positive.
    q_start
        Start position [rad], shape ``(n,)``, within the joint limits: the robot starts at rest there (motors
        where the joint torques hold it against gravity); default the operating point (``home``, else zeros).
    t_on
        Former name of ``t_start`` (deprecated); when given, it is used instead of ``t_start``.

    Returns
    -------
    Scenario
        Named ``"disturbance"``; ``events`` has ``t_start``, ``t_off`` and ``torque`` (shape ``(n,)``).

    Raises
    ------
    ValidationError
        For a duration that is not positive, a torque of the wrong shape or a start outside the joint limits.
    """
    t_start = _t_start("disturbance", "t_on", t_on, t_start)
    _check_duration(duration)
    q0 = _q_start(robot, q_start)
    tq = per_joint(robot, torque, "torque")

    def q_d(t: FloatArray) -> FloatArray:
        return np.repeat(q0[None, :], t.shape[0], axis=0)

    def tau_ext(t: FloatArray) -> FloatArray:
        on = (t >= t_start) & (t < t_off)
        return on[:, None] * tq[None, :]

    events = {"t_start": t_start, "t_off": t_off, "torque": tq}
    return Scenario("disturbance", float(duration), q_d, tau_ext, q0, events)


def point_to_point(
    robot: FlexibleJointRobot,
    *,
    waypoints: object | None = None,
    amplitude: object | None = None,
    move_time: float = 1.0,
    dwell: float = 0.5,
    q_start: object | None = None,
    duration: float | None = None,
    smooth: bool = False,
) -> Scenario:
    """Rest-to-rest motions of all joints through a sequence of waypoints [rad].

    The robot rests at the first waypoint for ``dwell`` [s], then moves to each next one
    in ``move_time`` [s] (quintic: zero velocity and acceleration at both ends) and rests
    there for ``dwell``. Default waypoints: from ``q_start`` (default the operating point) out by
    ``amplitude`` with alternating signs per joint, to the mirror pose, and back
    (:func:`~.moves.default_waypoints`; ``amplitude`` default 0.3 times each joint's half
    range for a robot with joint limits, less where the moves would pass half the joint's
    velocity limit). Waypoints outside the rigid body's joint limits are refused; waypoints
    and an amplitude given are taken as given, however fast (:mod:`.moves`). ``duration``
    default: the motions and their dwells.

    ``events["moves"]`` lists each motion's ``[start, end]`` times [s], for the
    per-move metrics. ``smooth``: degree-9 moves (:mod:`.reference`, continuous up to the
    fourth derivative) with their :class:`~.reference.Reference` attached, for tracking with
    feed-forward; each is :data:`~.moves.SMOOTH_STRETCH` times longer (taken from the rests, centred
    where the quintic move is), so that its peak acceleration is the quintic's.

    Parameters
    ----------
    robot
        The robot (:class:`~flexjoint.model.robot.FlexibleJointRobot`); ``n`` is its number of joints.
    waypoints
        The positions to visit [rad], shape ``(k, n)`` with ``k >= 2``, finite and within the joint limits;
        the robot starts at rest at the first. Default from ``q_start`` and ``amplitude`` (above).
    amplitude
        How far the default waypoints go out from ``q_start`` [rad]: one for every joint, or one per joint,
        shape ``(n,)``, taken as given. Default 0.3 times each joint's half range (0.1 rad for a joint without
        limits), at most 90 % of the way to its nearer limit, and small enough that the longest move (``2 a``)
        in ``move_time``, quintic or smooth, peaks within :data:`~.moves.VELOCITY_SHARE` of the joint's velocity
        limit (a URDF's ``<limit velocity>``). Ignored with ``waypoints``.
    move_time
        Length of each (quintic) move [s], positive.
    dwell
        The rest at each waypoint before the next move and after the last [s], non-negative; the first
        move starts at ``dwell`` (``events["t_start"]``).
    q_start
        Start of the default waypoints [rad], shape ``(n,)``, within the joint limits; default the
        operating point (``home``, else zeros). Ignored with ``waypoints``.
    duration
        Scenario duration [s], positive; default the moves and their dwells.
    smooth
        Degree-9 moves (:func:`~.reference.through_waypoints`), their reference attached, instead of quintic
        ones (above); ``events`` then has ``smooth`` and ``smooth_move_time`` [s] too.

    Returns
    -------
    Scenario
        Named ``"point_to_point"``, without external torque; ``events`` has ``t_start``, ``moves``,
        ``waypoints`` (shape ``(k, n)``), ``move_time`` and ``dwell``.

    Raises
    ------
    ValidationError
        For a move time that is not positive, a negative dwell, waypoints of the wrong shape, not finite or
        outside the joint limits, or a duration that is not positive.
    """
    if not (np.isfinite(move_time) and move_time > 0.0):
        raise ValidationError("move_time", "a positive time [s]", repr(move_time))
    if not (np.isfinite(dwell) and dwell >= 0.0):
        raise ValidationError("dwell", "a non-negative time [s]", repr(dwell))
    if waypoints is None:
        q0 = _q_start(robot, q_start)
        W = default_waypoints(robot, q0, amplitude, move_time, dwell)
    else:
        W = np.asarray(waypoints, dtype=float) if not isinstance(waypoints, str) else np.zeros(0)
        if W.ndim != 2 or W.shape[0] < 2 or W.shape[1] != robot.n or not np.all(np.isfinite(W)):
            raise ValidationError(
                "waypoints", f"at least two finite positions [rad] of shape (k, {robot.n})", f"shape {W.shape}"
            )
    robot.check_within_limits(W, "waypoints")
    moves = [[dwell + i * (move_time + dwell), dwell + i * (move_time + dwell) + move_time] for i in range(len(W) - 1)]
    total = moves[-1][1] + dwell if duration is None else float(duration)
    _check_duration(total)

    steps = np.diff(W, axis=0)  # each move's W[i + 1] - W[i]

    def q_d(t: FloatArray) -> FloatArray:
        seg = np.clip(np.floor((t - dwell) / (move_time + dwell)).astype(int), 0, len(W) - 2)
        s = np.clip((t - dwell - seg * (move_time + dwell)) / move_time, 0.0, 1.0)
        blend = s**3 * (10.0 - 15.0 * s + 6.0 * s**2)
        out = steps[seg]  # W[seg] + blend (W[seg + 1] - W[seg]), in place: the same numbers, two arrays fewer
        out *= blend[:, None]
        out += W[seg]
        return out

    events = {"t_start": dwell, "moves": moves, "waypoints": W, "move_time": move_time, "dwell": dwell}
    if smooth:
        # the degree-9 move peaks at 9.37 A / T^2, the quintic at 5.77 A / T^2: stretched by their square root
        # (into the rests, each move centred where the quintic's is) the smooth moves ask no more acceleration
        stretched = smooth_move_time(move_time, dwell)
        rest = max(dwell - (stretched - move_time), 0.0)  # 0, not -1e-16, where the move takes the whole rest
        ref = through_waypoints(robot, W, move_time=stretched, dwell=rest, t_start=0.5 * (stretched - move_time))
        events = {**events, "smooth": True, "smooth_move_time": stretched}
        return Scenario("point_to_point", total, ref, _zeros(robot.n), W[0].copy(), events, ref)
    return Scenario("point_to_point", total, q_d, _zeros(robot.n), W[0].copy(), events)


def hold(robot: FlexibleJointRobot, *, torque: object = 0.0, t_start: float = 0.5, duration: float = 2.5,
         q_start: object | None = None) -> Scenario:  # fmt: skip
    """Hold ``q_start`` [rad] (default ``home``), pushed from ``t_start`` [s] to the end by the external link
    ``torque`` [N m] (one for all joints, or one per joint; none by default), for ``duration`` [s]: what an
    impedance controller is asked to do while something pushes it (a wrench at a frame or a wall are the
    scenario's ``environment``: :mod:`.interaction`)."""
    sc = disturbance(robot, torque=torque, t_start=t_start, t_off=np.inf, duration=duration, q_start=q_start)
    return replace(sc, name="hold", events={k: v for k, v in sc.events.items() if k != "t_off"})


SCENARIOS: dict[str, Callable[..., Scenario]] = {
    "step": step,
    "trajectory": trajectory,
    "disturbance": disturbance,
    "point_to_point": point_to_point,
    "hold": hold,
}


def reference_scenario(robot: FlexibleJointRobot) -> str:
    """The scenario a design is judged on by default: ``trajectory`` (the paper's experiment) for
    a robot of one joint group, ``point_to_point`` (every joint moves) for a whole robot."""
    return "trajectory" if len(robot.groups) == 1 else "point_to_point"


#: The built-in scenarios that can be made smooth for tracking with feed-forward (``smooth=True``).
SMOOTH_SCENARIOS = ("trajectory", "point_to_point")


def smooth_scenario(name: str, robot: FlexibleJointRobot, option: str = "feedforward", **kwargs: Any) -> Scenario:
    """A built-in scenario made smooth (``smooth=True``); any other is refused, naming ``option``."""
    if name not in SMOOTH_SCENARIOS:
        expected = f"a smooth reference: the {' or '.join(SMOOTH_SCENARIOS)} scenario, or a reference"
        raise ValidationError(option, expected, repr(name))
    return make_scenario(name, robot, smooth=True, **kwargs)


def make_scenario(name: str, robot: FlexibleJointRobot, **kwargs: Any) -> Scenario:
    """A built-in scenario by name (``step``, ``trajectory``, ``disturbance``, ``point_to_point``).

    Parameters
    ----------
    name
        The scenario: a key of :data:`SCENARIOS`.
    robot
        The robot (:class:`~flexjoint.model.robot.FlexibleJointRobot`).
    **kwargs
        The scenario function's keyword options (:func:`step`, :func:`trajectory`, :func:`disturbance`,
        :func:`point_to_point`), such as ``duration=`` [s] or ``q_start=`` [rad].

    Raises
    ------
    ValidationError
        For another name (naming ``scenario``), or a bad option (from the scenario's function).
    """
    if name not in SCENARIOS:
        raise ValidationError("scenario", f"one of {sorted(SCENARIOS)}", repr(name))
    return SCENARIOS[name](robot, **kwargs)
