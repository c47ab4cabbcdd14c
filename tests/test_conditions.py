"""The conditions of the Lyapunov proof (Sec. IV of [LeTien2007]) against the quadratic forms they stand for.

Every matrix condition of :func:`flexjoint.stability.matrix_conditions` is compared
with a direct numerical check written here from the paper's formulas, not from the
implementation:

* eq. 50/52: ``V_1(th~, q~) = 1/2 (th~ - q~)^T K (th~ - q~) + 1/2 th~^T W K_P th~ - 1/2 alpha |q~|^2``;
* eq. 58: ``-dV/dt = dth^T W (K_D + K_S + D) dth - dth^T (W (K_S + D) + D) dq + dq^T D dq``;
* eq. 41: the kinetic and controller energies ``dth^T W B dth`` and ``th~^T W K_P th~``;
* eq. 44 and 54: ``alpha < lambda_min(K)`` and ``alpha < lambda_min(K (K + K_T + K_P)^-1 K_P)``.

The symmetric matrix of each form is recovered by polarisation of the form itself
(``H_ij = (f(e_i + e_j) - f(e_i) - f(e_j)) / 2``) and its eigenvalues decide. Gains
are drawn on both sides of each boundary: along a one-parameter family (``alpha``, a
scale of ``K_D`` or ``K_P``, ...) the independent check is scanned, every flip is
located by bisection to a relative width of 1e-7, and ``holds`` must agree on both
sides of it.
"""

from __future__ import annotations

from collections.abc import Callable
from itertools import pairwise

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexjoint.design.gains import Gains
from flexjoint.model import ConstantInertia, FlexibleJointRobot, Motors, make_group
from flexjoint.stability import Condition, certify, effective_loop, matrix_conditions, siso_conditions
from flexjoint.stability.conditions import pd_margin
from strategies import random_group_robot, random_orthogonal, random_spd

SETTINGS = settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
seeds = st.integers(0, 2**32 - 1)


# ---------------------------------------------------------------- random data
def sym(S: np.ndarray) -> np.ndarray:
    return 0.5 * (S + S.T)


def random_gains(rng: np.random.Generator, robot: FlexibleJointRobot, modal: bool) -> Gains:
    """Symmetric gains with the robot's own controller model (``K_c = None``).

    ``modal``: ``K_X = Q diag(k_X) Q^T`` with ``K = Q Q^T`` (eq. 29), as a modal design
    gives; otherwise independent random symmetric matrices (``W K_P`` then is not symmetric).
    """
    K = robot.K
    k = robot.n
    lam = rng.uniform(0.05, 1.0) * float(np.min(np.linalg.eigvals(np.linalg.solve(K, robot.J)).real))
    if modal:
        Q = np.linalg.cholesky(K) @ random_orthogonal(rng, k)
        kP = rng.uniform(0.1, 50.0, k)
        kD = rng.uniform(0.001, 0.3, k)
        kT = rng.uniform(-0.8, 60.0, k)
        kS = rng.uniform(-0.05, 0.05, k)
        K_P, K_D, K_T, K_S = (sym(Q @ np.diag(v) @ Q.T) for v in (kP, kD, kT, kS))
    else:
        L = np.linalg.cholesky(K)
        s = float(np.max(np.linalg.eigvalsh(K)))
        K_P = sym(L @ random_spd(rng, k, rng.uniform(0.1, 50.0), 5.0) @ L.T)
        K_D = random_spd(rng, k, s * rng.uniform(1e-4, 0.1), 5.0)
        R = random_orthogonal(rng, k)
        K_T = sym(L @ R @ np.diag(rng.uniform(-0.8, 30.0, k)) @ R.T @ L.T)
        K_S = sym(rng.normal(size=(k, k))) * s * rng.uniform(0.0, 1e-3)
    return Gains(robot.joints, K_P, K_D, K_T, K_S, lam)


def with_gains(gains: Gains, **changes: object) -> Gains:
    data = {"K_P": gains.K_P, "K_D": gains.K_D, "K_T": gains.K_T, "K_S": gains.K_S, "lambda_J": gains.lambda_J}
    data.update(changes)
    return Gains(gains.joints, data["K_P"], data["K_D"], data["K_T"], data["K_S"], float(data["lambda_J"]))


