"""``alpha``, the Lipschitz constant of gravity (property E.3, eq. 12 in [LeTien2007]).

``||g(q1) - g(q2)|| <= alpha ||q1 - q2||``. On a box of joint ranges (convex), the
smallest such ``alpha`` is the largest spectral norm of the gravity Jacobian
``dg/dq`` over the box. Where the rigid body knows it in closed form
(:meth:`~flexjoint.model.rigid.RigidBody.exact_gravity_lipschitz`: ``max |a_i|`` for
:class:`~flexjoint.model.rigid.ConstantInertia`) that value is taken. Otherwise it is found by sampling the box (seeded,
uniform) and refining the best samples by a bounded local maximisation
(L-BFGS-B on ``-||dg/dq||_2``); the result says how it was found.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from .._checks import FloatArray, as_vector
from ..errors import ValidationError
from ..model.rigid import RigidBody

__all__ = ["LipschitzResult", "gravity_lipschitz"]


@dataclass(frozen=True)
class LipschitzResult:
    """``alpha`` [N m/rad] with where and how it was found.

    Attributes
    ----------
    alpha : float
        The Lipschitz constant of ``g`` (eq. 12) [N m/rad].
    q : numpy.ndarray or None, shape (n,)
        A configuration where ``||dg/dq||_2 = alpha`` [rad] (None when exact and attained everywhere).
    method : str
        ``"exact"``, ``"user"`` or ``"sampled+refined"``.
    samples : int
        Number of sampled configurations (0 when exact or given).
    """

    alpha: float
    q: FloatArray | None
    method: str
    samples: int = 0


def _spectral_norm(A: FloatArray) -> float:
    return float(np.linalg.norm(A, 2))


#: The sampled searches done, per rigid body (:func:`gravity_lipschitz`).
_FOUND: weakref.WeakKeyDictionary[RigidBody, dict[tuple[bytes, bytes, int, int, int], LipschitzResult]] = (
    weakref.WeakKeyDictionary()
)


def gravity_lipschitz(
    rigid_body: RigidBody,
    lower: object | None = None,
    upper: object | None = None,
    *,
    samples: int = 2000,
    refine: int = 5,
    seed: int = 0,
) -> LipschitzResult:
    """``alpha`` of eq. 12 over the joint ranges ``[lower, upper]`` [rad].

    Default ranges: the rigid body's :meth:`~flexjoint.model.rigid.RigidBody.joint_ranges`
    (its joint limits, ``[-pi, pi]`` where a joint has none).

    Parameters
    ----------
    rigid_body
        The link-side dynamics.
    lower, upper
        Joint range bounds [rad], shape ``(n,)``.
    samples
        Number of uniform random configurations.
    refine
        How many of the best samples start a local maximisation.
    seed
        Seed of the sampling.
    """
    n = rigid_body.n
    exact = rigid_body.exact_gravity_lipschitz()
    if exact is not None:
        return LipschitzResult(float(exact), np.zeros(n), "exact", 0)
    box_lo, box_hi = rigid_body.joint_ranges()  # the limits, [-pi, pi] where a joint has none
    lo = box_lo if lower is None else as_vector(lower, "lower", n)
    hi = box_hi if upper is None else as_vector(upper, "upper", n)
    if np.any(hi < lo):
        raise ValidationError("upper", "upper >= lower for every joint", f"{hi.tolist()} < {lo.tolist()}")
    if samples < 1:
        raise ValidationError("samples", "at least 1", str(samples))
    # the same search on the same rigid body (immutable) gives the same alpha: kept while the body lives
    key = (lo.tobytes(), hi.tobytes(), int(samples), int(refine), int(seed))
    try:
        cache = _FOUND.setdefault(rigid_body, {})
    except TypeError:  # a rigid body that cannot be weakly referenced or hashed: searched every time
        cache = {}
    if key not in cache:
        cache[key] = _sampled(rigid_body, lo, hi, samples, refine, seed)
    return cache[key]


def _sampled(rigid_body: RigidBody, lo: FloatArray, hi: FloatArray, samples: int, refine: int, seed: int
             ) -> LipschitzResult:  # fmt: skip
    """The sampled and refined search of :func:`gravity_lipschitz` over the box ``[lo, hi]``."""
    rng = np.random.default_rng(seed)
    Q = lo + (hi - lo) * rng.random((samples, rigid_body.n))
    jac = np.array([rigid_body.gravity_jacobian(q) for q in Q])
    norms = np.linalg.norm(jac, ord=2, axis=(1, 2))  # one batched SVD instead of one call per sample
    order = np.argsort(norms)[::-1][: max(refine, 1)]
    best_q, best = Q[order[0]].copy(), float(norms[order[0]])

    def neg(q: FloatArray) -> float:
        return -_spectral_norm(rigid_body.gravity_jacobian(q))

    for i in order[:refine]:
        res = scipy.optimize.minimize(neg, Q[i], method="L-BFGS-B", bounds=list(zip(lo, hi, strict=True)))
        if -res.fun > best:
            best, best_q = float(-res.fun), np.asarray(res.x, dtype=float)
    return LipschitzResult(best, best_q, "sampled+refined", samples)
