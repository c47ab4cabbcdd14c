"""The sufficient conditions of the Lyapunov proof (Sec. IV of [LeTien2007]), re-derived.

All are evaluated on the closed loop in the paper's form (:mod:`.effective`), with the
robot's actual ``K`` and ``D`` (the paper notes that stability holds for any positive
definite ``D``), per joint group. ``P = W K_P`` and ``W = K (K + K_T)^-1``.

* eq. 48, symmetry: ``W B`` and ``W K_P`` must be symmetric, or ``V`` (eq. 41) is no
  energy function and the proof does not apply. Modal gains (eq. 29) with a matched
  controller model make them symmetric; diagonal gains running with the plant's full
  ``K`` on a coupled joint do not. (Diagonal gains running with their own diagonal
  model, as the SISO baseline does, give a diagonal ``W`` and can pass both; the
  certificate then reports the model mismatch, eq. 22/36, instead.)
* eq. 48 / 42, 43: ``W B > 0`` and ``P > 0``. With symmetric gains and the plant's model,
  ``W B = lambda_J K (K + K_T)^-1 K`` is congruent to ``(K + K_T)^-1``, so ``W B > 0`` is
  eq. 43 (``K + K_T > 0``); in general it is ``W B`` that the energy needs.
* eq. 44: ``K - alpha I > 0``.
* eq. 52: ``V_1`` positive definite. Its Hessian in ``(theta~, q~)`` is
  ``[[K + P, -K], [-K, K - alpha I]]`` (the printed off-diagonal sign is wrong); by the
  Schur complement this is eq. 54, ``alpha I < K (K + K_T + K_P)^-1 K_P`` (= ``K - K (K + P)^-1 K``),
  whose scalar form is eq. 45.
* eq. 60-64: ``-dV/dt`` positive definite in ``(dtheta, dq)``: with
  ``X = W (K_D + K_S + D)`` and ``Y = W (K_S + D) + D`` its matrix is
  ``[[sym(X), -Y/2], [-Y^T/2, D]]`` (eq. 61 writes ``K`` for ``K_i``). The Schur form is
  ``D > Y^T sym(X)^-1 Y / 4`` (eq. 63). For one joint this is eq. 46 *corrected*:
  ``k_D > (k k_S + 2 k d + d k_T)^2 / (4 d k (k + k_T)) - k_S - d``; eq. 46 as printed,
  ``(K_S K - K_T)^2 / (4 K D (K_T + K))``, adds a stiffness to a stiffness times a damping.

Margins. A positive definite condition reports the smallest eigenvalue of its
matrix after scaling the diagonal to one (``S~ = diag(S)^-1/2 S diag(S)^-1/2``): 1 for
a diagonal matrix, 0 on the boundary, negative when violated (or, with a
non-positive diagonal entry, that entry over the largest one). It does not depend on
units or on the scale of the gains. The gravity conditions (44, 54) report
``1 - alpha / alpha_max``: the fraction of the gravity headroom left (-1 when the
matrix has no positive headroom at all). Symmetry reports
1 when it holds within its tolerance, else minus the relative asymmetry, so that
-0.3 reads "30 % asymmetric".

A matrix with a non-finite entry (``K + K_T`` singular, so that ``W`` does not exist, or
gains that overflow it) fails its condition with margin -1 (:data:`NOT_FINITE_MARGIN`):
no condition is shown to hold on numbers that are not numbers, and the certificate
still names every condition.
"""

from __future__ import annotations

import enum
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from .._checks import FloatArray
from .effective import EffectiveLoop, inverse_or_nan

__all__ = [
    "HEADROOM_MEANING",
    "IMPEDANCE_KINDS",
    "NOT_FINITE_MARGIN",
    "PD_MEANING",
    "SYMMETRY_TOL",
    "Condition",
    "ConditionKind",
    "exactness_margin",
    "headroom",
    "iter_conditions",
    "matrix_conditions",
    "pd_margin",
    "siso_conditions",
]