# -------------------------------------------------- the independent checks
def form_matrix(f: Callable[[np.ndarray], float], m: int) -> np.ndarray:
    """The symmetric matrix of a quadratic form ``f`` on R^m, by polarisation."""
    E = np.eye(m)
    H = np.empty((m, m))
    for i in range(m):
        H[i, i] = f(E[i])
        for j in range(i):
            H[i, j] = H[j, i] = 0.5 * (f(E[i] + E[j]) - f(E[i]) - f(E[j]))
    return H


def positive_form(f: Callable[[np.ndarray], float], m: int) -> bool:
    """``f(v) > 0`` for every direction ``v != 0``: the smallest eigenvalue of its matrix."""
    return bool(np.linalg.eigvalsh(form_matrix(f, m))[0] > 0.0)


def W_of(K: np.ndarray, K_T: np.ndarray) -> np.ndarray:
    """``W = K (K + K_T)^-1``."""
    return np.linalg.solve((K + K_T).T, K.T).T


def V1_positive(robot: FlexibleJointRobot, gains: Gains, alpha: float) -> bool:
    """eq. 50: ``V_1`` in ``(th~, q~)`` is positive definite."""
    K = robot.K
    W = W_of(K, gains.K_T)
    k = robot.n

    def V1(v: np.ndarray) -> float:
        th, q = v[:k], v[k:]
        s = th - q
        return float(0.5 * s @ K @ s + 0.5 * th @ W @ gains.K_P @ th - 0.5 * alpha * q @ q)

    return positive_form(V1, 2 * k)


def minus_rate_positive(robot: FlexibleJointRobot, gains: Gains) -> bool:
    """eq. 58 negated: positive definite in ``(dtheta, dq)``."""
    K, D = robot.K, robot.D
    W = W_of(K, gains.K_T)
    k = robot.n

    def minus_rate(v: np.ndarray) -> float:
        dth, dq = v[:k], v[k:]
        rate = -dth @ W @ (gains.K_D + gains.K_S + D) @ dth + dth @ (W @ (gains.K_S + D) + D) @ dq - dq @ D @ dq
        return float(-rate)

    return positive_form(minus_rate, 2 * k)


def conditions_of(robot: FlexibleJointRobot, gains: Gains, alpha: float) -> list[Condition]:
    g = robot.groups[0]
    return matrix_conditions(effective_loop(robot, gains), alpha, g.indices, g.joints)


def pick(conds: list[Condition], prefix: str) -> Condition:
    found = [c for c in conds if c.name.startswith(prefix)]
    assert len(found) == 1, [c.name for c in conds]
    return found[0]


def check_family(
    grid: np.ndarray,
    holds: Callable[[float], bool],
    independent: Callable[[float], bool],
    rtol: float = 1e-7,
) -> int:
    """``holds`` agrees with ``independent`` on the grid and on both sides of every flip.

    Each flip of ``independent`` between neighbouring grid points is bisected until the
    bracket is ``rtol`` relative wide; the two ends must give different verdicts of the
    independent check and the same verdicts as ``holds``. Returns the number of flips.
    """
    values = [independent(float(p)) for p in grid]
    for p, v in zip(grid, values, strict=True):
        assert holds(float(p)) == v, f"at {p}: independent check says {v}"
    flips = 0
    for (p0, v0), (p1, v1) in pairwise(zip(grid, values, strict=True)):
        if v0 == v1:
            continue
        lo, hi = float(p0), float(p1)
        while abs(hi - lo) > rtol * (abs(lo) + abs(hi)) + 1e-300:
            mid = 0.5 * (lo + hi)
            if independent(mid) == v0:
                lo = mid
            else:
                hi = mid
        assert independent(lo) == v0 and independent(hi) == v1
        assert holds(lo) == v0, f"holds {not v0} at {lo}, just before the boundary"
        assert holds(hi) == v1, f"holds {not v1} at {hi}, just after the boundary"
        flips += 1
    return flips


