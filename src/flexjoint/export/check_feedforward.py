"""Does the exported feed-forward compute what :func:`~flexjoint.runtime.feedforward.reference_states` computes?

:func:`check_feedforward_export` runs a seeded smooth reference (each joint ``q_0 + a sin(w t + p)``, its
derivatives in closed form, around the middle of its range) through ``fj_feedforward_start`` and
``fj_feedforward_step`` at the export's rate, and compares, period by period, ``fj_motor_command`` after the step
with the Python controller given the same period's row of ``reference_states``
(:meth:`~flexjoint.runtime.StateFeedbackController.set_reference_state` and ``motor_command``), for measurements
near the reference (commands inside the limits, where the arithmetic shows). The difference is
``max_i |c_i - p_i| / max_i |p_i|``. It also checks the contract: a NaN or infinity in any input of either
function, or a step before a start, gives a non-zero code and leaves both structs unchanged.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .._checks import FloatArray
from ..design.gains import Gains
from ..model.robot import FlexibleJointRobot
from ..runtime.controller import StateFeedbackController
from ..runtime.feedforward import reference_states
from .compiled import CompiledController

__all__ = ["FEEDFORWARD_AGREEMENT", "FeedforwardExportCheck", "check_feedforward_export"]

#: The largest relative difference of ``u_m`` between the C feed-forward and the Python one that passes
FEEDFORWARD_AGREEMENT = 1e-10


@dataclass(frozen=True)
class FeedforwardExportCheck:
    """What :func:`check_feedforward_export` found.

    Attributes
    ----------
    periods : int
        Control periods of the reference.
    motor_command : float
        Largest relative difference of ``u_m`` after ``fj_feedforward_step`` [-].
    nonfinite : bool
        The contract held for every input slot (and for a step before a start).
    """

    periods: int
    motor_command: float
    nonfinite: bool

    def passed(self, agreement: float = FEEDFORWARD_AGREEMENT) -> bool:
        """Within ``agreement`` [-] and the contract held.

        Parameters
        ----------
        agreement
            The largest relative difference that passes.
        """
        return self.nonfinite and self.motor_command <= agreement

    def to_dict(self) -> dict[str, Any]:
        """The fields, for JSON."""
        return asdict(self)


def smooth_reference(robot: FlexibleJointRobot, t: FloatArray, seed: int = 0) -> FloatArray:
    """``q_d`` and its first three derivatives at ``t`` [s], shape ``(4, N, n)``: per joint ``q_0 + a sin(w t + p)``
    with ``q_0`` in the middle half of its range, ``a`` 0.2 rad (at most a quarter of the range), ``w / 2 pi`` in
    0.3-1.5 Hz (seeded)."""
    lo, hi = robot.rigid_body.joint_ranges()
    rng = np.random.default_rng(seed)
    n = robot.n
    q0 = lo + (hi - lo) * rng.uniform(0.25, 0.75, n)
    a = np.minimum(0.2, 0.25 * (hi - lo))
    w, p = 2.0 * np.pi * rng.uniform(0.3, 1.5, n), rng.uniform(0.0, 2.0 * np.pi, n)
    x = np.outer(t, w) + p
    return np.stack([q0 + a * np.sin(x), a * w * np.cos(x), -a * w**2 * np.sin(x), -a * w**3 * np.cos(x)])


def check_feedforward_export(
    robot: FlexibleJointRobot, compiled: CompiledController, gains: Gains | None = None, *, periods: int = 2000,
    seed: int = 0,
) -> FeedforwardExportCheck:  # fmt: skip
    """Compare the exported feed-forward with the Python one over ``periods`` control periods (module doc).

    Parameters
    ----------
    robot
        The robot the code was made for.
    compiled
        The compiled folder, exported with the feed-forward.
    gains
        Default the ones the code was made from.
    periods
        Control periods of the reference.
    seed
        Of the reference and of the measurements.
    """
    g = compiled.gains if gains is None else gains
    n = robot.n
    t = np.arange(max(int(periods), 2)) / compiled.rate_hz
    D = smooth_reference(robot, t, seed)
    states = reference_states(robot, t, D, model=g.controller_model(robot.K, robot.D, robot.J),
                              friction=robot.friction)  # the C's default: the friction feed-forward on
    py = StateFeedbackController(robot, g, q_d=np.zeros(n))
    rng = np.random.default_rng(seed + 1)
    tau_scale = np.maximum(np.abs(states.tau_d).max(axis=0), 1.0)
    worst = 0.0
    assert states.u_friction_m is not None
    friction = states.u_friction_m
    compiled.feedforward_start(*(D[i][0] for i in range(4)))
    for k in range(t.size):
        compiled.feedforward_step(*(D[i][k] for i in range(4)))
        py.set_reference_state(states.q_d[k], states.theta_d[k], states.dtheta_d[k], states.ddtheta_d[k],
                               states.tau_d[k], states.dtau_d[k], friction_m=friction[k])  # fmt: skip
        y = (states.theta_m_d[k] + rng.uniform(-2e-5, 2e-5, n), states.dtheta_m_d[k] + rng.uniform(-1e-3, 1e-3, n),
             states.tau_d[k] + 1e-3 * tau_scale * rng.uniform(-1, 1, n),
             states.dtau_d[k] + 1e-2 * tau_scale * rng.uniform(-1, 1, n))  # fmt: skip
        want = py.motor_command(*y).copy()
        _, got = compiled.motor_command(*y)
        scale = float(np.max(np.abs(want)))
        worst = max(worst, float(np.max(np.abs(got - want))) / scale if scale > 0.0 else float(np.max(np.abs(got))))
    return FeedforwardExportCheck(int(t.size), worst, _nonfinite(compiled, D[:, 0]))


def _nonfinite(c: CompiledController, row: FloatArray) -> bool:
    """Every input slot of start and step with NaN and +-inf, and a step before a start: a non-zero code and both
    structs unchanged."""
    ok = True
    c.feedforward_start(*row)
    c.feedforward_step(*row)
    ff, ctrl = c.feedforward_state, c.controller_state
    for bad in (np.nan, np.inf, -np.inf):
        for slot in range(4):
            rows = [np.array(r, dtype=float) for r in row]
            rows[slot][-1] = bad
            for call in (c.feedforward_start, c.feedforward_step):
                ok &= call(*rows) != 0
                ok &= bool(np.array_equal(c.feedforward_state, ff) and np.array_equal(c.controller_state, ctrl))
    c._f[:] = 0.0  # a struct never started (zeroed memory)
    zeroed = c.feedforward_state
    ok &= c.feedforward_step(*row) != 0
    ok &= bool(np.array_equal(c.feedforward_state, zeroed) and np.array_equal(c.controller_state, ctrl))
    return bool(ok)
