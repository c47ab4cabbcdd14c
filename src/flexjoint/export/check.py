"""Does the compiled C controller compute what the Python controller computes?

:func:`check_export` draws seeded random inputs and compares the exported functions,
compiled (:class:`~.compiled.CompiledController`), with
:class:`~flexjoint.runtime.StateFeedbackController` followed by the clip at the torque
limits:

* ``fj_set_reference`` against ``set_reference``: ``theta_d`` and ``u0``, at ``q_d`` uniform in
  the joint ranges;
* ``fj_motor_command`` against ``motor_command`` + clip, at that ``q_d``: half of the samples
  near the reference (the motor within 0.2 mrad of ``theta_d``, joint torques near
  ``g(q_d)``: commands inside the limits, where the law's arithmetic shows), half anywhere
  (most clipped);
* ``fj_set_reference_state`` against ``set_reference_state``, at random reference states;
* the non-finite contract: a NaN or infinity in any input gives a non-zero code, zeros from
  the command functions and an unchanged controller from the reference functions;
* for a folder exported with the collision observer, ``fj_collision_update`` against the Python observer
  (:func:`~.check_collision.check_collision_export`, as many calls);
* for a folder exported with the feed-forward, ``fj_feedforward_step`` and ``fj_motor_command`` along a smooth
  reference against ``reference_states`` and the Python controller
  (:func:`~.check_feedforward.check_feedforward_export`, as many periods).

The difference of a vector is ``max_i |c_i - p_i| / max_i |p_i|`` (relative to the largest
entry of the Python result).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .._checks import FloatArray
from ..design.gains import Gains
from ..model.robot import FlexibleJointRobot
from ..runtime.controller import StateFeedbackController
from .check_collision import CollisionExportCheck, check_collision_export
from .check_feedforward import FeedforwardExportCheck, check_feedforward_export
from .compiled import CompiledController

__all__ = ["ExportCheck", "check_export"]


@dataclass(frozen=True)
class ExportCheck:
    """The largest relative differences between the C and the Python controller (module doc).

    Attributes
    ----------
    samples : int
        Random inputs per function.
    set_reference, motor_command, set_reference_state : float
        Largest relative difference of ``[theta_d, u0]``, of ``u_m`` and of ``u0`` [-].
    clipped : float
        Share of the ``motor_command`` samples with a motor at its limit [-].
    nonfinite : bool
        The non-finite contract held for every input of every function.
    collision : CollisionExportCheck or None
        The collision observer's check, ``None`` for a folder without it.
    feedforward : FeedforwardExportCheck or None
        The feed-forward's check, ``None`` for a folder without it.
    """

    samples: int
    set_reference: float
    motor_command: float
    set_reference_state: float
    clipped: float
    nonfinite: bool
    collision: CollisionExportCheck | None = None
    feedforward: FeedforwardExportCheck | None = None

    def largest(self) -> float:
        """The largest of the three differences (and of the collision observer's estimate)."""
        return max(self.set_reference, self.motor_command, self.set_reference_state,
                   0.0 if self.collision is None else self.collision.estimate)  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """The fields, for JSON."""
        return asdict(self)


def _rel(c: FloatArray, p: FloatArray) -> float:
    scale = float(np.max(np.abs(p)))
    return float(np.max(np.abs(c - p))) / scale if scale > 0.0 else float(np.max(np.abs(c)))


def check_export(
    robot: FlexibleJointRobot, compiled: CompiledController, gains: Gains | None = None, *, samples: int = 10_000,
    seed: int = 0,
) -> ExportCheck:  # fmt: skip
    """Compare ``compiled`` with the Python controller for ``robot`` on ``samples`` seeded inputs (module doc).

    ``gains`` default the ones the code was made from.
    """
    g = compiled.gains if gains is None else gains
    n = robot.n
    py = StateFeedbackController(robot, g, q_d=np.zeros(n))
    limit = robot.motors.torque_limit
    T_inv = robot.transmission.T_inv
    lo, hi = robot.rigid_body.joint_ranges()
    rng = np.random.default_rng(seed)
    worst_ref = worst_cmd = worst_state = 0.0
    clipped = 0
    # link-side torques of the motors' size [N m]
    tau_scale = np.full(n, 10.0) if limit is None else np.abs(robot.T) @ limit * 0.5
    for k in range(samples):
        q_d = rng.uniform(lo, hi)
        py.set_reference(q_d)
        compiled.set_reference(q_d)
        worst_ref = max(worst_ref, _rel(np.r_[compiled.theta_d, compiled.u0], np.r_[py.theta_d, py.u0]))
        if k % 2 == 0:  # near the reference: the motor within 0.2 mrad, torques near gravity
            theta = py.theta_d + rng.uniform(-2e-4, 2e-4, n)
            dtheta = rng.uniform(-0.01, 0.01, n)
            tau = robot.rigid_body.gravity(q_d) + rng.uniform(-0.01, 0.01, n) * tau_scale
            dtau = rng.uniform(-0.1, 0.1, n) * tau_scale
        else:  # anywhere
            theta = rng.uniform(lo, hi)
            dtheta = rng.uniform(-3.0, 3.0, n)
            tau = rng.uniform(-1.0, 1.0, n) * tau_scale * 2.0
            dtau = rng.uniform(-100.0, 100.0, n) * tau_scale
        theta_m, dtheta_m = T_inv @ theta, T_inv @ dtheta
        want = py.motor_command(theta_m, dtheta_m, tau, dtau).copy()
        if limit is not None:
            clipped += int(np.any(np.abs(want) >= limit))
            want = np.clip(want, -limit, limit)
        _, got = compiled.motor_command(theta_m, dtheta_m, tau, dtau)
        worst_cmd = max(worst_cmd, _rel(got, want))
        state = [rng.uniform(lo, hi), rng.uniform(lo, hi), rng.uniform(-2.0, 2.0, n), rng.uniform(-20.0, 20.0, n),
                 rng.uniform(-1.0, 1.0, n) * tau_scale, rng.uniform(-10.0, 10.0, n) * tau_scale]  # fmt: skip
        py.set_reference_state(*state)
        compiled.set_reference_state(*state)
        worst_state = max(worst_state, _rel(compiled.u0, py.u0))
    collision = None if compiled.collision is None else check_collision_export(robot, compiled.collision,
                                                                               samples=samples, seed=seed)  # fmt: skip
    feedforward = (check_feedforward_export(robot, compiled, g, periods=samples, seed=seed)
                   if compiled.has_feedforward else None)  # fmt: skip
    return ExportCheck(samples, worst_ref, worst_cmd, worst_state, clipped / max(samples, 1), _nonfinite(compiled),
                       collision, feedforward)  # fmt: skip


def _nonfinite(c: CompiledController) -> bool:
    """Every input slot of every function, with NaN and +-inf: the codes, the zeros, the unchanged state."""
    n = c.n
    ok = True
    c.set_reference(np.full(n, 0.1))
    before = c._c.copy()
    c.observer_init()
    for bad in (np.nan, np.inf, -np.inf):
        for slot in range(4):
            ys = [np.full(n, 0.01) for _ in range(4)]
            ys[slot][n // 2] = bad
            for call in (c.motor_command, c.observer_command):
                observer_before = c._o.copy()
                rc, u = call(*ys)
                ok &= rc != 0 and bool(np.all(u == 0.0)) and bool(np.array_equal(c._o, observer_before))
        q = np.full(n, 0.2)
        q[0] = bad
        ok &= c.set_reference(q) != 0 and bool(np.array_equal(c._c, before))
        for slot in range(6):
            rows = [np.full(n, 0.2) for _ in range(6)]
            rows[slot][-1] = bad
            ok &= c.set_reference_state(*rows) != 0 and bool(np.array_equal(c._c, before))
    return bool(ok)
