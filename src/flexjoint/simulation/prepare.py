"""A closed-loop run made ready: everything :func:`~flexjoint.simulation.simulate` does before and after its loop.

:func:`prepare` samples the scenario, computes the controller's offsets (the regulator's, or the
feed-forward's on a smooth reference), checks an exported C controller against the run and packs the
compiled loop (:mod:`.loop`); the :class:`PreparedSimulation` it returns runs that loop, in this thread
or another (:func:`~flexjoint.simulation.simulate_batch`), and turns its signals into the result.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .._checks import FloatArray
from .._progress import ProgressCallback
from .._version import __version__
from ..design.gains import Gains
from ..errors import ValidationError
from ..model.robot import FlexibleJointRobot
from ..model.sensors import Sensors
from ..runtime.controller import StateFeedbackController
from .collision import CollisionRun, chain
from .environment import environment_hook
from .health import loop_health
from .loop import Loop, integration_mode, pack
from .result import SIGNALS, SimulationResult
from .scenario import Scenario
from .settings import SimulationSettings

__all__ = ["PreparedSimulation", "collision_run", "limits_Nm", "prepare", "run_frame"]


def limits_Nm(robot: FlexibleJointRobot, torque_limits: bool) -> list[float] | None:
    """The motor torque limits the run saturates at [N m], or ``None`` (no limits)."""
    lim = robot.motors.torque_limit
    return None if not torque_limits or lim is None else [float(v) for v in lim]


class PreparedSimulation:
    """A packed simulation (:func:`prepare`): its loop, and how its result is made from the loop's signals."""

    def __init__(self, loop: Loop, finish: Callable[[dict[str, FloatArray], str], SimulationResult],
                 keep: Any = None, stage: str = "", before_period: Any = None) -> None:  # fmt: skip
        self.loop, self._finish, self._keep, self.stage = loop, finish, keep, stage  # keep: the C controller's memory
        self._before_period = before_period  # the environment's hook (:func:`.environment.environment_hook`)

    def run(self, progress: ProgressCallback | None = None) -> SimulationResult:
        """Run the loop (raises :class:`~flexjoint.errors.SimulationError`) and make the result."""
        return self.result(self.loop.run(progress, self.stage, self._before_period))

    def result(self, signals: dict[str, FloatArray]) -> SimulationResult:
        """The result of this simulation from its loop's signals."""
        out = self._finish(signals, self.loop.mode)
        self._keep = None  # the C controller's memory lived until here
        return out


def prepare(
    robot: FlexibleJointRobot,
    gains: Gains,
    scenario: Scenario,
    settings: SimulationSettings,
    *,
    feedforward: bool = False,
    controller: Any = None,
    motor_torque: FloatArray | None = None,
    shared: dict[Any, Any] | None = None,
) -> PreparedSimulation:
    """Everything :func:`~flexjoint.simulation.simulate` does before and after its loop; the loop packed, not run.

    ``motor_torque`` [N m], shape ``(N, n)`` (one row per control period), is added to the controller's
    command every period before the saturation: the excitation of an identification experiment riding on the
    controller that holds the robot (:func:`~flexjoint.identification.simulate_experiment`).

    ``shared``, a dictionary a batch passes to each of its runs, keeps what does not depend on the run's seed
    (the sampled scenario and the controller's offsets along it) for the runs after it that share the robot,
    the gains and the scenario (the same objects)."""
    s = settings
    n = robot.n
    # the integration mode first: building the compiled rigid body also gives the offsets' g(q_d) (one call),
    # so that a run's offsets do not depend on whether an earlier run built it
    sens, dt, t, integration = run_frame(robot, scenario, s)
    N = t.size
    compiled = None if controller is None else _compiled(controller, robot, gains, s)
    ctrl, q_d, tau_ext, u0, theta_d, friction_ff, loop_reference = _reference(
        robot, gains, scenario, s, t, feedforward, compiled, shared)
    if motor_torque is not None:
        if controller is not None:
            raise ValidationError("motor_torque", "no added motor torque with exported C code", "an excitation")
        extra = np.asarray(motor_torque, dtype=np.float64)
        if extra.shape != (N, n) or not np.all(np.isfinite(extra)):
            raise ValidationError("motor_torque", f"finite motor torques of shape ({N}, {n}) [N m]",
                                  f"shape {extra.shape}")  # fmt: skip
        u0 = u0 + extra
    external = None
    if compiled is not None:
        from .kernel import controller_function

        address, memory, keep = compiled.loop_controller(**loop_reference, observer=s.observer)
        external = (controller_function(address), memory, keep)
    loop = pack(
        robot, ctrl.G, u0, tau_ext, np.asarray(scenario.q_start, dtype=float), dt, substeps=s.substeps,
        sensors=sens, friction=s.friction and s.compensation != "exact",
        observer_bandwidth_hz=s.observer_bandwidth_hz if s.observer and external is None else 0.0,
        torque_limits=s.torque_limits, seed=s.seed,
        controller=None if external is None else external[:2], integration=integration,
        friction_feedforward=friction_ff, smooth_substeps=s.smooth_substeps,
    )  # fmt: skip
    metadata = _metadata(robot, gains, scenario, s, sens, feedforward, compiled)
    metadata["smooth_substeps"] = loop.smooth_steps
    metadata["friction_feedforward"] = friction_ff is not None
    limit = metadata["torque_limit_Nm"]
    q_d, theta_d = q_d.copy(), np.array(theta_d, dtype=float)  # a stop after a collision rewrites their tails

    def stop(k: int, q: FloatArray) -> None:
        """Regulate at ``q`` from period ``k`` on (a collision's stop): the regulator's offsets there."""
        from .kernel import IN_FRICTION_FEEDFORWARD, IN_U0

        u0_stop, theta_stop = ctrl.offsets(q[None, :])
        loop.data.IN[IN_U0, k:] = u0_stop[0]
        loop.data.IN[IN_FRICTION_FEEDFORWARD, k:] = 0.0
        q_d[k:], theta_d[k:] = q, theta_stop[0]

    monitor = collision_run(robot, s, dt, N, loop.data, stop, compiled is not None)

    def finish(signals: dict[str, FloatArray], mode: str) -> SimulationResult:
        signals = {"q_d": q_d, "theta_d": theta_d, **signals}
        extra = {} if monitor is None else {"collision": monitor.finish(N)}
        if monitor is not None:
            signals["tau_ext_estimate"] = monitor.estimate
        health = loop_health(t, q_d, signals["q"], signals["u_m"], None if limit is None else np.asarray(limit),
                             robot.joints)  # fmt: skip
        return SimulationResult(t, {k: signals[k] for k in SIGNALS if k in signals}, robot.joints,
                                {**metadata, "integration": mode, "health": health, **extra})  # fmt: skip

    hook = chain(environment_hook(robot, scenario, t, tau_ext, loop.data),
                 None if monitor is None or s.collision is None or s.collision.reaction == "none"
                 else monitor.before_period)  # fmt: skip
    return PreparedSimulation(loop, finish, external, f"simulating {scenario.name}", hook)



