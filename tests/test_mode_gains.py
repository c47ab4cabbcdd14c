"""Per-mode state feedback (eq. 25, 27 in [LeTien2007]): closed-form placement, LQR, bandwidth poles.

Every property is checked against the mode's state space ``(A, B)`` of eq. 25, built
by :func:`mode_state_space`, with the feedback row ``F`` of ``w = -F z``; the
characteristic polynomial of the design module (derived, not printed in the paper)
is cross-checked against ``det(sI - A + B F)``.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from design_helpers import matched_error
from flexjoint import ControllabilityError, DesignError
from flexjoint.design.mode_gains import (
    ModeGains,
    bandwidth_poles,
    check_poles,
    lqr_mode,
    mode_characteristic,
    mode_poles,
    mode_state_space,
    place_mode,
)
from strategies import log_uniform

SETTINGS = settings(max_examples=25, deadline=None)


# ----------------------------------------------------------------- _strategies
@st.composite
def modes(draw: st.DrawFn) -> tuple[float, float, float]:
    """``(m, lambda_J, lambda_D)`` [s^2, s^2, s] of a well-posed mode (test-bed scales and beyond)."""
    m = draw(log_uniform(1e-6, 1e-1))
    lambda_J = m * draw(log_uniform(1e-2, 1e1))  # the shaped motor vs the modal link inertia
    lambda_D = draw(st.just(0.0) | log_uniform(1e-5, 1e-1).map(lambda x: x * np.sqrt(m)))
    return m, lambda_J, lambda_D


@st.composite
def distinct_poles(draw: st.DrawFn, omega: float) -> np.ndarray:
    """Four stable poles around ``omega`` [rad/s], pairwise at least ~15 % apart.

    Layout: four real poles, two real and a complex pair, or two complex pairs;
    magnitudes grow by a factor >= 1.25 from one pole (or pair) to the next.
    """
    layout = draw(st.sampled_from(["rrrr", "rrc", "cc"]))
    r = omega * draw(log_uniform(0.2, 5.0))
    out: list[complex] = []
    for kind in layout:
        if kind == "r":
            out.append(complex(-r))
        else:
            zeta = draw(st.floats(0.15, 0.95))
            out += [r * complex(-zeta, np.sqrt(1 - zeta**2)), r * complex(-zeta, -np.sqrt(1 - zeta**2))]
        r *= draw(st.floats(1.25, 2.5))
    p = np.array(out)
    gaps = np.abs(p[:, None] - p[None, :]) / np.abs(p)[:, None] + np.eye(4)
    assume(gaps.min() >= 0.1)
    return p


@st.composite
def any_poles(draw: st.DrawFn, omega: float) -> np.ndarray:
    """Four stable poles, repeated ones allowed: fourfold real, double pairs, mixed."""
    kind = draw(st.sampled_from(["4x", "2x2", "pair2", "mixed"]))
    r = omega * draw(log_uniform(0.2, 5.0))
    zeta = draw(st.floats(0.1, 0.99))
    pair = [r * complex(-zeta, np.sqrt(1 - zeta**2)), r * complex(-zeta, -np.sqrt(1 - zeta**2))]
    if kind == "4x":
        return np.full(4, -r, dtype=complex)
    if kind == "2x2":
        return np.array([-r, -r, -2 * r, -2 * r], dtype=complex)
    if kind == "pair2":
        return np.array(pair + pair)
    return np.array([*pair, -r, -r], dtype=complex)


def gains_values() -> st.SearchStrategy[ModeGains]:
    """Arbitrary (not necessarily stabilising) finite modal gains."""
    v = st.floats(-1e3, 1e3, allow_nan=False, allow_subnormal=False)
    return st.builds(ModeGains, v, v, v, v)


def closed_loop(m: float, lambda_J: float, lambda_D: float, g: ModeGains) -> np.ndarray:
    A, B = mode_state_space(m, lambda_J, lambda_D)
    return A - B @ g.state_feedback()[None, :]


# ------------------------------------------------------------------- placement
@SETTINGS
@given(modes().flatmap(lambda md: st.tuples(st.just(md), distinct_poles(1.0 / np.sqrt(md[0])))))
def test_place_mode_puts_the_state_space_eigenvalues_on_distinct_poles(case) -> None:
    (m, lambda_J, lambda_D), poles = case
    g = place_mode(m, lambda_J, lambda_D, poles)
    ev = np.sort_complex(np.linalg.eigvals(closed_loop(m, lambda_J, lambda_D, g)))
    want = np.sort_complex(poles)
    rel = np.max(np.abs(ev - want) / np.abs(want))
    assert rel < 1e-6 or matched_error(ev, want) < 1e-6, (ev, want)
    # mode_poles (roots of the polynomial) says the same
    assert matched_error(mode_poles(m, lambda_J, lambda_D, g), want) < 1e-6


@SETTINGS
@given(modes().flatmap(lambda md: st.tuples(st.just(md), any_poles(1.0 / np.sqrt(md[0])))))
def test_place_mode_characteristic_polynomial_for_repeated_and_complex_poles(case) -> None:
    (m, lambda_J, lambda_D), poles = case
    g = place_mode(m, lambda_J, lambda_D, poles)
    want = np.real(np.poly(poles))
    got = mode_characteristic(m, lambda_J, lambda_D, g)
    assert got.shape == (5,)
    assert got[0] == 1.0
    # stable poles: every coefficient is positive, so the relative error is meaningful
    assert np.all(want > 0)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=0.0)


@SETTINGS
@given(modes(), gains_values(), st.integers(0, 2**32 - 1))
def test_mode_characteristic_is_the_state_space_characteristic_polynomial(mode, g, seed) -> None:
    m, lambda_J, lambda_D = mode
    Acl = closed_loop(m, lambda_J, lambda_D, g)
    c = mode_characteristic(m, lambda_J, lambda_D, g)
    # det(sI - Acl) at random points of the mode's frequency scale (det is backward stable)
    rng = np.random.default_rng(seed)
    w0 = 1.0 / np.sqrt(m)
    for s in w0 * (rng.normal(size=3) + 1j * rng.normal(size=3)):
        lhs = np.linalg.det(s * np.eye(4) - Acl)
        rhs = np.polyval(c, s)
        # the size of the terms that are summed, for a scale-free tolerance
        scale = np.polyval(np.abs(c), abs(s)) + np.prod(np.abs(s) + np.sum(np.abs(Acl), axis=1))
        assert abs(lhs - rhs) <= 1e-10 * scale, (s, lhs, rhs)


def test_mode_characteristic_by_hand() -> None:
    """One mode in numbers: lambda_J = m = 1, lambda_D = 0 gives s^4 + (k_D + k_S) s^3 + ..."""
    g = ModeGains(k_P=2.0, k_D=3.0, k_T=5.0, k_S=7.0)
    # (s^2 + 3 s + 2)(s^2 + 1) + s^2 (6 + 7 s) = s^4 + 10 s^3 + 9 s^2 + 3 s + 2
    np.testing.assert_allclose(mode_characteristic(1.0, 1.0, 0.0, g), [1.0, 10.0, 9.0, 3.0, 2.0])
    np.testing.assert_allclose(np.poly(closed_loop(1.0, 1.0, 0.0, g)), [1.0, 10.0, 9.0, 3.0, 2.0], atol=1e-12)


def test_place_mode_accepts_any_sequence_of_poles() -> None:
    g1 = place_mode(1e-4, 2e-5, 1e-3, [-100, -200, -300 + 50j, -300 - 50j])
    g2 = place_mode(1e-4, 2e-5, 1e-3, np.array([-300 - 50j, -100, -300 + 50j, -200]))
    np.testing.assert_allclose(g1.as_array(), g2.as_array(), rtol=1e-12)


# ------------------------------------------------------------------------- LQR
@SETTINGS
@given(
    modes(),
    st.lists(log_uniform(1e-3, 1e3), min_size=4, max_size=4),
    log_uniform(1e-4, 1e2),
)
def test_lqr_mode_is_stable_and_matches_python_control(mode, q_diag, r) -> None:
    m, lambda_J, lambda_D = mode
    g = lqr_mode(m, lambda_J, lambda_D, np.array(q_diag), r)
    assert np.all(mode_poles(m, lambda_J, lambda_D, g).real < 0)
    A, B = mode_state_space(m, lambda_J, lambda_D)
    F, _, _ = control.lqr(A, B, np.diag(q_diag), np.array([[r]]))
    F = np.asarray(F).ravel()
    np.testing.assert_allclose(g.state_feedback(), F, rtol=1e-9, atol=1e-12 * np.max(np.abs(F)))
    # and an independent route: the Riccati solution of scipy
    P = scipy.linalg.solve_continuous_are(A, B, np.diag(q_diag), np.array([[r]]))
    np.testing.assert_allclose(g.state_feedback(), (B.T @ P).ravel() / r, rtol=1e-5, atol=1e-9 * np.max(np.abs(F)))
    assert np.all(np.linalg.eigvals(closed_loop(m, lambda_J, lambda_D, g)).real < 0)


def test_lqr_mode_accepts_a_full_weight_matrix() -> None:
    Qw = np.diag([1.0, 0.1, 10.0, 0.01])
    g_full = lqr_mode(1e-4, 5e-5, 1e-3, Qw, 1e-2)
    g_diag = lqr_mode(1e-4, 5e-5, 1e-3, np.diag(Qw), 1e-2)
    np.testing.assert_allclose(g_full.as_array(), g_diag.as_array(), rtol=1e-12)


@pytest.mark.parametrize(
    ("Q", "R", "match"),
    [
        ([1.0, 1.0, 1.0], 1.0, r"lqr\.Q: expected 4 weights or a 4x4 matrix, finite, got shape \(3,\)"),
        ([1.0, np.nan, 1.0, 1.0], 1.0, r"lqr\.Q: expected 4 weights or a 4x4 matrix, finite"),
        ([1.0, -1.0, 1.0, 1.0], 1.0, r"lqr\.Q: expected a positive semidefinite weight, got a negative eigenvalue"),
        ([1.0, 1.0, 1.0, 1.0], 0.0, r"lqr\.R: expected a positive input weight, got 0\.0"),
        ([1.0, 1.0, 1.0, 1.0], np.nan, r"lqr\.R: expected a positive input weight, got nan"),
    ],
)
def test_lqr_mode_rejects_bad_weights(Q, R, match) -> None:
    with pytest.raises(DesignError, match=match):
        lqr_mode(1e-4, 5e-5, 1e-3, np.array(Q), R)


# ------------------------------------------------------------- bandwidth rule
@SETTINGS
@given(log_uniform(1e-1, 1e3), st.floats(0.05, 3.0))
def test_bandwidth_poles_have_the_stated_frequency_and_damping(f, zeta) -> None:
    p = bandwidth_poles(f, zeta)
    w = 2 * np.pi * f
    assert p.shape == (4,)
    assert np.all(p.real < 0)
    # two identical pairs, each with polynomial s^2 + 2 zeta w s + w^2
    np.testing.assert_array_equal(p[:2], p[2:])
    np.testing.assert_allclose(np.real(np.poly(p[:2])), [1.0, 2 * zeta * w, w**2], rtol=1e-12)
    if zeta < 1.0:
        np.testing.assert_allclose(np.abs(p), w, rtol=1e-12)
        np.testing.assert_allclose(-p.real / np.abs(p), zeta, rtol=1e-12)
        assert np.all(p[[0, 2]] == np.conj(p[[1, 3]]))
    else:
        assert np.all(p.imag == 0.0)


def test_bandwidth_poles_critical_damping_is_a_fourfold_pole() -> None:
    np.testing.assert_allclose(bandwidth_poles(10.0, 1.0), np.full(4, -20 * np.pi), rtol=1e-15)


@pytest.mark.parametrize(
    ("f", "zeta", "match"),
    [
        (0.0, 1.0, r"bandwidth_hz: expected a positive bandwidth \[Hz\], got 0\.0"),
        (-5.0, 1.0, r"bandwidth_hz: expected a positive bandwidth \[Hz\], got -5\.0"),
        (np.nan, 1.0, r"bandwidth_hz: expected a positive bandwidth \[Hz\], got nan"),
        (10.0, 0.0, r"damping_ratio: expected a positive damping ratio, got 0\.0"),
        (10.0, np.inf, r"damping_ratio: expected a positive damping ratio, got inf"),
        (10.0, 101.0, r"damping_ratio: expected a damping ratio up to 100, got 101\.0"),
    ],
)
def test_bandwidth_poles_rejects_bad_values(f, zeta, match) -> None:
    with pytest.raises(DesignError, match=match):
        bandwidth_poles(f, zeta)


def test_bandwidth_poles_take_the_deprecated_damping_keyword() -> None:
    with pytest.warns(DeprecationWarning, match=r"^bandwidth_poles: the keyword 'damping' is deprecated"):
        old = bandwidth_poles(10.0, damping=0.6)
    np.testing.assert_array_equal(old, bandwidth_poles(10.0, damping_ratio=0.6))
    with pytest.raises(DesignError, match=r"^damping_ratio: expected a positive damping ratio, got None$"):
        bandwidth_poles(10.0)


# ------------------------------------------------------------------- ModeGains
@SETTINGS
@given(gains_values())
def test_from_state_feedback_inverts_state_feedback(g) -> None:
    back = ModeGains.from_state_feedback(g.state_feedback())
    np.testing.assert_allclose(back.as_array(), g.as_array(), rtol=1e-12, atol=1e-12)
    F = g.state_feedback()
    np.testing.assert_allclose(ModeGains.from_state_feedback(F).state_feedback(), F, rtol=1e-12, atol=1e-12)


def test_state_feedback_is_eq_27() -> None:
    """``w = k_P (0 - theta) - k_D dtheta - k_T (theta - q) - k_S (dtheta - dq) = -F z``."""
    g = ModeGains(2.0, 3.0, 5.0, 7.0)
    z = np.array([0.3, -1.1, 0.7, 2.0])
    th, dth, q, dq = z
    w = -g.k_P * th - g.k_D * dth - g.k_T * (th - q) - g.k_S * (dth - dq)
    assert -g.state_feedback() @ z == pytest.approx(w, rel=1e-14)


# ---------------------------------------------------------------------- errors
GOOD = [-100.0, -200.0, -300.0 + 50j, -300.0 - 50j]


@pytest.mark.parametrize(
    ("poles", "match"),
    [
        ([10.0, -200.0, -300.0, -400.0], r"poles: expected poles with negative real part, got 10\+0j"),
        ([0.0, -200.0, -300.0, -400.0], r"poles: expected poles with negative real part, got 0\+0j"),
        ([-100.0, -200.0, 5 + 3j, 5 - 3j], r"poles: expected poles with negative real part, got 5\+3j"),
        ([-100.0, -200.0, -300.0], r"poles: expected exactly four poles per mode, got 3"),
        ([], r"poles: expected exactly four poles per mode, got 0"),
        ([-1.0, -2.0, -3.0, -4.0, -5.0], r"poles: expected exactly four poles per mode, got 5"),
        ([-100.0, -200.0, -300.0 + 50j, -300.0 + 50j], r"poles: expected complex poles in conjugate pairs"),
        ([-100.0, -200.0, -300.0 + 50j, -400.0], r"poles: expected complex poles in conjugate pairs"),
        ([-100.0, np.nan, -300.0, -400.0], r"poles: expected finite poles, got \[.*nan"),
        ([-100.0, -np.inf, -300.0, -400.0], r"poles: expected finite poles"),
        (["a", "b", "c", "d"], r"poles: expected four poles \(complex numbers\), got \['a', 'b', 'c', 'd'\]"),
    ],
)
def test_place_mode_rejects_bad_poles(poles, match) -> None:
    with pytest.raises(DesignError, match=match):
        place_mode(1e-4, 2e-5, 1e-3, poles)


def test_check_poles_names_the_mode() -> None:
    with pytest.raises(DesignError, match=r"poles\[3\]: expected poles with negative real part"):
        check_poles([1.0, -1.0, -2.0, -3.0], where="poles[3]")
    np.testing.assert_array_equal(check_poles(GOOD), np.array(GOOD))


def test_a_pair_conjugate_up_to_rounding_is_accepted() -> None:
    """Regression: the pairing was by sorting, which mispaired ``a + bj`` and ``(a - eps) - bj``."""
    near = [-300.0 + 50j, complex(-300.0 * (1 + 1e-15), -50.0), -100.0, -200.0]
    np.testing.assert_array_equal(check_poles(near), np.array(near))
    g = place_mode(1e-4, 2e-5, 1e-3, near)
    np.testing.assert_allclose(g.as_array(), place_mode(1e-4, 2e-5, 1e-3, GOOD).as_array(), rtol=1e-12)
    # ... and ``a + bj`` twice against one ``a - bj`` is still no conjugate-closed set
    with pytest.raises(DesignError, match=r"poles: expected complex poles in conjugate pairs"):
        check_poles([-1 + 1j, -1 + 1j, -1 - 1j, -2.0])


@pytest.mark.parametrize("lambda_J", [0.0, -1e-5, np.nan, np.inf])
def test_place_mode_rejects_a_non_positive_lambda_J(lambda_J) -> None:
    with pytest.raises(DesignError, match=r"lambda_J: expected a positive shaped inertia lambda_J \[s\^2\], got"):
        place_mode(1e-4, lambda_J, 1e-3, GOOD)
    with pytest.raises(DesignError, match=r"lambda_J: expected a positive shaped inertia"):
        mode_state_space(1e-4, lambda_J, 1e-3)


@pytest.mark.parametrize("m", [0.0, -1e-4, np.nan])
def test_place_mode_rejects_a_mode_without_inertia(m) -> None:
    match = r"mode: expected a controllable mode \(positive finite modal inertia M_Q \[s\^2\]\), got M_Q = "
    with pytest.raises(ControllabilityError, match=match):
        place_mode(m, 2e-5, 1e-3, GOOD)
    with pytest.raises(ControllabilityError, match=match):
        lqr_mode(m, 2e-5, 1e-3, np.ones(4), 1.0)
