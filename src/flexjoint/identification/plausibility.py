"""Plausibility of an identification against the nominal model: a ratio near a unit factor is a unit mistake.

A model file's values are rarely within a few per cent of a test-bed's, but they are never off by a
unit: an identified parameter that is 1/1000, 1/57.3 (``pi / 180``) or ``1 / (2 pi)`` of the model's, or
off by a motor encoder's counts per radian, was fitted on a signal read in the wrong unit. Which signal
follows from the pattern, since each parameter scales with the signals' units in its own way
(``K = tau / Delta``, ``k_t = torque / current``, ``J_m = torque / acceleration``):

=================================  ======================================================
a signal read ``f`` times too large  what the fit gives, against the truth
=================================  ======================================================
the currents (mA read as A)         ``k_t`` ``1/f``; the rest unchanged
the positions (deg read as rad)     ``K``, ``D``, ``J_m``, ``f_v``, ``M`` ``1/f``; ``k_t``, ``f_c`` unchanged
the torques (N mm read as N m)      every parameter ``f`` (but the load friction ``mu``)
=================================  ======================================================

:func:`unit_warnings` compares each identified parameter with the model's, names the likely mistake and
the signals (with the column and unit the map declared), and :func:`factor_of` is the test of one ratio.
A ratio within :data:`FACTOR_TOLERANCE` of a factor counts: far from the spread of a nominal model
(some tens of per cent) and from the other factors.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..model.robot import FlexibleJointRobot

__all__ = ["FACTOR_TOLERANCE", "UNIT_FACTORS", "factor_of", "nominal_parameters", "signals_of", "span_factor",
           "unit_warnings"]

#: factor -> what reads a signal that many times too large
UNIT_FACTORS: dict[float, str] = {
    1000.0: "1000, a milli-unit read as the unit: mA as A, N mm as N m, ms as s",
    float(180.0 / np.pi): "180/pi, degrees read as radians",
    float(2.0 * np.pi): "2 pi, revolutions read as radians",
    360.0: "360, revolutions read as degrees",
    1e6: "1e6, a micro-unit read as the unit",
}
#: Largest relative distance of a ratio from a factor that counts as that factor.
FACTOR_TOLERANCE = 0.2

#: parameter prefix -> the exponent of each signal kind's scale in it (currents, positions, torques)
_EXPONENTS: dict[str, tuple[int, int, int]] = {
    "K": (0, -1, 1), "D": (0, -1, 1), "M": (0, -1, 1), "J_m": (0, -1, 1), "f_v": (0, -1, 1),
    "torque_constant": (-1, 0, 1), "f_c": (0, 0, 1), "a": (0, 0, 1),
}  # fmt: skip
_KINDS = ("currents", "positions", "torques")


def factor_of(ratio: float, extra: dict[float, str] | None = None) -> tuple[float, str, int] | None:
    """The unit factor a ratio of an identified to a nominal value is near, or None.

    Parameters
    ----------
    ratio
        Identified over nominal.
    extra
        More factors (a motor encoder's counts per radian) with what they mean.

    Returns
    -------
    tuple or None
        ``(factor, what, sign)``: the ratio is about ``factor ** sign``.
    """
    if not (np.isfinite(ratio) and ratio > 0.0):
        return None
    for f, what in {**UNIT_FACTORS, **(extra or {})}.items():
        for sign in (1, -1):
            if abs(np.log(ratio) - sign * np.log(f)) < np.log1p(FACTOR_TOLERANCE):
                return f, what, sign
    return None


def _prefix(name: str) -> str:
    return name.partition("[")[0]


def unit_warnings(values: Sequence[tuple[str, float, float]], signals: Callable[[str, str], list[str]],
                  stated: Callable[[str], str], extra: dict[float, str] | None = None) -> list[str]:  # fmt: skip
    """The warnings of likely unit mistakes (module doc).

    Parameters
    ----------
    values
        ``(name, identified, nominal)`` per parameter (``K[j4,j4]``, ``torque_constant[1]``, ...); those with a
        nominal value of zero are passed over.
    signals
        ``signals(kind, name)``: the signals of a kind (``currents``, ``positions``, ``torques``) a parameter
        rests on (:func:`signals_of`).
    stated
        ``stated(signal)``: the signal with the column and unit it was read from, for the message.
    extra
        More factors (:func:`factor_of`).

    Returns
    -------
    list of str
        One warning per mistake found: the parameters that show it, the factor, the signals and units.
    """
    found: dict[tuple[float, int], list[tuple[str, float, float]]] = {}
    for name, v, v0 in values:
        if _prefix(name) not in _EXPONENTS or v0 == 0.0 or not np.isfinite(v):
            continue
        hit = factor_of(v / v0, extra)
        if hit is not None:
            found.setdefault((hit[0], hit[2]), []).append((name, v, v0))
    out = []
    for (f, sign), params in found.items():
        what = {**UNIT_FACTORS, **(extra or {})}[f]
        kinds = _explain(params)
        shown = ", ".join(f"{n} = {v:.4g} ({v / v0:.4g} x the model's {v0:.4g})" for n, v, v0 in params[:4])
        more = f" and {len(params) - 4} more" if len(params) > 4 else ""
        if kinds:
            scale = "large" if _EXPONENTS[_prefix(params[0][0])][_KINDS.index(kinds[0])] * sign > 0 else "small"
            names = dict.fromkeys(s for n, _, _ in params for s in signals(kinds[0], n))
            sigs = ", ".join(stated(s) for s in sorted(names, key=_order))
            cause = (f"the {kinds[0]} look {f:.4g} times too {scale} ({what}): check the unit of {sigs} in the "
                     "column map")  # fmt: skip
        else:
            cause = f"a factor of {what} on one of their signals: check the units in the column map"
        out.append(f"{shown}{more}: a unit mistake, not a test-bed this far from its model: {cause}; the "
                   "identified model is not trustworthy")  # fmt: skip
    return out


def _order(signal: str) -> tuple[int, int]:
    """The format's order of the signals: by kind, then number."""
    kind, _, k = signal.rpartition("_")
    return (("current", "theta_m", "tau", "q").index(kind) if kind in ("current", "theta_m", "tau", "q") else 9,
            int(k) if k.isdigit() else 0)  # fmt: skip


def _explain(params: list[tuple[str, float, float]]) -> list[str]:
    """The signal kinds whose scale alone gives every parameter of ``params`` the same factor: the kinds with the
    same non-zero exponent in all of them."""
    kinds = []
    for c, kind in enumerate(_KINDS):
        ex = {_EXPONENTS[_prefix(n)][c] for n, _, _ in params}
        if len(ex) == 1 and 0 not in ex:
            kinds.append(kind)
    if len(kinds) > 1 and "torques" in kinds:  # torques scale every parameter: the narrower kind explains better
        kinds.remove("torques")
    return kinds


def nominal_parameters(robot: FlexibleJointRobot) -> dict[str, float]:
    """The model's value of each parameter the identification names (``K[j4,j5]``, ``torque_constant[1]``, ...).

    Parameters
    ----------
    robot
        The nominal model (``--model``).
    """
    out: dict[str, float] = {}
    for g in robot.groups:
        for a in range(g.size):
            for b in range(a, g.size):
                out[f"K[{g.joints[a]},{g.joints[b]}]"] = float(g.stiffness[a, b])
                out[f"D[{g.joints[a]},{g.joints[b]}]"] = float(g.damping[a, b])
    held = robot.rigid_body.constant_dynamics()
    if held is not None:
        M, grav = held
        for a in range(robot.n):
            out[f"a[{robot.joints[a]}]"] = float(grav[a])
            for b in range(a, robot.n):
                out[f"M[{robot.joints[a]},{robot.joints[b]}]"] = float(M[a, b])
    mo, fr = robot.motors, robot.friction
    for k in range(robot.n):
        if mo.torque_constant is not None:
            out[f"torque_constant[{k + 1}]"] = float(mo.torque_constant[k])
        out[f"J_m[{k + 1}]"] = float(mo.inertia[k])
        out[f"f_c[{k + 1}]"] = float(fr.coulomb[k])
        out[f"f_v[{k + 1}]"] = float(fr.viscous[k])
    return out


def signals_of(robot: FlexibleJointRobot, kind: str, name: str) -> list[str]:
    """The signals of a kind (``currents``, ``positions``, ``torques``) a parameter rests on, in the format's names.

    Parameters
    ----------
    robot
        The model (its joints, groups and coupling ``T``).
    kind
        ``currents``, ``positions`` or ``torques``.
    name
        The parameter (``K[j4,j5]``, ``J_m[2]``, ...).
    """
    inside = name[name.index("[") + 1 : -1] if "[" in name else ""
    T = np.asarray(robot.T)
    if inside.isdigit():  # a motor's
        k = int(inside) - 1
        joints = [int(j) for j in np.flatnonzero(T[:, k])]
        motors = [k]
    else:
        joints = [robot.joints.index(j) for j in inside.split(",") if j in robot.joints]
        motors = sorted({int(k) for j in joints for k in np.flatnonzero(T[j])})
    if kind == "currents":
        return [f"current_{k + 1}" for k in motors]
    if kind == "torques":
        return [f"tau_{j + 1}" for j in joints]
    return [*(f"theta_m_{k + 1}" for k in motors), *(f"q_{j + 1}" for j in joints)]


def span_factor(theta_span: float, q_span: float, extra: dict[float, str] | None = None
                ) -> tuple[float, str, int] | None:  # fmt: skip
    """The unit factor between the span of a joint's motor position through ``T`` [rad] and its link position's
    [rad], or None: the deflection is small, so the two span alike unless one is in another unit.

    Parameters
    ----------
    theta_span, q_span
        The spans (largest less smallest) of ``(T theta_m)_j`` and ``q_j`` [rad].
    extra
        More factors (:func:`factor_of`).
    """
    if not (q_span > 0.0 and theta_span > 0.0):
        return None
    return factor_of(theta_span / q_span, extra)
