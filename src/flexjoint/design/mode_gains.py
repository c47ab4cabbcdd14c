"""Full state feedback for one decoupled mode (eq. 25 and 27 in [LeTien2007]).

After torque feedback (eq. 22) and the modal transformation (eq. 24, 26) each mode
is a normalised two-mass system (eq. 25), with ``e = theta - q``::

    w = lambda_J thdd + e + lambda_D de          (motor side)
    e + lambda_D de = m qdd                      (link side)

``m = M_Q,j`` [s^2] is the mode's modal inertia, ``lambda_J`` [s^2] the shaped motor
inertia, ``lambda_D`` [s] the modal damping. Its controller (eq. 27) is::

    w = k_P (theta_d - theta) - k_D dtheta - k_T e - k_S de

with ``k_P``, ``k_T`` [-] and ``k_D``, ``k_S`` [s]. Eliminating ``q`` gives the
closed-loop characteristic polynomial, derived here (it is not printed in the paper)::

    (lambda_J s^2 + k_D s + k_P)(m s^2 + lambda_D s + 1) + m s^2 ((1 + k_T) + (lambda_D + k_S) s)

    = lambda_J m s^4 + (lambda_J lambda_D + m (k_D + lambda_D + k_S)) s^3
      + (lambda_J + k_D lambda_D + m (k_P + 1 + k_T)) s^2 + (k_D + k_P lambda_D) s + k_P

It is linear in the gains and triangular in them (``k_P`` from ``s^0``, then ``k_D``,
``k_T``, ``k_S``), so any four poles, repeated or complex, are placed in closed form
(:func:`place_mode`) without an iterative placer. The mode is controllable for every
``m > 0`` and ``lambda_J > 0``: an uncontrollable pole would be a common root of
``m s^2 + lambda_D s + 1`` and ``lambda_D s + 1``, and there is none.
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from .._checks import FloatArray
from ..errors import ControllabilityError, DesignError

__all__ = [
    "ModeGains",
    "bandwidth_poles",
    "check_poles",
    "lqr_mode",
    "mode_characteristic",
    "mode_poles",
    "mode_state_space",
    "place_mode",
]

ComplexArray = NDArray[np.complex128]
T = TypeVar("T")

#: The 24 one-to-one pairings of four poles, one per row.
_PAIRINGS = np.array(list(itertools.permutations(range(4))))


@dataclass(frozen=True)
class ModeGains:
    """The four gains of one mode (eq. 27): ``k_P``, ``k_T`` [-], ``k_D``, ``k_S`` [s]."""

    k_P: float
    k_D: float
    k_T: float
    k_S: float

    def as_array(self) -> FloatArray:
        """``[k_P, k_D, k_T, k_S]``, shape ``(4,)``."""
        return np.array([self.k_P, self.k_D, self.k_T, self.k_S])

    def state_feedback(self) -> FloatArray:
        """The row ``F`` of ``w = -F [theta, dtheta, q, dq]`` (with ``theta_d = 0``), shape ``(4,)``."""
        return np.array([self.k_P + self.k_T, self.k_D + self.k_S, -self.k_T, -self.k_S])

    @classmethod
    def from_state_feedback(cls, F: FloatArray) -> ModeGains:
        """Inverse of :meth:`state_feedback`."""
        k_T, k_S = -float(F[2]), -float(F[3])
        return cls(float(F[0]) - k_T, float(F[1]) - k_S, k_T, k_S)


#: The largest pole magnitude a design accepts [rad/s]: a million hertz, beyond any controller's rate
MAX_POLE = 2.0 * np.pi * 1e6
#: The largest damping ratio of the bandwidth rule [-] (its poles spread by 4 zeta^2)
MAX_DAMPING_RATIO = 100.0
#: Earlier name of :data:`MAX_DAMPING_RATIO`.
MAX_DAMPING = MAX_DAMPING_RATIO


def _check_mode(m: float, lambda_J: float, where: str) -> None:
    if not (np.isfinite(lambda_J) and lambda_J > 0.0):
        raise DesignError("lambda_J", "a positive shaped inertia lambda_J [s^2]", f"{lambda_J!r}")
    if not (np.isfinite(m) and m > 0.0):
        raise ControllabilityError(
            where, "a controllable mode (positive finite modal inertia M_Q [s^2])", f"M_Q = {m!r}"
        )


def mode_state_space(m: float, lambda_J: float, lambda_D: float) -> tuple[FloatArray, FloatArray]:
    """``A`` (4, 4) and ``B`` (4, 1) of one mode, state ``[theta, dtheta, q, dq]``, input ``w`` (eq. 25)."""
    _check_mode(m, lambda_J, "mode")
    a, d = 1.0 / lambda_J, lambda_D
    A = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-a, -a * d, a, a * d],
            [0.0, 0.0, 0.0, 1.0],
            [1.0 / m, d / m, -1.0 / m, -d / m],
        ]
    )
    B = np.array([[0.0], [a], [0.0], [0.0]])
    return A, B


def mode_characteristic(m: float, lambda_J: float, lambda_D: float, g: ModeGains) -> FloatArray:
    """Monic closed-loop characteristic polynomial of one mode, coefficients ``[1, c3, c2, c1, c0]``."""
    d = lambda_D
    c = np.array(
        [
            lambda_J * m,
            lambda_J * d + m * (g.k_D + d + g.k_S),
            lambda_J + g.k_D * d + m * (g.k_P + 1.0 + g.k_T),
            g.k_D + g.k_P * d,
            g.k_P,
        ]
    )
    return c / c[0]


def mode_poles(m: float, lambda_J: float, lambda_D: float, g: ModeGains) -> ComplexArray:
    """Closed-loop poles [rad/s] of one mode under its gains, shape ``(4,)``, sorted.

    Raises
    ------
    DesignError
        When the characteristic polynomial has a coefficient beyond the float range (numbers that
        overflow it: ``np.roots`` would stop on it).
    """
    with np.errstate(over="ignore", invalid="ignore"):
        c = mode_characteristic(m, lambda_J, lambda_D, g)
    if not np.all(np.isfinite(c)):
        raise DesignError(
            "mode", "gains and a mode whose characteristic polynomial has finite coefficients",
            f"{[float(v) for v in c]} (M_Q = {m:.3g} s^2, lambda_J = {lambda_J:.3g} s^2, lambda_D = {lambda_D:.3g} s)",
        )  # fmt: skip
    return np.sort_complex(np.roots(c).astype(complex))


def check_poles(poles: Sequence[complex] | ComplexArray, where: str = "poles") -> ComplexArray:
    """Validate four poles of a mode: finite, strictly stable, closed under conjugation.

    Raises
    ------
    DesignError
        With the mode named in ``where``.
    """
    try:
        p = np.asarray(poles, dtype=complex).ravel()
    except (TypeError, ValueError):
        raise DesignError(where, "four poles (complex numbers)", repr(poles)) from None
    if p.shape != (4,):
        raise DesignError(where, "exactly four poles per mode", f"{p.size}")
    if not np.all(np.isfinite(p)):
        raise DesignError(where, "finite poles", str(p.tolist()))
    if np.max(np.abs(p)) > MAX_POLE:
        raise DesignError(where, f"poles within {MAX_POLE:.3g} rad/s of the origin (beyond any controller's rate)",
                          f"{p[int(np.argmax(np.abs(p)))]:.6g}")  # fmt: skip
    if np.any(p.real >= 0.0):
        bad = p[p.real >= 0.0][0]
        raise DesignError(where, "poles with negative real part", f"{bad:.6g}")
    scale = max(float(np.max(np.abs(p))), 1.0)
    # closed under conjugation: some one-to-one pairing of the poles with their conjugates
    # (sorting both would mispair a near-conjugate pair whose real parts differ by rounding)
    cost = np.abs(p[:, None] - np.conj(p)[None, :])
    if np.min(np.max(cost[np.arange(4), _PAIRINGS], axis=1)) > 1e-9 * scale:
        raise DesignError(where, "complex poles in conjugate pairs", str(np.round(p, 6).tolist()))
    return p


def place_mode(m: float, lambda_J: float, lambda_D: float, poles: Sequence[complex] | ComplexArray) -> ModeGains:
    """Gains of one mode that place its four closed-loop poles, in closed form.

    Parameters
    ----------
    m
        Modal inertia ``M_Q,j`` [s^2], positive.
    lambda_J
        Shaped motor inertia [s^2], positive.
    lambda_D
        Modal damping [s], non-negative.
    poles
        Four poles [rad/s] with negative real parts, complex ones in conjugate pairs;
        repeated poles are allowed.

    Returns
    -------
    ModeGains
        ``k_P, k_D, k_T, k_S`` of eq. 27.
    """
    _check_mode(m, lambda_J, "mode")
    p = check_poles(poles)
    c3, c2, c1, c0 = np.real(np.poly(p))[1:]
    d, lm = lambda_D, lambda_J * m
    k_P = lm * c0
    k_D = lm * c1 - k_P * d
    k_T = (lm * c2 - lambda_J - k_D * d) / m - k_P - 1.0
    k_S = (lm * c3 - lambda_J * d) / m - k_D - d
    return ModeGains(float(k_P), float(k_D), float(k_T), float(k_S))


def deprecated_damping(damping_ratio: T | None, damping: T | None, where: str) -> T | None:
    """``damping_ratio``, or the value given under its deprecated name ``damping`` (with a warning).

    ``damping`` names the joint damping matrix ``D`` elsewhere; the damping ratio ``zeta`` of a
    design is ``damping_ratio``. ``where`` names the function for the warning.

    Raises
    ------
    DesignError
        When both are given.
    """
    if damping is None:
        return damping_ratio
    if damping_ratio is not None:
        raise DesignError("damping_ratio", "one value (damping is its deprecated name)", "damping_ratio and damping")
    warnings.warn(
        f"{where}: the keyword 'damping' is deprecated, use 'damping_ratio'", DeprecationWarning, stacklevel=3
    )
    return damping


def bandwidth_poles(
    bandwidth_hz: float, damping_ratio: float | None = None, *, damping: float | None = None
) -> ComplexArray:
    """The four poles of the bandwidth rule: a double pole pair at ``omega = 2 pi f``.

    Both pairs sit at natural frequency ``omega`` [rad/s] with damping ratio ``zeta``
    (``damping_ratio`` [-]; ``damping`` is its deprecated name):
    ``-zeta omega +- j omega sqrt(1 - zeta^2)`` for ``zeta < 1``; for ``zeta >= 1`` the
    real pair ``-omega (zeta +- sqrt(zeta^2 - 1))``, twice.
    """
    zeta = deprecated_damping(damping_ratio, damping, "bandwidth_poles")
    if not (np.isfinite(bandwidth_hz) and bandwidth_hz > 0.0):
        raise DesignError("bandwidth_hz", "a positive bandwidth [Hz]", f"{bandwidth_hz!r}")
    if bandwidth_hz > MAX_POLE / (2.0 * np.pi):
        raise DesignError("bandwidth_hz", f"a bandwidth up to {MAX_POLE / (2.0 * np.pi):.3g} Hz (beyond any "
                          "controller's rate)", f"{bandwidth_hz!r}")  # fmt: skip
    if zeta is None or not (np.isfinite(zeta) and zeta > 0.0):
        raise DesignError("damping_ratio", "a positive damping ratio", f"{zeta!r}")
    if zeta > MAX_DAMPING_RATIO:
        raise DesignError("damping_ratio", f"a damping ratio up to {MAX_DAMPING_RATIO:g}", f"{zeta!r}")
    w = 2.0 * np.pi * bandwidth_hz
    if zeta < 1.0:
        pair = [complex(-zeta * w, w * np.sqrt(1 - zeta**2)), complex(-zeta * w, -w * np.sqrt(1 - zeta**2))]
    else:
        r = np.sqrt(zeta**2 - 1.0)
        pair = [complex(-w * (zeta + r)), complex(-w * (zeta - r))]
    return np.array(pair + pair, dtype=complex)


def lqr_mode(m: float, lambda_J: float, lambda_D: float, state_weight: FloatArray, input_weight: float) -> ModeGains:
    """LQR gains of one mode (python-control's ``lqr`` on eq. 25).

    Minimises ``int (z^T Q z + R w^2) dt`` for the modal state ``z = [theta, dtheta, q, dq]``.
    Modal coordinates are normalised by the stiffness (``K = Q Q^T``), so one set of
    weights means the same for every mode.

    Parameters
    ----------
    state_weight
        ``Q``, shape ``(4,)`` (diagonal) or ``(4, 4)``, symmetric positive semidefinite.
    input_weight
        ``R`` > 0.
    """
    import control

    A, B = mode_state_space(m, lambda_J, lambda_D)
    Qw = np.asarray(state_weight, dtype=float)
    if Qw.shape == (4,):
        Qw = np.diag(Qw)
    if Qw.shape != (4, 4) or not np.all(np.isfinite(Qw)):
        raise DesignError("lqr.Q", "4 weights or a 4x4 matrix, finite", f"shape {Qw.shape}")
    if np.linalg.eigvalsh(0.5 * (Qw + Qw.T))[0] < -1e-12 * max(1.0, float(np.max(np.abs(Qw)))):
        raise DesignError("lqr.Q", "a positive semidefinite weight", "a negative eigenvalue")
    if not (np.isfinite(input_weight) and input_weight > 0.0):
        raise DesignError("lqr.R", "a positive input weight", f"{input_weight!r}")
    try:
        F, _, _ = control.lqr(A, B, Qw, np.array([[input_weight]]))
    except (np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:  # the Riccati solver gives up
        raise DesignError(
            "lqr", "weights Q, R whose Riccati equation has a stabilising solution",
            f"Q = {np.diag(Qw).tolist()}, R = {input_weight:.3g} ({' '.join(str(exc).split())})",
        ) from None  # fmt: skip
    F = np.asarray(F, dtype=float).ravel()
    if not np.all(np.isfinite(F)):
        raise DesignError("lqr", "weights Q, R that give finite gains",
                          f"Q = {np.diag(Qw).tolist()}, R = {input_weight:.3g}")  # fmt: skip
    return ModeGains.from_state_feedback(F)
