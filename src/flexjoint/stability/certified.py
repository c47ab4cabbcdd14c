"""A design certified by construction: the fastest bandwidth-rule design whose certificate holds.

Objective: maximise the decay rate ``min(-Re(eig))`` [1/s] of the closed loop
linearised at the design configuration (gravity included), subject to
``certify(...).certified`` with every condition's margin at least ``margin``.

Search space: the bandwidth rule of :mod:`flexjoint.design.state_feedback` with a
common speed factor ``s`` (each mode's poles at ``s`` times its locked natural
frequency), a common damping ratio ``zeta`` and the torque-shaping factor
``lambda_J`` as a fraction of ``min eig(K^-1 J)``. For each ``(lambda_J, zeta)`` a
geometric grid of ``s`` finds the fastest certified value, then bisection refines the
boundary. The result records what limited it: the condition that fails first
just beyond the optimum (or the search bound).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..design.gains import Gains
from ..design.state_feedback import design_configuration, design_mimo, design_siso
from ..design.torque_shaping import default_lambda_J
from ..errors import DesignError, FlexJointError
from ..model.robot import FlexibleJointRobot
from .certificate import Certificate, certify
from .lipschitz import LipschitzResult, gravity_lipschitz

__all__ = ["CertifiedDesign", "certified_design"]

_LAMBDA_FRACTIONS = (0.25, 0.5, 0.75, 1.0)
_DAMPINGS = (0.8, 1.0, 1.25, 1.6, 2.0)
_SPEEDS = tuple(np.geomspace(0.2, 5.0, 15))


@dataclass(frozen=True, eq=False)
class CertifiedDesign:
    """The chosen design, its certificate and what limited it."""

    gains: Gains
    certificate: Certificate
    speed: float
    damping: float
    lambda_J: float
    limited_by: str
    evaluated: int


def certified_design(
    robot: FlexibleJointRobot,
    *,
    method: str = "mimo",
    margin: float = 0.05,
    alpha: float | None = None,
    q: object | None = None,
) -> CertifiedDesign:
    """Search the fastest certified design (see module doc).

    Parameters
    ----------
    robot
        The plant.
    method
        ``"mimo"`` or ``"siso"`` (a SISO design can only be certified where its
        controller model equals the plant, i.e. on uncoupled robots).
    margin
        Smallest accepted margin of every condition (their meanings are in
        :mod:`flexjoint.stability.conditions`).
    alpha
        Lipschitz constant of gravity [N m/rad]; default computed once.
    q
        Design configuration [rad].

    Raises
    ------
    DesignError
        If no design in the search space is certified with that margin.
    """
    if method not in ("mimo", "siso"):
        raise DesignError("method", "'mimo' or 'siso'", repr(method))
    if not (np.isfinite(margin) and 0.0 <= margin < 1.0):
        raise DesignError("margin", "a margin in [0, 1)", repr(margin))
    # the design configuration: q, or each group's worst case (then the analysis is at rest at q = 0)
    qv = None if q is None and not robot.rigid_body.constant_inertia else design_configuration(robot, q)
    q_d = np.zeros(robot.n) if qv is None else qv
    lip = gravity_lipschitz(robot.rigid_body) if alpha is None else LipschitzResult(float(alpha), None, "user")
    fn = design_mimo if method == "mimo" else design_siso
    if method == "mimo":
        blocks = [(robot.block(robot.J, gi), g.stiffness) for gi, g in enumerate(robot.groups)]
    else:
        blocks = [(robot.J[i : i + 1, i : i + 1], robot.K[i : i + 1, i : i + 1]) for i in range(robot.n)]
    lam_max = default_lambda_J(blocks, fraction=1.0)
    f0 = [m.locked_hz for m in fn(robot, q=qv).modes]  # each mode's locked frequency, as designed
    evaluated = 0

    def evaluate(s: float, zeta: float, lam: float) -> tuple[Gains, Certificate] | None:
        nonlocal evaluated
        evaluated += 1
        try:
            g = fn(robot, bandwidth_hz=[s * f for f in f0], damping=zeta, lambda_J=lam, q=qv)
        except FlexJointError:
            return None
        return g, certify(robot, g, alpha=lip, q_d=q_d)

    def ok(c: Certificate) -> bool:
        return c.certified and min(x.margin for x in c.conditions) >= margin

    best: tuple[float, float, float, float, Gains, Certificate] | None = None
    for frac in _LAMBDA_FRACTIONS:
        lam = frac * lam_max
        for zeta in _DAMPINGS:
            last_ok: tuple[float, Gains, Certificate] | None = None
            first_bad: float | None = None
            for s in _SPEEDS:
                r = evaluate(float(s), zeta, lam)
                if r is not None and ok(r[1]):
                    last_ok = (float(s), r[0], r[1])
                elif last_ok is not None:
                    first_bad = float(s)
                    break
            if last_ok is None:
                continue
            if first_bad is not None:
                lo, hi = last_ok[0], first_bad
                for _ in range(6):
                    mid = float(np.sqrt(lo * hi))
                    r = evaluate(mid, zeta, lam)
                    if r is not None and ok(r[1]):
                        last_ok, lo = (mid, r[0], r[1]), mid
                    else:
                        hi = mid
            s_ok, g_ok, c_ok = last_ok
            key = (c_ok.decay_rate, min(x.margin for x in c_ok.conditions))
            if best is None or key > (best[0], best[1]):
                best = (key[0], key[1], s_ok, zeta, g_ok, c_ok)
    if best is None:
        raise DesignError(
            "certified design",
            f"a {method.upper()} design certified with margin >= {margin:g} in the search space",
            "none (try a smaller margin, or check the model: for SISO the proof needs an uncoupled robot)",
        )
    _, _, s_best, zeta_best, g_best, c_best = best
    beyond = evaluate(s_best * 1.05, zeta_best, g_best.lambda_J)
    if s_best >= _SPEEDS[-1] * 0.999:
        limited = f"the search bound (speed factor {s_best:.3g})"
    elif beyond is None:
        limited = "the design of the next faster candidate failed"
    else:
        worst = min(beyond[1].conditions, key=lambda c: c.margin)
        where = ", ".join(worst.group)
        limited = f"eq. {worst.equation}: {worst.name} [{where}] (margin {worst.margin:.3g} at 5 % faster)"
    design = dict(g_best.design)
    design.update({"certified": True, "speed_factor": s_best, "margin": margin, "limited_by": limited})
    g_best = replace(g_best, design=design)
    return CertifiedDesign(g_best, c_best, s_best, zeta_best, g_best.lambda_J, limited, evaluated)