#: Relative asymmetry ``||S - S^T||_F / ||S||_F`` accepted as symmetric.
SYMMETRY_TOL = 1e-8
#: The margin of a condition whose matrix has a non-finite entry (module doc): it fails.
NOT_FINITE_MARGIN = -1.0


class ConditionKind(str, enum.Enum):
    """Which condition of the proof a :class:`Condition` is: the certificate decides by kind, never by text."""

    #: eq. 22, 36: the controller runs with the plant's ``K, D, J`` (the paper's proof applies).
    MODEL_MATCH = "model_match"
    #: eq. 48: ``W B`` symmetric (the motor kinetic energy of ``V``).
    KINETIC_SYMMETRIC = "kinetic_symmetric"
    #: eq. 48: ``W K_P`` symmetric (the controller potential of ``V``).
    POTENTIAL_SYMMETRIC = "potential_symmetric"
    #: eq. 43, 48: ``W B > 0``.
    KINETIC_POSITIVE = "kinetic_positive"
    #: eq. 42, 48: ``W K_P > 0``.
    POTENTIAL_POSITIVE = "potential_positive"
    #: eq. 44: ``K > alpha I``.
    JOINT_STIFFNESS = "joint_stiffness"
    #: eq. 45, 52: the Hessian of ``V_1`` positive definite.
    V_POSITIVE = "v_positive"
    #: eq. 45, 53, 54: ``alpha I < K (K + K_T + K_P)^-1 K_P``.
    CONTROLLED_STIFFNESS = "controlled_stiffness"
    #: eq. 46, 60-64: ``-dV/dt`` positive definite.
    DAMPING = "damping"
    #: eq. 39: the controller's ``theta_d`` with the plant's ``K``.
    REST_POSITION = "rest_position"
    # the impedance laws' passivity conditions (:mod:`flexjoint.stability.impedance_certificate`)
    #: eq. 22: the torque feedback shapes the motor inertia to ``lambda_J K > 0`` (motor kinetic energy).
    SHAPED_INERTIA = "shaped_inertia"
    #: the controller potential's Hessian at the set point positive definite.
    IMPEDANCE_POTENTIAL = "impedance_potential"
    #: the controller's damping on the motor velocity positive definite.
    IMPEDANCE_DAMPING = "impedance_damping"
    #: the joints' own damping positive semi-definite (the plant dissipates).
    JOINT_DAMPING = "joint_damping"
    #: the loop as it runs, sampled with its filters, stable (spectral radius below 1).
    SAMPLED_LOOP = "sampled_loop"

    @property
    def of_impedance(self) -> bool:
        """True for the impedance laws' conditions (:data:`IMPEDANCE_KINDS`), False for the state-feedback proof's."""
        return self in IMPEDANCE_KINDS

    @property
    def is_symmetry(self) -> bool:
        """True for the two symmetry conditions of eq. 48 (without them ``V`` is no energy function)."""
        return self in (ConditionKind.KINETIC_SYMMETRIC, ConditionKind.POTENTIAL_SYMMETRIC)


#: The conditions of an impedance law's certificate (with :attr:`ConditionKind.JOINT_STIFFNESS`, shared).
IMPEDANCE_KINDS = frozenset(
    {ConditionKind.SHAPED_INERTIA, ConditionKind.IMPEDANCE_POTENTIAL, ConditionKind.IMPEDANCE_DAMPING,
     ConditionKind.JOINT_DAMPING, ConditionKind.SAMPLED_LOOP}
)  # fmt: skip


@dataclass(frozen=True)
class Condition:
    """One condition of the proof.

    Attributes
    ----------
    name : str
        What it says, in words.
    equation : str
        The paper's equation number(s).
    holds : bool
    margin : float
        Meaning given by ``meaning``; positive when it holds.
    meaning : str
    group : tuple of str
        The joints of the group it is about.
    kind : ConditionKind
        Which condition it is.
    """

    name: str
    equation: str
    holds: bool
    margin: float
    meaning: str
    group: tuple[str, ...]
    kind: ConditionKind


