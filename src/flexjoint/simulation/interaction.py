"""A closed-loop run under an impedance controller: the law called from the compiled loop every period.

The law (:class:`~flexjoint.runtime.impedance.JointImpedanceController`) is not linear in the measurements
(gravity of the static link position, its gradient), so it cannot be folded into the loop's gain matrix: it
takes the loop's external-controller slot, as an exported C controller does, and computes the command from
the period's measurements (encoders, torque sensors with their noise, the derivative filters) with its own
friction observer and saturation. Everything else is the loop of :func:`~flexjoint.simulation.simulate`:
the plant, friction, sensors, the integration modes and the scenario's external torques.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .._checks import FloatArray
from .._version import __version__
from ..errors import ValidationError
from ..model.robot import FlexibleJointRobot
from ..runtime.cartesian_impedance import CartesianImpedanceController
from ..runtime.impedance_laws import impedance_controller
from .collision import chain
from .energy import interaction_series, series_names
from .environment import environment_hook
from .health import loop_health
from .loop import pack
from .prepare import PreparedSimulation, collision_run, limits_Nm, run_frame
from .result import SIGNALS, LazySeries, SimulationResult
from .scenario import Scenario
from .settings import SimulationSettings

__all__ = ["contact_scenario", "hold_scenario", "prepare_impedance", "pushed"]


def prepare_impedance(robot: FlexibleJointRobot, imp: Any, scenario: Scenario, settings: SimulationSettings,
                      controller: Any = None) -> PreparedSimulation:  # fmt: skip
    """The run of ``imp`` (a joint or Cartesian impedance design) on ``scenario`` packed (module doc); the
    scenario's ``q_d`` is not followed: the controller holds its own set point ``imp.q_d``; the scenario's
    ``tau_ext`` and its environment (a wrench at a frame) act on the links. With ``controller`` (a folder written
    by ``export_impedance_c``, or its :class:`~flexjoint.export.compiled_impedance.CompiledImpedance`) the compiled
    C law runs in the loop in place of the Python one (software in the loop)."""
    s = settings
    if s.compensation == "exact":
        raise ValidationError("compensation", "'observer' or 'none' with an impedance controller (it runs its own "
                              "friction observer)", "'exact'")  # fmt: skip
    n, rb = robot.n, robot.rigid_body
    sens, dt, t, integration = run_frame(robot, scenario, s)
    N = t.size
    tau_ext: FloatArray = np.asarray(scenario.tau_ext(t), dtype=np.float64)
    if tau_ext.shape != (N, n) or not np.all(np.isfinite(tau_ext)):
        raise ValidationError("scenario.tau_ext", f"finite values of shape ({N}, {n})", f"shape {tau_ext.shape}")
    law = impedance_controller(robot, imp)
    if scenario.set_point_motion is not None:
        motion = np.asarray(scenario.set_point_motion(t), dtype=float)
        if not isinstance(law, CartesianImpedanceController) or motion.shape != (N, 3) or not np.all(
                np.isfinite(motion)):  # fmt: skip
            raise ValidationError("scenario.set_point_motion", f"finite displacements of shape ({N}, 3) [m] for a "
                                  "Cartesian impedance", f"shape {motion.shape} for {imp.method}")  # fmt: skip
        law.follow(motion)
    observer = s.observer_bandwidth_hz if s.observer else 0.0
    limit = robot.motors.torque_limit if s.torque_limits else None
    compiled = None if controller is None else _compiled(controller, robot, imp, s, scenario)
    if compiled is None:
        address, memory, keep = law.loop_controller(dt, observer_bandwidth=2.0 * np.pi * observer, torque_limit=limit)
        errors = keep[1].copy
    else:
        address, memory, keep = compiled.loop_controller(observer=s.observer)
        errors = keep[1]
    from .kernel import controller_function

    loop = pack(
        robot, np.zeros((n, 4 * n)), np.zeros((N, n)), tau_ext, np.asarray(scenario.q_start, dtype=float), dt,
        substeps=s.substeps, sensors=sens, friction=s.friction, observer_bandwidth_hz=0.0,
        torque_limits=s.torque_limits, seed=s.seed, controller=(controller_function(address), memory),
        integration=integration, smooth_substeps=s.smooth_substeps,
    )  # fmt: skip
    q_d = np.tile(imp.q_d, (N, 1))
    theta_d = np.tile(imp.q_d + np.linalg.solve(robot.K, rb.gravity(imp.q_d)), (N, 1))
    metadata: dict[str, Any] = {
        "flexjoint_version": __version__, "model": robot.name, "controller": imp.method, "design": imp.design,
        "lambda_J": imp.lambda_J, "scenario": {"name": scenario.name, "duration": scenario.duration,
                                               **scenario.events},
        "rate_hz": float(s.rate_hz), "substeps": int(s.substeps), "smooth_substeps": loop.smooth_steps,
        "friction": bool(s.friction), "compensation": str(s.compensation),
        "observer_bandwidth_hz": float(s.observer_bandwidth_hz), "torque_limits": bool(s.torque_limits),
        "torque_limit_Nm": limits_Nm(robot, s.torque_limits), "seed": int(s.seed), "impedance": imp.to_dict(),
        "controller_code": None if compiled is None else str(compiled.directory),
    }  # fmt: skip

    def stop(k: int, q: FloatArray) -> None:
        """Hold ``q`` from period ``k`` on (a collision's stop)."""
        law.hold(q)
        q_d[k:] = q

    def release(k: int, q: FloatArray) -> None:
        """Drop the stiffness from period ``k`` on (a collision's compliant reaction)."""
        law.release()

    monitor = collision_run(robot, s, dt, N, loop.data, stop, compiled is not None, release)

    def finish(signals: dict[str, FloatArray], mode: str) -> SimulationResult:
        signals = {"q_d": q_d, "theta_d": theta_d, **signals}
        if monitor is not None:
            metadata["collision"] = monitor.finish(N)
            signals["tau_ext_estimate"] = monitor.estimate
        lim = metadata["torque_limit_Nm"]
        # an impedance yields to what pushes it, by design: its health is the motors' saturation (a run away from
        # the set point is what it is asked to do; a loop that is unstable diverges)
        health = loop_health(t, signals["q"], signals["q"], signals["u_m"], None if lim is None else np.asarray(lim),
                             robot.joints)  # fmt: skip
        env = tuple(scenario.environment)
        series = LazySeries(series_names(robot, imp, env), lambda: interaction_series(robot, imp, env, t, signals))
        return SimulationResult(t, {k: signals[k] for k in SIGNALS if k in signals}, robot.joints,
                                {**metadata, "integration": mode, "health": health}, series)  # fmt: skip

    hook = chain(environment_hook(robot, scenario, t, tau_ext, loop.data),
                 None if monitor is None or monitor.detection.reaction == "none" else monitor.before_period)
    prepared = _Raising(loop, finish, keep, f"simulating {scenario.name} under {imp.method.replace('_', ' ')}", hook)
    prepared.errors = errors
    return prepared


def _compiled(controller: Any, robot: FlexibleJointRobot, imp: Any, settings: SimulationSettings,
              scenario: Scenario) -> Any:  # fmt: skip
    """The compiled impedance controller of ``controller`` (a folder or a CompiledImpedance), checked against the
    run: made from ``imp``, for ``robot``'s size, the run's rate and observer bandwidth and its torque limits."""
    from ..export import CompiledImpedance, impedance_hash

    c = controller if isinstance(controller, CompiledImpedance) else CompiledImpedance(controller)
    if c.n != robot.n:
        raise ValidationError("controller", f"C code for {robot.n} joints", f"code for {c.n} (FJ_N) from {c.directory}")
    if impedance_hash(c.impedance) != impedance_hash(imp):
        raise ValidationError("controller", "C code exported from the impedance controller simulated",
                              f"{c.directory}, made from another controller")  # fmt: skip
    if settings.observer:
        for name, want, got in (("rate_hz", c.rate_hz, settings.rate_hz),
                                ("observer_bandwidth_hz", c.observer_bandwidth_hz, settings.observer_bandwidth_hz)):
            if float(got) != want:
                raise ValidationError(name, f"{want:g} Hz, what the C code's friction observer was exported for "
                                      f"({c.directory})", f"{got:g}")  # fmt: skip
    clipped = bool(settings.torque_limits and robot.motors.torque_limit is not None)
    if c.torque_limited != clipped:
        raise ValidationError("torque_limits", f"{c.torque_limited} with this C code (FJ_TORQUE_LIMITED "
                              f"{int(c.torque_limited)}, {c.directory})", str(clipped))  # fmt: skip
    if scenario.set_point_motion is not None:
        raise ValidationError("scenario.set_point_motion", "a fixed set point with exported C code (its set point "
                              "moves by fj_impedance_set_point, not from the scenario)",
                              "a moving set point")  # fmt: skip
    return c


class _Raising(PreparedSimulation):
    """A prepared run whose controller may have failed inside the loop: that error (``errors()``, the Python law's
    exception or the C law's return code), not the divergence it caused, is what the run raises."""

    errors: Any = list

    def run(self, progress: Any = None) -> SimulationResult:
        try:
            result = super().run(progress)
        except Exception:
            failed = self.errors()
            if failed:
                raise failed[0] from None
            raise
        failed = self.errors()
        if failed:
            raise failed[0]
        return result


def hold_scenario(
    robot: FlexibleJointRobot,
    controller: Any,
    *,
    wrench: object | None = None,
    frame: str | None = None,
    joint_torque: object | None = None,
    t_start: float = 0.5,
    duration: float = 2.5,
) -> Scenario:
    """Hold the controller's set point (an impedance's ``q_d``, else the operating point) and push from ``t_start``
    [s]: a wrench ``[fx, fy, fz, mx, my, mz]`` [N, N m] (base axes) at ``frame``'s origin and/or link torques [N m].

    Parameters
    ----------
    robot
        The plant.
    controller
        The gains or impedance simulated (an impedance's set point and frame are the defaults).
    wrench
        Six values [N, N m], or ``None``.
    frame
        Where the wrench acts; default a Cartesian impedance's frame, else the rigid body's last frame.
    joint_torque
        External link torques [N m], one for all joints or one per joint, or ``None``.
    t_start, duration
        When the push starts, and the run's length [s].
    """
    from .environment import constant_wrench
    from .scenario import hold

    q = getattr(controller, "q_d", None)
    sc = hold(robot, torque=0.0 if joint_torque is None else joint_torque, t_start=t_start, duration=duration,
              q_start=None if q is None else np.asarray(q, dtype=float))  # fmt: skip
    if wrench is None:
        return sc
    where = frame or getattr(controller, "frame", None) or (robot.rigid_body.frames() or ("",))[-1]
    from dataclasses import replace

    return replace(sc, environment=(constant_wrench(where, wrench, t_start),))


def pushed(
    robot: FlexibleJointRobot,
    scenario: Scenario,
    *,
    wrench: object | None = None,
    frame: str | None = None,
    joint_torque: object | None = None,
    t_start: float = 0.0,
    t_end: float = np.inf,
    wrench_file: str | Path | None = None,
) -> Scenario:
    """``scenario`` with a push from ``t_start`` to ``t_end`` [s] added: a wrench ``[fx, fy, fz, mx, my, mz]`` [N,
    N m] (base axes) at ``frame``'s origin (default the rigid body's last frame) and/or link torques [N m] (one for
    all joints or one per joint), on top of its own external torques (a collision during a motion).

    Parameters
    ----------
    robot
        The plant.
    scenario
        Any scenario.
    wrench
        Six values [N, N m], or ``None``.
    frame
        Where the wrench acts.
    joint_torque
        External link torques [N m], or ``None``.
    t_start, t_end
        When the push acts [s].
    wrench_file
        A wrench over time at ``frame`` from a CSV (:func:`~.environment.load_wrench`), in its own times.

    Raises
    ------
    ValidationError
        Naming ``t_end`` before ``t_start``, ``joint_torque`` of another size, or ``frame`` unknown.
    DataError
        For a wrench file that cannot be read (:func:`~.environment.load_wrench`).
    """
    from dataclasses import replace

    from .environment import constant_wrench

    if not (t_end > t_start):
        raise ValidationError("t_end", f"a time after t_start = {t_start:g} s", repr(t_end))
    n, env, tau = robot.n, tuple(scenario.environment), scenario.tau_ext
    where = frame or (robot.rigid_body.frames() or ("",))[-1]
    if wrench is not None or wrench_file is not None:
        robot.rigid_body.frame_jacobian(np.asarray(scenario.q_start, dtype=float), where)  # an unknown frame: now
    if wrench is not None:
        env += (constant_wrench(where, wrench, t_start, t_end),)
    if wrench_file is not None:
        from .environment import load_wrench

        env += (load_wrench(wrench_file, where),)
    if joint_torque is not None:
        given = np.atleast_1d(np.asarray(joint_torque, dtype=float))
        extra = np.broadcast_to(given, (n,)).copy() if given.ndim == 1 and given.size in (1, n) else None
        if extra is None or not np.all(np.isfinite(extra)):
            raise ValidationError("joint_torque", f"one value or {n} finite link torques [N m]", repr(joint_torque))
        own = scenario.tau_ext

        def tau(t: FloatArray) -> FloatArray:
            on = (t >= t_start) & (t < t_end)
            return np.asarray(own(t), dtype=float) + on[:, None] * extra[None, :]

    events = {**scenario.events, "push": [float(t_start), float(t_end) if np.isfinite(t_end) else None]}
    return replace(scenario, environment=env, tau_ext=tau, events=events)


def contact_scenario(
    robot: FlexibleJointRobot,
    imp: Any,
    *,
    gap: float = 0.02,
    depth: float = 0.01,
    speed: float = 0.1,
    t_start: float = 0.3,
    stiffness: float = 1e5,
    damping: float = 300.0,
    duration: float | None = None,
) -> Scenario:
    """A Cartesian impedance moved into a wall: the wall's surface ``gap`` [m] ahead of the frame along its z axis at
    the set pose (normal against that axis), the set point moved along that axis at ``speed`` [m/s] from
    ``t_start`` [s] until it is ``depth`` [m] past the surface, then held; the wall ``stiffness`` [N/m] and
    ``damping`` [N s/m]. Default duration: the move and 1.5 s at rest on the wall.

    Parameters
    ----------
    robot
        The plant.
    imp
        A :class:`~flexjoint.design.cartesian_impedance.CartesianImpedanceGains`.
    gap, depth, speed, t_start, stiffness, damping, duration
        As above.
    """
    from ..design.cartesian_impedance import CartesianImpedanceGains
    from .environment import Wall
    from .scenario import hold

    if not isinstance(imp, CartesianImpedanceGains):
        raise ValidationError("--wall", "a Cartesian impedance controller (flexjoint design --impedance cartesian)",
                              getattr(imp, "method", type(imp).__name__))  # fmt: skip
    for name, value in (("gap", gap), ("depth", depth), ("speed", speed)):
        if not (np.isfinite(value) and value > 0.0):
            raise ValidationError(name, "a positive value", repr(value))
    axis = imp.R_d[:, 2]
    wall = Wall(imp.frame, imp.p_d + gap * axis, -axis, stiffness, damping)
    travel = (gap + depth) / speed
    total = t_start + travel + 1.5 if duration is None else float(duration)

    def motion(t: FloatArray) -> FloatArray:
        return np.outer(np.clip(t - t_start, 0.0, travel) * speed, axis)

    from dataclasses import replace

    sc = hold(robot, t_start=t_start, duration=total, q_start=imp.q_d)
    events = {**sc.events, "wall_gap_m": gap, "wall_depth_m": depth, "speed_m_s": speed, "wall_stiffness": stiffness}
    return replace(sc, name="wall", events=events, environment=(wall,), set_point_motion=motion)