# --------------------------------------------------------------- eq. 50, 52
@SETTINGS
@given(seed=seeds, modal=st.booleans())
def test_V_positive_definite_condition_is_V1_positive_along_alpha(seed: int, modal: bool) -> None:
    rng = np.random.default_rng(seed)
    robot = random_group_robot(rng)
    gains = random_gains(rng, robot, modal)
    kmax = float(np.max(np.linalg.eigvalsh(robot.K)))
    grid = np.linspace(0.0, 2.0 * kmax, 41)

    def holds(alpha: float) -> bool:
        c = pick(conditions_of(robot, gains, alpha), "V positive definite")
        assert c.equation == "52"
        return c.holds

    flips = check_family(grid, holds, lambda a: V1_positive(robot, gains, a))
    if modal:  # V_1 is positive at alpha = 0 (K_P, K + K_T > 0 modally) and not beyond max eig K
        assert flips >= 1


@SETTINGS
@given(seed=seeds, modal=st.booleans())
def test_V_positive_definite_condition_is_V1_positive_along_a_K_P_scale(seed: int, modal: bool) -> None:
    rng = np.random.default_rng(seed)
    robot = random_group_robot(rng)
    gains = random_gains(rng, robot, modal)
    alpha = rng.uniform(0.05, 0.9) * float(np.min(np.linalg.eigvalsh(robot.K)))
    grid = np.concatenate([-np.geomspace(10.0, 1e-4, 11), np.geomspace(1e-4, 1e5, 28)])

    def scaled(s: float) -> Gains:
        return with_gains(gains, K_P=s * gains.K_P)

    def holds(s: float) -> bool:
        return pick(conditions_of(robot, scaled(s), alpha), "V positive definite").holds

    flips = check_family(grid, holds, lambda s: V1_positive(robot, scaled(s), alpha))
    if modal:  # not positive for K_P -> 0 (alpha > 0), positive for large modal K_P
        assert flips >= 1


# ---------------------------------------------------------------- eq. 58, 60
@SETTINGS
@given(seed=seeds, modal=st.booleans())
def test_damping_condition_is_minus_dV_positive_along_a_K_D_scale(seed: int, modal: bool) -> None:
    rng = np.random.default_rng(seed)
    robot = random_group_robot(rng)
    gains = random_gains(rng, robot, modal)
    grid = np.geomspace(1e-8, 1e5, 40)

    def scaled(s: float) -> Gains:
        return with_gains(gains, K_D=s * gains.K_D)

    def holds(s: float) -> bool:
        c = pick(conditions_of(robot, scaled(s), 1.0), "-dV/dt positive definite")
        assert c.equation == "60-64"
        return c.holds

    flips = check_family(grid, holds, lambda s: minus_rate_positive(robot, scaled(s)))
    if modal:  # -dV/dt(a, a) = a^T W K_D a: not positive as K_D -> 0, positive for large modal K_D
        assert flips >= 1


@SETTINGS
@given(seed=seeds, modal=st.booleans())
def test_damping_condition_is_minus_dV_positive_along_a_K_S_shift(seed: int, modal: bool) -> None:
    rng = np.random.default_rng(seed)
    robot = random_group_robot(rng)
    gains = random_gains(rng, robot, modal)
    shift = random_spd(rng, 2, float(np.max(np.linalg.eigvalsh(gains.K_D))), 20.0)
    grid = np.linspace(-3.0, 3.0, 61)

    def shifted(s: float) -> Gains:
        return with_gains(gains, K_S=gains.K_S + s * shift)

    def holds(s: float) -> bool:
        return pick(conditions_of(robot, shifted(s), 1.0), "-dV/dt positive definite").holds

    check_family(grid, holds, lambda s: minus_rate_positive(robot, shifted(s)))