def _sym(S: FloatArray) -> FloatArray:
    return 0.5 * (S + S.T)


def pd_margin(S: FloatArray) -> float:
    """Smallest eigenvalue of the symmetric part of ``S`` after unit-diagonal scaling (see module doc);
    :data:`NOT_FINITE_MARGIN` when ``S`` or its scaled form has a non-finite entry.

    Examples
    --------
    >>> import numpy as np
    >>> round(pd_margin(np.diag([2.0, 3.0])), 9), pd_margin(np.array([[1.0, np.inf], [np.inf, 1.0]]))
    (1.0, -1.0)
    """
    with np.errstate(over="ignore", invalid="ignore"):
        S = _sym(np.asarray(S, dtype=float))
        if not np.all(np.isfinite(S)):
            return NOT_FINITE_MARGIN
        d = np.diag(S)
        if np.any(d <= 0.0):
            return float(np.min(d) / max(float(np.max(np.abs(d))), np.finfo(float).tiny))
        s = 1.0 / np.sqrt(d)
        scaled = S * s[:, None] * s[None, :]  # a subnormal diagonal overflows the scaling
    if not np.all(np.isfinite(scaled)):
        return NOT_FINITE_MARGIN
    try:
        return float(np.linalg.eigvalsh(scaled)[0])
    except np.linalg.LinAlgError:  # LAPACK did not converge: nothing is shown to hold
        return NOT_FINITE_MARGIN


def exactness_margin(deviation: float, tol: float) -> float:
    """Margin of an equality condition: 1 within ``tol``, else ``-deviation`` (relative);
    :data:`NOT_FINITE_MARGIN` for a deviation that is not a finite number."""
    if not np.isfinite(deviation):
        return NOT_FINITE_MARGIN
    return 1.0 if deviation <= tol else -float(deviation)


def _asymmetry(S: FloatArray) -> float:
    """``||S - S^T||_F / ||S||_F`` (0 for a zero matrix, NaN for a non-finite one)."""
    if not np.all(np.isfinite(S)):
        return float("nan")
    nrm = float(np.linalg.norm(S))
    return float(np.linalg.norm(S - S.T)) / nrm if nrm > 0 else 0.0


def headroom(alpha: float, S: FloatArray) -> tuple[float, float]:
    """``(alpha_max, 1 - alpha/alpha_max)`` with ``alpha_max = lambda_min(sym(S))``; ``(NaN,``
    :data:`NOT_FINITE_MARGIN` ``)`` for a non-finite ``S``."""
    if not np.all(np.isfinite(S)):
        return float("nan"), NOT_FINITE_MARGIN
    amax = float(np.linalg.eigvalsh(_sym(S))[0])
    if amax <= 0.0:
        return amax, -1.0  # no headroom at all: violated for any alpha >= 0
    return amax, 1.0 - alpha / amax


#: What a positive-definiteness margin means (:func:`pd_margin`).
PD_MEANING = "smallest eigenvalue after unit-diagonal scaling (1 decoupled, 0 boundary)"
#: What a gravity margin means (:func:`headroom`).
HEADROOM_MEANING = "1 - alpha / alpha_max: fraction of the gravity headroom left"
_SYM = "1 when symmetric (relative asymmetry <= 1e-8), else minus the relative asymmetry"


def matrix_conditions(
    loop: EffectiveLoop, alpha: float, indices: tuple[int, ...], joints: tuple[str, ...]
) -> list[Condition]:
    """Every condition for one group (the block ``indices`` of the effective loop)."""
    return list(iter_conditions(loop, alpha, indices, joints))


