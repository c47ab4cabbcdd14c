"""The compiled loop of one run: packed for the kernel, run in any thread, its signals read back.

:func:`pack` turns a robot, the controller's matrix ``u_m = gain y + u0[k]`` and the run's inputs into the
kernel's arrays (:func:`~flexjoint.simulation.kernel.pack`); :class:`Loop` runs them
(:func:`~flexjoint.simulation.kernel.run_loop`) and names what comes out. The rigid body enters in one of
the modes of :func:`integration_mode` (docs/simulation.md).
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from typing import Any

import numpy as np

from .._checks import FloatArray
from .._modes import Integration
from .._progress import ProgressCallback, report
from ..errors import SimulationError, ValidationError
from ..model.robot import FlexibleJointRobot
from ..model.sensors import Sensors

__all__ = ["INTEGRATIONS", "SMOOTH_STEP", "Loop", "fastest_mode", "integration_mode", "kernel_mode", "pack",
           "smooth_steps", "state_name"]  # fmt: skip

INTEGRATIONS = tuple(Integration.names())
#: The largest ``|lambda| h`` of the plant's fastest mode in a smooth period's step [-]: a third of RK4's
#: stability bound on the imaginary axis (2.83), where a step's relative error on that mode is below 1 %
SMOOTH_STEP = 0.9


def fastest_mode(robot: FlexibleJointRobot, q: FloatArray) -> float:
    """The largest ``|lambda|`` [rad/s] of the plant linearised at rest at ``q`` [rad], shape ``(n,)``, with
    its command held (no controller, no friction, no gravity stiffness): eq. 4-6 with ``M(q)``, link
    coordinates."""
    n = robot.n
    Ji, Mi = np.linalg.inv(robot.J), np.linalg.inv(robot.mass_matrix(q))
    K, D = robot.K, robot.D
    A = np.zeros((4 * n, 4 * n))
    th, dth, ql, dq = (slice(i * n, (i + 1) * n) for i in range(4))
    A[th, dth] = A[ql, dq] = np.eye(n)
    A[dth, th], A[dth, dth], A[dth, ql], A[dth, dq] = -Ji @ K, -Ji @ D, Ji @ K, Ji @ D
    A[dq, th], A[dq, dth], A[dq, ql], A[dq, dq] = Mi @ K, Mi @ D, -Mi @ K, -Mi @ D
    return float(np.max(np.abs(np.linalg.eigvals(A))))


#: the last :func:`fastest_mode` values :func:`smooth_steps` computed: (the robot, weakly; the pose's bytes; the value)
_FASTEST: list[tuple[weakref.ref[FlexibleJointRobot], bytes, float]] = []


def _fastest_mode_kept(robot: FlexibleJointRobot, q: FloatArray) -> float:
    """:func:`fastest_mode`, computed once per robot and pose (a ``4n x 4n`` eigenvalue problem, a tenth of a
    millisecond: a run's preparation repeats it for each run of the same robot). The robot is immutable, and
    held weakly: the last 8 are kept while they live."""
    key = np.asarray(q, dtype=np.float64).tobytes()
    for ref, pose, value in _FASTEST:
        if ref() is robot and pose == key:
            return value
    value = fastest_mode(robot, q)
    _FASTEST[:] = [(weakref.ref(robot), key, value), *(e for e in _FASTEST[:7] if e[0]() is not None)]
    return value


def smooth_steps(robot: FlexibleJointRobot, q: FloatArray, dt: float, substeps: int,
                 smooth_substeps: int | None) -> int:  # fmt: skip
    """The RK4 steps of a smooth control period (no motor's friction switching: :func:`~flexjoint.simulation.
    kernel.run_loop`): ``smooth_substeps``, raised to what keeps ``|lambda| h`` of the plant's fastest mode at
    ``q`` [rad] within :data:`SMOOTH_STEP` (:func:`fastest_mode`), at most ``substeps``; ``substeps`` for
    ``smooth_substeps`` ``None``. ``dt`` [s] is the control period."""
    if smooth_substeps is None or smooth_substeps >= substeps:
        return int(substeps)
    need = int(np.ceil(_fastest_mode_kept(robot, q) * dt / SMOOTH_STEP))
    return int(min(substeps, max(smooth_substeps, need)))


def state_name(robot: FlexibleJointRobot, index: int) -> str:
    """The name of entry ``index`` of the plant state ``[theta_m, dtheta_m, q, dq]`` (motor or joint named)."""
    n = robot.n
    block, i = divmod(index, n)
    name = ("theta_m", "dtheta_m", "q", "dq")[block]
    return f"{name}[{robot.joints[i]}]" if block >= 2 else f"{name}[motor {i + 1}]"


def pack(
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
    friction_feedforward: FloatArray | None = None,
    smooth_substeps: int | None = None,
) -> Loop:
    """The compiled loop ``u_m = gain y + u0[k]`` from rest at ``q_start``, packed (:class:`Loop`).

    ``observer_bandwidth_hz`` 0 runs without the friction observer; ``controller`` is an external
    controller for the loop (:func:`~flexjoint.simulation.kernel.pack`); ``integration`` the mode and
    compiled rigid body of :func:`integration_mode` (default: the robot's default mode);
    ``friction_feedforward`` [N m], shape ``(N, n)``, the share of ``u0`` the observer leaves out;
    ``smooth_substeps`` the RK4 steps of a period in which no motor's friction switches (:func:`smooth_steps`;
    default ``None``: ``substeps`` in every period).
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
    mode, rigid = integration_mode(rb, None, held is not None) if integration is None else integration
    data = kernel.pack(
        T=robot.T, K=robot.K, D=robot.D, M_inv=M_inv, gravity_amplitude=a, motor_inertia=robot.motors.inertia,
        coulomb=fr.coulomb, viscous=fr.viscous, load=fr.load, torque_limit=limit, gain=gain,
        joint_torque_model=np.hstack([robot.T.T, robot.T.T @ robot.D @ np.linalg.inv(robot.K)]),
        u0=u0, tau_ext=tau_ext, torque_noise=noise, dt=dt, substeps=int(substeps),
        stick_velocity=float(fr.stick_velocity), friction=plant_friction,
        encoder_resolution=sensors.encoder_resolutions(n),
        derivative_filter_coefficient=sensors.filter_coefficient(dt),
        ideal_derivatives=sensors.derivative == "ideal", observer_bandwidth=2.0 * np.pi * observer_bandwidth_hz,
        rigid_body_per_period=mode == "per-period", controller=controller,
        rigid_body=None if rigid is None else (kernel.rigid_body_function(rigid.stage_address if mode == "exact"
                                                                          else rigid.address), kernel_mode(mode)),
        inertia_scale=1.0 if rigid is None else rigid.inertia_scale,
        gravity_scale=1.0 if rigid is None else rigid.gravity_scale, friction_feedforward=friction_feedforward,
        smooth_steps=smooth_steps(robot, q_start, dt, substeps, smooth_substeps),
    )  # fmt: skip
    return Loop(robot, x, data, dt, mode, plant_friction)


class Loop:
    """One packed run of the compiled loop (:func:`pack`): run it, in any thread, then read its signals.

    Runs of the compiled modes (``constant``, ``fast``, ``exact``) spend all their time in
    :func:`~flexjoint.simulation.kernel.run_loop`, which releases the GIL: a batch runs them in threads
    side by side (:func:`~flexjoint.simulation.simulate_batch`). A ``per-period`` run calls Python every control period.
    """

    def __init__(self, robot: FlexibleJointRobot, x: FloatArray, data: Any, dt: float, mode: str,
                 plant_friction: bool) -> None:  # fmt: skip
        self.robot, self.x, self.data, self.dt, self.mode = robot, x, data, dt, mode
        self._plant_friction = plant_friction

    @property
    def smooth_steps(self) -> int:
        """RK4 steps of a control period in which no motor's friction switches (:func:`smooth_steps`)."""
        from .layout import CF_SMOOTH_STEPS

        return int(self.data.CF[CF_SMOOTH_STEPS])

    @property
    def periods(self) -> int:
        """Control periods of the run."""
        return int(self.data.IN.shape[1])

    def run(
        self, progress: ProgressCallback | None = None, stage: str = "",
        before_period: Callable[[int, FloatArray], None] | None = None,
    ) -> dict[str, FloatArray]:  # fmt: skip
        """Run every period and return the plant's signals; ``progress`` gets the simulated seconds (unit
        ``"s"``, ``stage`` as given) once per simulated second of a run longer than one.

        ``before_period(k, x)`` is called before each period ``k`` with the plant's state ``x`` (``[theta_m,
        dtheta_m, q, dq]``, not to be changed): what acts on the plant from outside and depends on its state (a
        wrench at a frame, a wall) sets the period's external torque there (``data.IN``); the loop then runs
        one period per call.

        Raises
        ------
        SimulationError
            On divergence, with the time and the state that left first.
        """
        from . import kernel

        x, data, dt, N = self.x, self.data, self.dt, self.periods
        n = self.robot.n
        q, dq = x[2 * n : 3 * n], x[3 * n :]  # views: x is updated in place
        unused = (np.eye(n), np.zeros(n), np.zeros((n, n)))  # the rigid-body arguments of a held run
        per_period = self.mode == "per-period"
        period_terms = self.robot.rigid_body.period_terms
        # per period: the compiled entry point called directly (no dispatch, no wrapper: microseconds count here)
        loop = kernel.fast_entry(x, period_terms(q, dq), data) if per_period else kernel.run_loop
        # one simulated second per progress report; without a report, one call for the whole run (each call of the
        # compiled loop through numba's dispatcher types its arguments first: about 0.1 ms)
        chunk = max(1, round(1.0 / dt)) if progress is not None else N
        done = 0
        while done < N:
            stop = min(N, done + chunk)
            if before_period is not None:
                reached = done
                one = loop if per_period else kernel.fast_entry(x, unused, data)
                for k in range(done, stop):
                    before_period(k, x)
                    reached = one(x, k, k + 1, *(period_terms(q, dq) if per_period else unused), *data)
                    if reached <= k:
                        break
            elif not per_period:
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
                report(progress, done * dt, N * dt, "s", stage)
        if done < N:
            bad = int(np.flatnonzero(~np.isfinite(x) | (np.abs(x) > 1e8))[0])
            raise SimulationError(
                f"the simulation diverged at t = {done * dt:.4g} s: {state_name(self.robot, bad)} left the finite "
                f"range (|x| > 1e8); the closed loop is unstable or the controller rate too low for it",
                time=done * dt,
                state=state_name(self.robot, bad),
            )
        return self.signals()

    def signals(self) -> dict[str, FloatArray]:
        """The plant's signals of the run (:func:`~flexjoint.simulation.kernel.records` and those derived)."""
        from . import kernel

        robot = self.robot
        rec = kernel.records(self.data)
        Tt = np.ascontiguousarray(robot.T.T)  # numpy's product is faster with a contiguous right factor
        theta, dtheta = rec["theta_m"] @ Tt, rec["dtheta_m"] @ Tt
        signals = dict(rec)
        signals.update(
            {
                "theta": theta,
                "dtheta": dtheta,
                "tau": (theta - rec["q"]) @ np.ascontiguousarray(robot.K.T),
                "tau_ext": self.data.IN[kernel.IN_TAU_EXT].copy(),  # as the plant had it (an environment's too)
            }
        )
        if not self._plant_friction:
            signals["tau_fric_m"] = np.zeros((self.periods, robot.n))
        return signals


def kernel_mode(mode: str) -> int:
    """The kernel's ``CF_RIGID_BODY_MODE`` of a compiled integration mode."""
    from . import kernel

    return kernel.RB_COMPILED_EXACT if mode == "exact" else kernel.RB_COMPILED_PERIOD


def integration_mode(rb: Any, integration: str | None, constant: bool) -> tuple[str, Any]:
    """``(mode, compiled rigid body or None)`` for a run (the settings' ``integration``)."""
    if integration is not None:
        integration = str(Integration.parse(integration, "integration"))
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