# ------------------------------------------------ the energies of eq. 41, 48
@SETTINGS
@given(seed=seeds, modal=st.booleans())
def test_kinetic_energy_condition_is_the_form_of_W_B(seed: int, modal: bool) -> None:
    rng = np.random.default_rng(seed)
    robot = random_group_robot(rng)
    gains = random_gains(rng, robot, modal)
    K = robot.K
    # K_T crosses -K in one direction: K + t K_T0 loses positive definiteness at t = 1
    R = random_orthogonal(rng, 2)
    L = np.linalg.cholesky(K)
    K_T0 = sym(L @ R @ np.diag([-1.0, rng.uniform(-0.9, 5.0)]) @ R.T @ L.T)
    grid = np.linspace(0.013, 2.0, 20)  # no grid point or midpoint at t = 1, where K + K_T is singular

    def shaped(t: float) -> Gains:
        return with_gains(gains, K_T=t * K_T0)

    def independent(t: float) -> bool:
        g = shaped(t)
        W = W_of(K, g.K_T)
        B = g.lambda_J * K  # the controller uses the plant's model: B = lambda_J K (eq. 36)
        energy = positive_form(lambda v: float(v @ W @ B @ v), 2)
        assert energy == bool(np.all(np.linalg.eigvalsh(K + g.K_T) > 0.0))  # congruent to (K + K_T)^-1
        return energy

    def holds(t: float) -> bool:
        c = pick(conditions_of(robot, shaped(t), 1.0), "W B positive definite")
        assert c.equation == "43, 48"
        return c.holds

    assert check_family(grid, holds, independent) == 1


@SETTINGS
@given(seed=seeds, modal=st.booleans())
def test_controller_energy_condition_is_the_form_of_W_K_P(seed: int, modal: bool) -> None:
    rng = np.random.default_rng(seed)
    robot = random_group_robot(rng)
    gains = random_gains(rng, robot, modal)
    grid = np.linspace(-500.0, 500.0, 51)

    def shifted(s: float) -> Gains:
        return with_gains(gains, K_P=gains.K_P + s * robot.K)

    def independent(s: float) -> bool:
        g = shifted(s)
        W = W_of(robot.K, g.K_T)
        return positive_form(lambda v: float(v @ W @ g.K_P @ v), 2)

    def holds(s: float) -> bool:
        return pick(conditions_of(robot, shifted(s), 1.0), "W K_P positive definite").holds

    assert check_family(grid, holds, independent) >= 1


@SETTINGS
@given(seed=seeds, modal=st.booleans())
def test_symmetry_conditions(seed: int, modal: bool) -> None:
    rng = np.random.default_rng(seed)
    robot = random_group_robot(rng)
    gains = random_gains(rng, robot, modal)
    conds = conditions_of(robot, gains, 1.0)
    W = W_of(robot.K, gains.K_T)
    WB = W @ (gains.lambda_J * robot.K)
    P = W @ gains.K_P
    for prefix, S in (("W B symmetric", WB), ("W K_P symmetric", P)):
        c = pick(conds, prefix)
        asym = np.linalg.norm(S - S.T) / np.linalg.norm(S)
        assert c.holds == (asym <= 1e-8)
        assert c.equation == "48"
        assert c.margin == (1.0 if c.holds else pytest.approx(-asym))
    # with symmetric K_T, W B = lambda_J K (K + K_T)^-1 K is symmetric; W K_P needs the modal structure
    assert pick(conds, "W B symmetric").holds
    assert pick(conds, "W K_P symmetric").holds == modal
    cert = certify(robot, gains, alpha=1.0)
    assert cert.paper_proof_applies == modal
    if not modal:
        assert not cert.certified
        assert any("not symmetric" in note for note in cert.notes)