def iter_conditions(
    loop: EffectiveLoop, alpha: float, indices: tuple[int, ...], joints: tuple[str, ...]
) -> Iterator[Condition]:
    """The conditions of :func:`matrix_conditions`, one at a time in its order (the symmetry conditions, the
    cheapest, first): ``all(c.holds for c in ...)`` stops at the first that fails."""
    ix = np.ix_(indices, indices)
    K, D, B = loop.K[ix], loop.D[ix], loop.B[ix]
    K_P, K_D, K_T, K_S = loop.K_P[ix], loop.K_D[ix], loop.K_T[ix], loop.K_S[ix]
    k = len(indices)
    eye = np.eye(k)
    W = K @ inverse_or_nan(K + K_T)  # NaN where K + K_T is singular: the conditions with W fail
    WB, P = W @ B, W @ K_P
    single = k == 1

    def made(
        kind: ConditionKind,
        name: str,
        eq_single: str,
        eq_group: str,
        margin: float,
        meaning: str,
        holds: bool | None = None,
    ) -> Condition:
        ok = margin > 0.0 if holds is None else holds
        return Condition(name, eq_single if single else eq_group, bool(ok), float(margin), meaning, joints, kind)

    Kind = ConditionKind
    for kind, name, S in (
        (Kind.KINETIC_SYMMETRIC, "W B symmetric (motor kinetic energy)", WB),
        (Kind.POTENTIAL_SYMMETRIC, "W K_P symmetric (controller potential)", P),
    ):
        asym = _asymmetry(S)
        yield made(kind, name, "48", "48", exactness_margin(asym, SYMMETRY_TOL), _SYM, asym <= SYMMETRY_TOL)
    pd, head = PD_MEANING, HEADROOM_MEANING
    yield made(Kind.KINETIC_POSITIVE, "W B positive definite (motor kinetic energy)", "43", "43, 48", pd_margin(WB),
               pd)  # fmt: skip
    yield made(Kind.POTENTIAL_POSITIVE, "W K_P positive definite (controller potential)", "42", "48", pd_margin(P),
               pd)  # fmt: skip
    _, m44 = headroom(alpha, K)
    yield made(Kind.JOINT_STIFFNESS, "joint stiffness holds the robot against gravity, K > alpha I", "44", "44", m44,
               head)  # fmt: skip
    Ps = _sym(P)
    H_V = np.block([[K + Ps, -K], [-K, K - alpha * eye]])
    yield made(Kind.V_POSITIVE, "V positive definite (Hessian of V_1)", "45", "52", pd_margin(H_V), PD_MEANING)
    S54 = K - K @ inverse_or_nan(K + Ps) @ K  # = K (K + K_T + K_P)^-1 K_P for symmetric P
    _, m54 = headroom(alpha, S54)
    yield made(
        Kind.CONTROLLED_STIFFNESS,
        "controlled stiffness holds the robot, alpha I < K (K + K_T + K_P)^-1 K_P",
        "45",
        "53, 54",
        m54,
        HEADROOM_MEANING,
    )
    X = W @ (K_D + K_S + D)
    Y = W @ (K_S + D) + D
    H_dV = np.block([[_sym(X), -0.5 * Y], [-0.5 * Y.T, _sym(D)]])
    yield made(Kind.DAMPING, "-dV/dt positive definite (enough damping)", "46", "60-64", pd_margin(H_dV), PD_MEANING)


def siso_conditions(
    k: float, d: float, k_P: float, k_D: float, k_T: float, k_S: float, alpha: float
) -> dict[str, bool]:
    """The scalar conditions of one joint (eq. 42-46, 46 corrected), in physical units.

    Parameters are the joint's ``k`` [N m/rad], ``d`` [N m s/rad] and the gains
    ``k_P, k_T`` [N m/rad], ``k_D, k_S`` [N m s/rad] acting on the plant (``B = lambda_J k``
    positive is assumed), and ``alpha`` [N m/rad].
    """
    out = {"42": k_P > 0.0, "43": k + k_T > 0.0, "44": alpha < k}
    out["45"] = out["42"] and out["43"] and alpha < k * k_P / (k_P + k_T + k)
    if out["43"] and d > 0.0:
        bound = (k * k_S + 2.0 * k * d + d * k_T) ** 2 / (4.0 * d * k * (k + k_T)) - k_S - d
        out["46"] = k_D > bound
    else:
        out["46"] = False
    return out
