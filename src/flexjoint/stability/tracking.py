"""What can be said about tracking: the paper's proof covers regulation only.

The Lyapunov function of Sec. IV (eq. 41) measures the distance to one equilibrium
``q_d``, with the gravity potential taken about it. Along a moving reference ``q_d(t)``
its rate gains terms in ``dq_d/dt`` of no sign, so the proof does not carry over, even
with the exact feed-forward (:mod:`flexjoint.runtime.feedforward`). What holds:

* With the exact feed-forward and the exact model, the error to the reference state obeys
  the regulator's closed loop, except for the difference of the rigid-body terms between
  the robot and the reference (gravity, and for a configuration-dependent body the inertia
  and Coriolis terms). For a plant with constant ``M``, no Coriolis terms and no gravity
  those vanish: the error dynamics *are* the regulator's linear closed loop, and its
  eigenvalues decide.
* In general flexjoint checks the error dynamics *linearised along the reference at frozen
  times* (:func:`along_reference`): at each sampled ``q_d(t_k)`` the loop linearised there
  must be stable, and the least damping is reported. This is necessary, not sufficient: a
  time-varying system whose frozen-time matrices are all stable can still diverge when the
  reference moves fast compared with the loop's decay. The simulation
  (``simulate --feedforward``) is the evidence for a given motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import FloatArray
from ..design.gains import Gains
from ..errors import ValidationError
from ..model.robot import FlexibleJointRobot
from .linear import closed_loop_eigenvalues

__all__ = ["AlongReference", "along_reference"]


@dataclass(frozen=True, eq=False)
class AlongReference:
    """The frozen-time check of a reference (module doc).

    Attributes
    ----------
    samples : int
        How many configurations of the reference were checked.
    max_real : float
        The largest real part of any eigenvalue over them [1/s] (negative: all stable).
    q_max_real : numpy.ndarray, shape (n,)
        Where it occurs [rad].
    least_damping : float
        The smallest damping ratio of any eigenvalue over them.
    linear_error_dynamics : bool
        Constant ``M``, no Coriolis terms and no gravity: the error dynamics are the regulator's
        linear closed loop exactly.
    """

    samples: int
    max_real: float
    q_max_real: FloatArray
    least_damping: float
    linear_error_dynamics: bool

    @property
    def stable_at_every_sample(self) -> bool:
        """Every frozen-time linearisation is stable."""
        return self.max_real < 0.0

    def sentences(self) -> list[str]:
        """What this says, and what it does not."""
        out = [
            f"along the reference ({self.samples} configurations): the loop linearised at each is "
            + ("stable" if self.stable_at_every_sample else "NOT stable")
            + f" (largest real part {self.max_real:.4g} 1/s at q = {np.round(self.q_max_real, 4).tolist()} rad; "
            f"least damping ratio {self.least_damping:.3f})",
        ]
        if self.linear_error_dynamics:
            out.append("the error dynamics are the regulator's linear closed loop (constant M, no Coriolis, no "
                       "gravity): these eigenvalues decide convergence")  # fmt: skip
        else:
            out.append(
                "tracking is not proved: the paper's Lyapunov proof covers regulation to a fixed q_d; the frozen-time "
                "check is necessary, not sufficient for a moving reference (docs/stability.md)"
            )
        return out

    def to_dict(self) -> dict[str, object]:
        """JSON content."""
        return {
            "samples": self.samples,
            "max_real_per_s": self.max_real,
            "q_max_real": [float(v) for v in self.q_max_real],
            "least_damping": self.least_damping,
            "stable_at_every_sample": self.stable_at_every_sample,
            "linear_error_dynamics": self.linear_error_dynamics,
            "proved": self.linear_error_dynamics and self.stable_at_every_sample,
        }


def along_reference(robot: FlexibleJointRobot, gains: Gains, q: object, *, samples: int = 50) -> AlongReference:
    """The frozen-time check at up to ``samples`` configurations of a reference ``q`` [rad], shape ``(N, n)``."""
    Q = np.asarray(q, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != robot.n or Q.shape[0] < 1 or not np.all(np.isfinite(Q)):
        raise ValidationError("q", f"finite configurations [rad] of shape (N, {robot.n})", f"shape {Q.shape}")
    if not (isinstance(samples, int) and samples >= 1):
        raise ValidationError("samples", "at least 1", repr(samples))
    rows = np.unique(np.linspace(0, Q.shape[0] - 1, min(samples, Q.shape[0])).round().astype(int))
    worst, where, zeta = -np.inf, Q[rows[0]], np.inf
    for k in rows:
        ev = closed_loop_eigenvalues(robot, gains, Q[k], gravity=True)
        if float(np.max(ev.real)) > worst:
            worst, where = float(np.max(ev.real)), Q[k]
        zeta = min(zeta, float(np.min(-ev.real / np.maximum(np.abs(ev), np.finfo(float).tiny))))
    held = robot.rigid_body.constant_dynamics()
    linear = held is not None and not np.any(held[1])
    return AlongReference(int(rows.size), worst, np.array(where), zeta, bool(linear))