# ------------------------------------------------------------- eq. 44, 54
@SETTINGS
@given(seed=seeds, side=st.sampled_from([-1.0, 1.0]), rel=st.sampled_from([1e-9, 1e-6, 1e-3, 0.3]))
def test_gravity_conditions_flip_at_the_paper_bounds(seed: int, side: float, rel: float) -> None:
    rng = np.random.default_rng(seed)
    robot = random_group_robot(rng)
    gains = random_gains(rng, robot, modal=True)
    K = robot.K
    # eq. 44: alpha < lambda_min(K); eq. 54 / 69: alpha < lambda_min(K (K + K_T + K_P)^-1 K_P)
    a44 = float(np.min(np.linalg.eigvalsh(K)))
    S54 = K @ np.linalg.solve(K + gains.K_T + gains.K_P, gains.K_P)
    assert np.allclose(S54, S54.T, rtol=1e-9, atol=1e-9 * np.abs(S54).max())  # symmetric for modal gains
    a54 = float(np.min(np.linalg.eigvalsh(sym(S54))))
    for prefix, bound in (("joint stiffness holds", a44), ("controlled stiffness holds", a54)):
        alpha = bound * (1.0 + side * rel)
        c = pick(conditions_of(robot, gains, alpha), prefix)
        assert c.holds == (side < 0), (prefix, bound, alpha)
        assert c.margin == pytest.approx(1.0 - alpha / bound, rel=1e-6, abs=1e-9)
    # with K + P > 0, V_1 > 0 (eq. 52) is the same bound by the Schur complement (eq. 53, 54)
    alpha = a54 * (1.0 + side * max(rel, 1e-6))
    assert pick(conditions_of(robot, gains, alpha), "V positive definite").holds == (side < 0)
    assert V1_positive(robot, gains, alpha) == (side < 0)


def test_eq54_equals_its_modal_form() -> None:
    """``K (K + K_T + K_P)^-1 K_P = Q (I + K_TQ + K_PQ)^-1 K_PQ Q^T`` (eq. 54) for modal gains."""
    rng = np.random.default_rng(54)
    K = random_spd(rng, 2, 3000.0, 20.0)
    Q = np.linalg.cholesky(K) @ random_orthogonal(rng, 2)
    kP, kT = rng.uniform(1, 30, 2), rng.uniform(-0.5, 30, 2)
    K_P, K_T = Q @ np.diag(kP) @ Q.T, Q @ np.diag(kT) @ Q.T
    lhs = K @ np.linalg.solve(K + K_T + K_P, K_P)
    rhs = Q @ np.diag(kP / (1 + kT + kP)) @ Q.T
    np.testing.assert_allclose(lhs, rhs, rtol=1e-9)
    # and the Schur complement of the Hessian of V_1 (eq. 53) is the same matrix (appendix, eq. 69)
    P = W_of(K, K_T) @ K_P
    np.testing.assert_allclose(K - K @ np.linalg.solve(K + P, K), lhs, rtol=1e-8)


# ------------------------------------------------ the scalar conditions 42-46
def one_joint(k: float, d: float, J_m: float = 0.15, m: float = 0.5, a: float = 10.0) -> FlexibleJointRobot:
    g = make_group(["j"], ["j"], k, d)
    return FlexibleJointRobot("one", ("j",), (g,), Motors.create([J_m]), ConstantInertia([[m]], [a]))


def scalar_case(rng: np.random.Generator, boundary: str, side: float, rel: float) -> tuple[float, ...]:
    """``(k, d, k_P, k_D, k_T, k_S, alpha)`` in physical units, near one boundary on one side."""
    k = 10 ** rng.uniform(2.5, 4.0)
    d = 10 ** rng.uniform(-0.5, 1.0)
    k_P = k * rng.uniform(0.1, 50.0)
    k_T = k * rng.uniform(-0.8, 40.0)
    k_S = k * rng.uniform(-1e-4, 1e-4) * rng.choice([0.0, 1.0, 30.0])
    alpha = rng.uniform(0.0, 0.9) * k * k_P / (k_P + k_T + k)
    bound46 = (k * k_S + 2 * k * d + d * k_T) ** 2 / (4 * d * k * (k + k_T)) - k_S - d
    k_D = max(bound46, 0.0) + k * rng.uniform(1e-4, 0.1)
    if boundary == "42":
        k_P = side * rel * k
    elif boundary == "43":
        k_T = -k * (1.0 - side * rel)
    elif boundary == "44":
        alpha = k * (1.0 - side * rel)
    elif boundary == "45":
        alpha = k * k_P / (k_P + k_T + k) * (1.0 - side * rel)
    elif boundary == "46":
        k_D = bound46 + side * rel * max(abs(bound46), d)
    return k, d, k_P, k_D, k_T, k_S, alpha