def _reference(robot: FlexibleJointRobot, gains: Gains, scenario: Scenario, s: SimulationSettings, t: FloatArray,
               feedforward: bool, compiled: Any, shared: dict[Any, Any] | None) -> tuple[Any, ...]:  # fmt: skip
    """``(controller, q_d, tau_ext, u0, theta_d, friction_ff, loop_reference)`` of a run: the scenario sampled at
    ``t`` and the controller's offsets along it (module doc); none of them depends on the run's seed.

    ``shared`` (a batch's, :func:`~flexjoint.simulation.simulate_batch`) keeps them for the next run of the same
    robot, gains, scenario and the settings they depend on: its runs of other seeds share them, read only."""
    key = None
    if shared is not None and compiled is None:
        key = (id(robot), id(gains), id(scenario), float(s.rate_hz), t.size, bool(s.gravity_compensation),
               bool(feedforward), feedforward and bool(s.feeds_friction_forward(True)))  # fmt: skip
        hit = shared.get(key)
        if hit is not None:  # the entry keeps its robot, gains and scenario alive: no other object has their ids
            return hit[1]
    n, N = robot.n, t.size
    ctrl = StateFeedbackController(robot, gains, gravity_compensation=s.gravity_compensation)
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

        derivatives = scenario.reference.derivatives(t)
        # the friction feed-forward; C code exported without the feed-forward sets the reference states it is
        # given (fj_set_reference_state) and has none
        with_friction = s.feeds_friction_forward(True) and (compiled is None or compiled.has_feedforward)
        friction = robot.friction if with_friction else None
        states = reference_states(robot, t, derivatives, model=gains.controller_model(robot.K, robot.D, robot.J),
                                  friction=friction)  # fmt: skip
        u0, theta_d = ctrl.tracking_offsets(states)
        friction_ff = states.u_friction_m
        loop_reference: dict[str, Any] = {"states": np.hstack([states.q_d, states.theta_d, states.dtheta_d,
                                                               states.ddtheta_d, states.tau_d, states.dtau_d])}
        if compiled is not None and compiled.has_feedforward:  # the C computes them from the reference itself
            if float(s.rate_hz) != compiled.rate_hz:
                raise ValidationError("rate_hz", f"{compiled.rate_hz:g} Hz, what the C code's feed-forward was "
                                      f"exported for ({compiled.directory})", f"{float(s.rate_hz):g}")  # fmt: skip
            loop_reference = {"derivatives": np.hstack([derivatives[k] for k in range(4)]),
                              "friction_feedforward": friction is not None}
    else:
        u0, theta_d = ctrl.offsets(q_d)
        loop_reference = {"q_d": q_d}
        friction_ff = None
    out = (ctrl, q_d, tau_ext, u0, theta_d, friction_ff, loop_reference)
    if key is not None and shared is not None:
        shared[key] = ((robot, gains, scenario), out)  # the objects kept: their ids stay theirs
    return out


