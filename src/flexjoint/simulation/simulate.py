"""Closed-loop simulation as the controller runs on the robot.

The plant is continuous (eq. 4-6 with friction eq. 14, motor side in motor
coordinates, link side through the rigid-body model); the controller is sampled at
``rate_hz`` (default 3 kHz) and its command held between samples (zero-order
hold). How the run is made besides the robot, the controller and the scenario is one
:class:`~flexjoint.simulation.settings.SimulationSettings` (keyword options build it). Per sample
the controller sees what the robot measures:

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

from pathlib import Path
from typing import Any

import numpy as np

from .._checks import FloatArray
from .._progress import ProgressCallback
from .._version import __version__
from ..design.cartesian_impedance import CartesianImpedanceGains
from ..design.gains import Gains
from ..design.impedance import ImpedanceGains
from ..errors import ValidationError
from ..model.robot import FlexibleJointRobot
from ..model.sensors import Sensors as Sensors
from .batch import ERRORS as ERRORS
from .batch import simulate_batch
from .loop import INTEGRATIONS as INTEGRATIONS
from .loop import kernel_mode as kernel_mode
from .loop import pack
from .prepare import limits_Nm, prepare
from .result import SIGNALS, SimulationResult
from .scenario import Scenario
from .settings import BYTES_PER_PERIOD_AND_JOINT as BYTES_PER_PERIOD_AND_JOINT
from .settings import COMPENSATIONS, DEFAULT_COMPENSATION, SimulationSettings, check_simulation_options, with_options
from .settings import MAX_RATE_HZ as MAX_RATE_HZ
from .settings import MAX_SUBSTEPS as MAX_SUBSTEPS

__all__ = ["COMPENSATIONS", "DEFAULT_COMPENSATION", "SimulationSettings", "check_simulation_options", "simulate",
           "simulate_batch", "simulate_open_loop"]  # fmt: skip


def simulate(
    robot: FlexibleJointRobot,
    gains: Gains | ImpedanceGains | CartesianImpedanceGains,
    scenario: Scenario,
    settings: SimulationSettings | None = None,
    *,
    feedforward: bool = False,
    controller: Any = None,
    progress: ProgressCallback | None = None,
    **options: Any,
) -> SimulationResult:
    """Simulate the robot under the sampled controller (see module doc).

    Parameters
    ----------
    robot, gains, scenario
        Plant, controller and what to do. ``gains`` may be an impedance controller
        (:class:`~flexjoint.design.impedance.ImpedanceGains`): it holds its own set point (the scenario's
        external torques act on the links), its law called from the loop every period
        (:mod:`~flexjoint.simulation.interaction`).
    settings
        How the run is made (:class:`~flexjoint.simulation.settings.SimulationSettings`: rate, substeps,
        friction and its compensation, observer bandwidth, sensors, torque limits, gravity compensation,
        seed, integration, size bound); default its defaults.
    feedforward
        Track the scenario's smooth reference (``scenario.reference``) with the feed-forward of
        :mod:`flexjoint.runtime.feedforward` (:meth:`StateFeedbackController.tracking_offsets`);
        without it, the regulator follows ``q_d`` as it moves.
    controller
        Software in the loop: a folder written by :func:`~flexjoint.export.export_c` (or its
        :class:`~flexjoint.export.CompiledController`), compiled with the system C compiler; its
        ``fj_set_reference`` (``fj_set_reference_state`` with ``feedforward``) and
        ``fj_motor_command`` (``fj_observer_command`` with the observer) run in place of the Python
        controller, called from the compiled loop. It must be made from ``gains``, and for the
        observer for this ``rate_hz`` and ``observer_bandwidth_hz``. For an impedance controller: a
        folder written by :func:`~flexjoint.export.impedance.export_impedance_c` (or its
        :class:`~flexjoint.export.CompiledImpedance`), whose ``fj_impedance_command``
        (``fj_impedance_observer_command``) runs in place of the Python law.
    progress
        Called with a :class:`~flexjoint._progress.ProgressEvent` (simulated seconds, unit ``"s"``) after
        every simulated second of runs longer than one second.
    **options
        Fields of the settings (``rate_hz=``, ``seed=``, ``compensation=``, ...), replacing those of
        ``settings``: ``simulate(robot, gains, sc, seed=3)`` is ``simulate(robot, gains, sc,
        SimulationSettings(seed=3))``, bit for bit.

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
    ValidationError
        For a bad setting (named), a scenario of another robot or too long, or a C controller that
        does not fit the run.

    Examples
    --------
    >>> import flexjoint as fj
    >>> robot = fj.load_model("testbed-45")
    >>> run = fj.simulate(robot, fj.design_mimo(robot), fj.step(robot))  # 3 kHz loop, sensors, friction, observer
    >>> run.q.shape, float(run.t[-1])  # one row per control period over 1 s [s]
    ((3001, 2), 1.0)
    >>> [round(float(q), 4) for q in run.q[-1]]  # link positions at the end [rad]: the 0.02 rad step reached
    [0.02, 0.02]
    >>> run.metadata["health"]  # nothing that looks unstable
    []
    """
    s = with_options(settings, options, "simulate")
    if isinstance(gains, (ImpedanceGains, CartesianImpedanceGains)):
        from .interaction import prepare_impedance

        if feedforward:
            raise ValidationError("gains", "state-feedback gains with feedforward", "an impedance controller")
        return prepare_impedance(robot, gains, scenario, s, controller).run(progress)
    if controller is not None:
        from ..export import CompiledImpedance
        from ..export.impedance import MANIFEST

        if isinstance(controller, CompiledImpedance) or (Path(str(controller)) / MANIFEST).is_file():
            raise ValidationError("controller", "the C code of state-feedback gains (fj_controller.c) with gains",
                                  "an impedance controller's (fj_impedance.c)")  # fmt: skip
    return prepare(robot, gains, scenario, s, feedforward=feedforward, controller=controller).run(progress)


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
    sens = (robot.sensors if sensors is None else sensors).check(n=robot.n, joints=robot.joints)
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
    signals = pack(
        robot, np.zeros((n, 4 * n)), u, ext, np.zeros(n), dt, substeps=substeps, sensors=sens,
        friction=friction, observer_bandwidth_hz=0.0, torque_limits=torque_limits, seed=seed,
    ).run()  # fmt: skip
    signals["q_d"] = np.zeros((N, n))
    signals["theta_d"] = np.zeros((N, n))
    metadata = {
        "flexjoint_version": __version__, "model": robot.name, "controller": "open loop",
        "rate_hz": float(rate_hz), "substeps": int(substeps), "friction": bool(friction),
        "sensors": sens.to_dict(), "torque_limits": bool(torque_limits),
        "torque_limit_Nm": limits_Nm(robot, torque_limits), "seed": int(seed),
    }  # fmt: skip
    t: FloatArray = np.arange(N, dtype=np.float64) * dt
    return SimulationResult(t, {k: signals[k] for k in SIGNALS if k in signals}, robot.joints, metadata)