@SETTINGS
@given(
    seed=seeds,
    boundary=st.sampled_from(["42", "43", "44", "45", "46"]),
    rel=st.sampled_from([1e-6, 1e-3, 0.2, 0.9]),
)
def test_siso_conditions_agree_with_the_matrix_conditions_for_one_joint(seed: int, boundary: str, rel: float) -> None:
    for side in (-1.0, 1.0):
        check_scalar_case(*scalar_case(np.random.default_rng(seed), boundary, side, rel))
        # the side decides that condition
        assert siso_conditions(*scalar_case(np.random.default_rng(seed), boundary, side, rel))[boundary] == (side > 0)


def check_scalar_case(k: float, d: float, k_P: float, k_D: float, k_T: float, k_S: float, alpha: float) -> None:
    robot = one_joint(k, d)
    lam = 0.5 * float(robot.J[0, 0]) / k
    gains = Gains(("j",), *(np.array([[v]]) for v in (k_P, k_D, k_T, k_S)), lam)
    scalar = siso_conditions(k, d, k_P, k_D, k_T, k_S, alpha)
    assert set(scalar) == {"42", "43", "44", "45", "46"}
    conds = conditions_of(robot, gains, alpha)
    assert {c.equation for c in conds} == {"42", "43", "44", "45", "46", "48"}
    by_eq = {eq: all(c.holds for c in conds if c.equation == eq) for eq in scalar}
    # the scalar set and the matrix set are the same sufficient condition
    assert all(scalar.values()) == all(c.holds for c in conds)
    if scalar["43"]:  # with k + k_T > 0, each scalar condition is its matrix counterpart
        assert by_eq == scalar
    else:
        assert not by_eq["43"]
    # and the quadratic forms themselves
    if scalar["43"]:
        assert scalar["46"] == minus_rate_positive(robot, gains)
        assert (scalar["42"] and scalar["45"]) == V1_positive(robot, gains, alpha)


def test_printed_eq46_is_wrong_and_the_corrected_form_is_the_damping_condition() -> None:
    """eq. 46 as printed, ``k_D > (k_S k - k_T)^2 / (4 k d (k_T + k))``, subtracts a stiffness from a
    stiffness times a damping (dimensionally inconsistent).

    On test-bed numbers it accepts a ``k_D`` for which ``-dV/dt`` is not positive definite.
    """
    k, d, k_T, k_S, k_P, alpha = 2976.0, 3.89, 1000.0, 0.0, 5000.0, 18.076
    k_D = 0.05
    printed = (k_S * k - k_T) ** 2 / (4 * k * d * (k_T + k))
    corrected = (k * k_S + 2 * k * d + d * k_T) ** 2 / (4 * d * k * (k + k_T)) - k_S - d
    assert printed < k_D < corrected
    robot = one_joint(k, d)
    gains = Gains(("j",), *(np.array([[v]]) for v in (k_P, k_D, k_T, k_S)), 0.5 * float(robot.J[0, 0]) / k)
    assert not minus_rate_positive(robot, gains)
    assert not siso_conditions(k, d, k_P, k_D, k_T, k_S, alpha)["46"]
    assert not pick(conditions_of(robot, gains, alpha), "-dV/dt positive definite").holds
    gains_ok = with_gains(gains, K_D=np.array([[1.01 * corrected]]))
    assert minus_rate_positive(robot, gains_ok)
    assert siso_conditions(k, d, k_P, 1.01 * corrected, k_T, k_S, alpha)["46"]


# ------------------------------------------------------------------ margins
@SETTINGS
@given(seed=seeds)
def test_pd_margin_sign_is_definiteness_and_invariant_to_units(seed: int) -> None:
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 5))
    S = sym(rng.normal(size=(m, m))) + rng.uniform(-1.0, 3.0) * np.eye(m)
    c = 10 ** rng.uniform(-3, 3, m)
    margin = pd_margin(S)
    assert (margin > 0) == bool(np.linalg.eigvalsh(S)[0] > 0)
    if np.all(np.diag(S) > 0):  # a change of units is a diagonal congruence
        assert pd_margin(np.diag(c) @ S @ np.diag(c)) == pytest.approx(margin, rel=1e-9, abs=1e-12)
    assert pd_margin(np.diag(c)) == pytest.approx(1.0)