def run_frame(robot: FlexibleJointRobot, scenario: Scenario, s: SimulationSettings
              ) -> tuple[Sensors, float, FloatArray, tuple[str, Any]]:  # fmt: skip
    """``(sensors, dt, t, integration)`` of a closed-loop run: the settings' sensors checked, the run's size
    checked, the control period [s], the periods' times [s] of shape ``(N,)`` and the integration mode with its
    compiled rigid body (:func:`~.loop.integration_mode`)."""
    sens = (robot.sensors if s.sensors is None else s.sensors).check(n=robot.n, joints=robot.joints)
    s.check_run(scenario.duration, robot.n)
    dt = 1.0 / float(s.rate_hz)
    N = int(np.floor(scenario.duration / dt + 1e-9)) + 1
    t: FloatArray = np.arange(N, dtype=np.float64) * dt
    rb = robot.rigid_body
    integration = integration_mode(rb, None if s.integration is None else str(s.integration),
                                   rb.constant_dynamics() is not None)  # fmt: skip
    return sens, dt, t, integration


def collision_run(robot: FlexibleJointRobot, s: SimulationSettings, dt: float, N: int, data: Any,
                  stop: Any, compiled: bool, release: Any = None) -> CollisionRun | None:  # fmt: skip
    """The run's collision observer (:mod:`.collision`) with its reaction, ``None`` without ``s.collision``.

    Raises
    ------
    ValidationError
        Naming ``collision`` for a reaction the controller cannot give (``"compliant"`` without an impedance law,
        any with exported C code: it computes its own reference).
    """
    d = s.collision
    if d is None:
        return None
    if d.reaction != "none" and compiled:
        raise ValidationError("collision", "reaction 'none' with exported C code (it computes its own reference)",
                              repr(d.reaction))  # fmt: skip
    if d.reaction == "compliant" and release is None:
        raise ValidationError("collision", "reaction 'none' or 'stop' with state feedback ('compliant' needs an "
                              "impedance controller)", "'compliant'")  # fmt: skip
    react = {"none": None, "stop": stop, "compliant": release}[d.reaction]
    return CollisionRun(robot, d, dt, N, data, react)


def _metadata(
    robot: FlexibleJointRobot, gains: Gains, scenario: Scenario, s: SimulationSettings, sensors: Any,
    feedforward: bool, compiled: Any,
) -> dict[str, Any]:  # fmt: skip
    """How the run was made (``SimulationResult.metadata`` before the loop's mode and health)."""
    return {
        "flexjoint_version": __version__,
        "model": robot.name,
        "controller": gains.method,
        "design": gains.design,
        "lambda_J": gains.lambda_J,
        "scenario": {"name": scenario.name, "duration": scenario.duration, **scenario.events},
        "rate_hz": float(s.rate_hz),
        "substeps": int(s.substeps),
        "friction": bool(s.friction),
        "compensation": str(s.compensation),
        "observer_bandwidth_hz": float(s.observer_bandwidth_hz),
        "sensors": sensors.to_dict(),
        "torque_limits": bool(s.torque_limits),
        "torque_limit_Nm": limits_Nm(robot, s.torque_limits),
        "gravity_compensation": bool(s.gravity_compensation),
        "feedforward": bool(feedforward),
        # where the reference states came from: the exported C's fj_feedforward_step, or flexjoint's
        "feedforward_by": None if not feedforward else ("C" if getattr(compiled, "has_feedforward", False)
                                                        else "flexjoint"),
        "seed": int(s.seed),
        "controller_code": None if compiled is None else str(compiled.directory),
    }


def _compiled(controller: Any, robot: FlexibleJointRobot, gains: Gains, settings: SimulationSettings) -> Any:
    """The compiled controller of ``controller`` (a folder or a CompiledController), checked against the run."""
    from ..export import CompiledController, gains_hash

    c = controller if isinstance(controller, CompiledController) else CompiledController(controller)
    if c.n != robot.n:
        raise ValidationError("controller", f"C code for {robot.n} joints", f"code for {c.n} (FJ_N) from {c.directory}")
    if gains_hash(c.gains) != gains_hash(gains):
        raise ValidationError(
            "controller", "C code exported from the gains simulated", f"{c.directory}, made from other gains"
        )
    if not settings.gravity_compensation:
        raise ValidationError("gravity_compensation", "True with exported C code (it compensates g(q_d))", "False")
    if settings.observer:
        for name, want, got in (
            ("rate_hz", c.rate_hz, settings.rate_hz),
            ("observer_bandwidth_hz", c.observer_bandwidth_hz, settings.observer_bandwidth_hz),
        ):
            if float(got) != want:
                raise ValidationError(
                    name, f"{want:g} Hz, what the C code's friction observer was exported for ({c.directory})",
                    f"{got:g}",
                )  # fmt: skip
    return c