@SETTINGS
@given(seed=seeds)
def test_margins_are_positive_exactly_when_conditions_hold(seed: int) -> None:
    rng = np.random.default_rng(seed)
    robot = random_group_robot(rng)
    gains = random_gains(rng, robot, bool(rng.integers(2)))
    cert = certify(robot, gains, alpha=rng.uniform(0.0, 100.0))
    for c in cert.conditions:
        assert c.holds == (c.margin > 0), c
        assert np.isfinite(c.margin) and c.margin <= 1.0 + 1e-12
        assert c.group == robot.joints


def test_conditions_are_evaluated_per_group() -> None:
    """A robot of two groups: each group's rows name its joints and use its own block."""
    rng = np.random.default_rng(7)
    joints = ("p", "q", "r")
    K1, D1 = random_spd(rng, 2, 3000.0, 20.0), random_spd(rng, 2, 3.0, 20.0)
    g1 = make_group(["p", "r"], joints, K1, D1, "differential")
    g2 = make_group(["q"], joints, 2000.0, 2.0)
    M = random_spd(rng, 3, 0.5, 20.0)
    robot = FlexibleJointRobot("three", joints, (g1, g2), Motors.create([0.1, 0.1, 0.1]), ConstantInertia(M, [5, 5, 5]))
    from flexjoint.design.state_feedback import design_mimo

    cert = certify(robot, design_mimo(robot))
    groups = {c.group for c in cert.conditions}
    assert groups == {("p", "r"), ("q",), joints}
    single = [c for c in cert.conditions if c.group == ("q",)]
    pair = [c for c in cert.conditions if c.group == ("p", "r")]
    assert {c.equation for c in single} == {"42", "43", "44", "45", "46", "48"}
    assert {c.equation for c in pair} == {"43, 48", "44", "48", "52", "53, 54", "60-64"}
    # group of one: eq. 44 margin is 1 - alpha / k_qq
    c44 = next(c for c in single if c.equation == "44")
    assert c44.margin == pytest.approx(1.0 - 5.0 / 2000.0)


@pytest.mark.parametrize(
    "S",
    [
        np.array([[np.inf, 0.0], [0.0, 1.0]]),
        np.array([[1.0, np.nan], [np.nan, 1.0]]),
        np.array([[1e-320, 1.0], [1.0, 1e-320]]),  # a subnormal diagonal: the scaling overflows
    ],
)
def test_a_matrix_that_is_not_finite_fails_with_margin_minus_one(S: np.ndarray) -> None:
    """eigvalsh stops on such a matrix ("Eigenvalues did not converge"); the condition fails instead."""
    from flexjoint.stability.conditions import NOT_FINITE_MARGIN

    assert pd_margin(S) == NOT_FINITE_MARGIN == -1.0


def test_gains_without_w_fail_every_condition_that_needs_it(testbed: FlexibleJointRobot, testbed_mimo: Gains) -> None:
    """K_T = -K makes K + K_T singular, so W = K (K + K_T)^-1 does not exist: those conditions fail with -1,
    the others are evaluated, and a note says why."""
    gains = Gains(**{**{f: getattr(testbed_mimo, f) for f in ("joints", "K_P", "K_D", "K_S", "lambda_J")},
                     "K_T": -testbed.K})  # fmt: skip
    cert = certify(testbed, gains)
    by_kind = {c.kind.value: c for c in cert.conditions}
    for kind in ("kinetic_symmetric", "potential_symmetric", "kinetic_positive", "potential_positive", "v_positive",
                 "controlled_stiffness", "damping"):  # fmt: skip
        assert not by_kind[kind].holds and by_kind[kind].margin == -1.0, kind
    assert by_kind["joint_stiffness"].holds and not cert.certified
    assert "K + K_T is singular: W = K (K + K_T)^-1 does not exist" in " ".join(cert.notes)
    cert.to_dict()  # finite margins: JSON holds them
