"""MIMO design by modal decoupling and the SISO baseline (Sec. III, eq. 22-29 in [LeTien2007]).

The central property ("done when"): with ``D = lambda_D K`` the gains of
:func:`design_mimo` put the eigenvalues of the linearised closed loop of the
*coupled* plant exactly on the requested poles; the SISO gains on the coupled
test-bed do not.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import flexjoint
from design_helpers import matched_error, proportional
from flexjoint import (
    ConstantInertia,
    DesignError,
    FlexibleJointRobot,
    ModelFileError,
    Motors,
    ValidationError,
    closed_loop_eigenvalues,
    closed_loop_matrix,
    design_mimo,
    design_siso,
    load_gains,
)
from flexjoint.design import Gains
from flexjoint.design.mode_gains import ModeGains, lqr_mode, mode_poles, mode_state_space, place_mode
from flexjoint.model import make_group
from strategies import GroupSpec, build_robot, group_specs, log_uniform, robot_specs

SETTINGS = settings(max_examples=25, deadline=None)


# -------------------------------------------------------------------- helpers
def random_mode_poles(M_Q: list[float], seed: int, min_gap: float = 0.1) -> list[list[complex]]:
    """Four stable poles per mode near its locked frequency ``1/sqrt(M_Q)``, all distinct over the robot.

    Any two poles of the robot are at least ``min_gap`` apart relative to their size, so
    the eigenvalues of the closed loop are well conditioned.
    """
    rng = np.random.default_rng(seed)
    taken: list[complex] = []
    out = []

    def free(z: complex) -> bool:
        return all(abs(z - t) >= min_gap * max(abs(z), abs(t)) for t in taken)

    for m in M_Q:
        w0 = 1.0 / np.sqrt(m)
        poles: list[complex] = []
        while len(poles) < 4:
            r = w0 * 10.0 ** rng.uniform(-0.5, 0.5)
            if len(poles) <= 2 and rng.random() < 0.5:
                zeta = rng.uniform(0.2, 0.95)
                z = r * complex(-zeta, np.sqrt(1 - zeta**2))
                if free(z) and free(z.conjugate()) and abs(z.imag) >= min_gap * abs(z):
                    poles += [z, z.conjugate()]
                    taken += [z, z.conjugate()]
            elif free(complex(-r)):
                poles.append(complex(-r))
                taken.append(complex(-r))
        out.append(poles)
    return out


def requested_poles(gains: Gains) -> np.ndarray:
    return np.concatenate([m.requested for m in gains.modes])


def block_mask(robot: FlexibleJointRobot) -> np.ndarray:
    """True on the entries of the group blocks."""
    mask = np.zeros((robot.n, robot.n), dtype=bool)
    for g in robot.groups:
        mask[np.ix_(g.indices, g.indices)] = True
    return mask


def assert_decoupled_into_modes(robot: FlexibleJointRobot, gains: Gains, rtol: float = 1e-9) -> None:
    """The linearised closed loop, in the design's modal coordinates, is the designed mode loops.

    With ``Q`` the block-diagonal modal matrix (``K = Q Q^T``) and ``z = (I_4 kron Q^T) x``, the
    closed loop of the coupled plant must fall apart into one ``A_j - B_j F_j`` (eq. 25, 27)
    per mode and nothing else. This holds exactly, whatever the poles: unlike a comparison of
    eigenvalues it does not suffer from repeated poles or from poles far below the matrix norm.
    """
    n = robot.n
    Q = np.zeros((n, n))
    for gd in gains.groups:
        Q[np.ix_(gd.indices, gd.indices)] = gd.Q
    S = np.kron(np.eye(4), Q.T)
    Am = S @ closed_loop_matrix(robot, gains, gravity=False) @ np.linalg.inv(S)
    expected = np.zeros_like(Am)
    modes = iter(gains.modes)
    for gd in gains.groups:
        for c in gd.indices:  # mode j of a group is modal coordinate gd.indices[j]
            m = next(modes)
            A, B = mode_state_space(m.M_Q, gains.lambda_J, m.lambda_D)
            F = ModeGains(m.k_P, m.k_D, m.k_T, m.k_S).state_feedback()
            sel = [c, n + c, 2 * n + c, 3 * n + c]
            expected[np.ix_(sel, sel)] = A - B @ F[None, :]
    row_scale = np.maximum(np.abs(Am).max(axis=1, keepdims=True), np.abs(expected).max(axis=1, keepdims=True))
    bad = np.abs(Am - expected) > rtol * row_scale
    assert not bad.any(), f"not decoupled at {np.argwhere(bad)[:5].tolist()}: {np.abs(Am - expected)[bad][:5]}"


GAIN_NAMES = ("K_P", "K_D", "K_T", "K_S")


@pytest.fixture
def testbed_prop() -> FlexibleJointRobot:
    """The built-in test-bed with its D replaced by lambda_D K (lambda_D the design's fit)."""
    return proportional(flexjoint.load_model("testbed-45"))


# ---------------------------------------------------- the "done when" property
@SETTINGS
@given(robot_specs(), st.integers(0, 2**32 - 1))
def test_mimo_places_every_requested_pole_on_the_coupled_plant(spec, seed) -> None:
    specs, order, lambda_D = spec
    robot = build_robot(specs, lambda_D, order)
    M_Q = [m.M_Q for m in design_mimo(robot).modes]
    poles = random_mode_poles(M_Q, seed)
    gains = design_mimo(robot, poles=poles)
    ev = closed_loop_eigenvalues(robot, gains, gravity=False)
    want = np.concatenate([np.asarray(p) for p in poles])
    err = matched_error(ev, want)
    assert err < 1e-6, f"worst relative pole error {err:.3g}"
    assert_decoupled_into_modes(robot, gains)


@SETTINGS
@given(robot_specs())
def test_mimo_bandwidth_rule_places_its_poles_on_the_coupled_plant(spec) -> None:
    """The default rule asks for a fourfold pole per mode.

    Its eigenvalues are only computable to ~eps^(1/4): check instead that the closed
    loop decouples into the mode loops, and each mode loop's characteristic polynomial.
    """
    specs, order, lambda_D = spec
    robot = build_robot(specs, lambda_D, order)
    gains = design_mimo(robot)
    assert gains.design["rule"] == "bandwidth"
    want = requested_poles(gains)
    assert_decoupled_into_modes(robot, gains)
    for m in gains.modes:  # each mode loop has the requested characteristic polynomial
        w = abs(m.requested[0])
        np.testing.assert_allclose(np.real(np.poly(m.poles / w)), np.real(np.poly(m.requested / w)), rtol=1e-9)
    ev = closed_loop_eigenvalues(robot, gains, gravity=False)
    assert matched_error(ev, want) < 1e-2  # and the eigenvalues themselves are near, as far as computable


def test_mimo_places_the_requested_poles_on_the_testbed(testbed_prop) -> None:
    poles = [[-300, -400, -500 + 100j, -500 - 100j], [-40, -60, -80 + 30j, -80 - 30j]]
    gains = design_mimo(testbed_prop, poles=poles)
    ev = closed_loop_eigenvalues(testbed_prop, gains, gravity=False)
    err = matched_error(ev, np.concatenate([np.asarray(p, dtype=complex) for p in poles]))
    assert err < 1e-6, f"worst relative pole error {err:.3g}"
    # the mode models agree with the plant
    for m, p in zip(gains.modes, poles, strict=True):
        assert matched_error(m.poles, np.asarray(p, dtype=complex)) < 1e-9


@pytest.mark.parametrize("seed", range(5))
def test_mimo_places_random_poles_on_the_testbed(testbed_prop, seed) -> None:
    M_Q = [m.M_Q for m in design_mimo(testbed_prop).modes]
    poles = random_mode_poles(M_Q, seed)
    gains = design_mimo(testbed_prop, poles=poles)
    err = matched_error(closed_loop_eigenvalues(testbed_prop, gains, gravity=False), np.concatenate(poles))
    assert err < 1e-6, f"worst relative pole error {err:.3g}"


@pytest.mark.parametrize(
    ("bandwidth_hz", "damping_ratio"), [(None, None), (None, 0.7), ([60.0, 8.0], 0.8), (30.0, 1.5)]
)
def test_mimo_bandwidth_rule_on_the_testbed(testbed_prop, bandwidth_hz, damping_ratio) -> None:
    gains = design_mimo(testbed_prop, bandwidth_hz=bandwidth_hz, damping_ratio=damping_ratio)
    want = requested_poles(gains)
    if bandwidth_hz is None:  # the default frequency: each mode's own locked frequency
        for m in gains.modes:
            np.testing.assert_allclose(np.abs(m.requested), 1.0 / np.sqrt(m.M_Q), rtol=1e-12)
    ev = closed_loop_eigenvalues(testbed_prop, gains, gravity=False)
    w = float(np.exp(np.mean(np.log(np.abs(want)))))
    np.testing.assert_allclose(np.real(np.poly(ev / w)), np.real(np.poly(want / w)), rtol=1e-7)


def test_siso_on_the_coupled_testbed_misses_the_requested_poles(testbed_prop, record_property) -> None:
    """The paper's motivation: per-joint design ignores the coupling and its poles are off."""
    poles = [[-300, -400, -500 + 100j, -500 - 100j], [-40, -60, -80 + 30j, -80 - 30j]]
    errors = {}
    for label, gains in (
        ("poles", design_siso(testbed_prop, poles=poles)),
        ("bandwidth", design_siso(testbed_prop)),
    ):
        ev = closed_loop_eigenvalues(testbed_prop, gains, gravity=False)
        errors[label] = matched_error(ev, requested_poles(gains))
        record_property(f"siso_worst_relative_pole_error_{label}", errors[label])
    print(f"SISO on the coupled test-bed: worst relative pole error {errors}")
    assert errors["poles"] > 0.05, f"SISO worst relative pole error only {errors['poles']:.3%}"
    assert errors["bandwidth"] > 0.05, f"SISO worst relative pole error only {errors['bandwidth']:.3%}"
    # while the MIMO design on the same plant is exact
    mimo = design_mimo(testbed_prop, poles=poles)
    assert matched_error(closed_loop_eigenvalues(testbed_prop, mimo, gravity=False), requested_poles(mimo)) < 1e-6


# --------------------------------------------------------- structure of gains
@SETTINGS
@given(robot_specs())
def test_double_diagonalisation_of_each_group(spec) -> None:
    specs, order, lambda_D = spec
    robot = build_robot(specs, lambda_D, order)
    gains = design_mimo(robot)
    M = robot.mass_matrix(np.zeros(robot.n))
    assert [g.indices for g in gains.groups] == [g.indices for g in robot.groups]
    for gd, g in zip(gains.groups, robot.groups, strict=True):
        sel = np.ix_(g.indices, g.indices)
        Q = gd.Q
        np.testing.assert_allclose(Q @ Q.T, robot.K[sel], rtol=0, atol=1e-10 * np.abs(robot.K[sel]).max())
        np.testing.assert_allclose(Q @ np.diag(gd.M_Q) @ Q.T, M[sel], rtol=0, atol=1e-10 * np.abs(M[sel]).max())
        assert np.all(np.diff(gd.M_Q) >= 0)
        assert gd.lambda_D == pytest.approx(lambda_D, rel=1e-9)
        assert gd.damping_deviation < 1e-9
        assert gd.modal_damping_coupling < 1e-9


@SETTINGS
@given(robot_specs())
def test_gains_are_symmetric_and_block_diagonal(spec) -> None:
    specs, order, lambda_D = spec
    robot = build_robot(specs, lambda_D, order)
    mask = block_mask(robot)
    for gains in (design_mimo(robot), design_siso(robot)):
        assert gains.is_symmetric()
        for name in GAIN_NAMES:
            G = getattr(gains, name)
            assert G.shape == (robot.n, robot.n)
            np.testing.assert_array_equal(G[~mask], 0.0)
    siso = design_siso(robot)
    for name in GAIN_NAMES:
        G = getattr(siso, name)
        np.testing.assert_array_equal(G, np.diag(np.diag(G)))


@SETTINGS
@given(robot_specs(), st.integers(0, 2**32 - 1))
def test_gains_are_eq_29(spec, seed) -> None:
    """``K_X,i = Q_i diag(k_X) Q_i^T`` with the modes' gains, in mode order."""
    specs, order, lambda_D = spec
    robot = build_robot(specs, lambda_D, order)
    poles = random_mode_poles([m.M_Q for m in design_mimo(robot).modes], seed)
    gains = design_mimo(robot, poles=poles)
    modes = iter(gains.modes)
    for gi, gd in enumerate(gains.groups):
        ms = [next(modes) for _ in gd.M_Q]
        assert [m.group for m in ms] == [gi] * len(ms)
        sel = np.ix_(gd.indices, gd.indices)
        for name, attr in zip(GAIN_NAMES, ("k_P", "k_D", "k_T", "k_S"), strict=True):
            k = np.array([getattr(m, attr) for m in ms])
            want = gd.Q @ np.diag(k) @ gd.Q.T
            np.testing.assert_allclose(getattr(gains, name)[sel], want, rtol=0, atol=1e-10 * np.abs(want).max())


@SETTINGS
@given(robot_specs(), st.data())
def test_reordering_or_relabelling_joints_gives_the_same_controller(spec, data) -> None:
    specs, order, lambda_D = spec
    a = build_robot(specs, lambda_D, order)
    other = data.draw(st.permutations(range(a.n)))
    b = build_robot(specs, lambda_D, list(other))
    renamed = build_robot(specs, lambda_D, order, names=[f"axis_{i}" for i in range(a.n)][::-1])
    idx = [a.joints.index(name) for name in b.joints]  # b's link order in a's indices
    sel = np.ix_(idx, idx)
    poles = random_mode_poles([m.M_Q for m in design_mimo(a).modes], seed=len(order))
    # Per-mode poles follow the modes, and the modes of a group with repeated modal
    # inertias are any basis of their eigenspace: then only rules that give equal
    # modes equal gains (bandwidth, LQR) are independent of the joint order.
    distinct = all(np.min(np.diff(g.M_Q), initial=np.inf) > 1e-6 * g.M_Q[-1] for g in design_mimo(a).groups)
    rules = [{}, {"lqr": {"Q": [1.0, 0.1, 1.0, 0.1], "R": 1.0}}] + ([{"poles": poles}] if distinct else [])
    for kwargs in rules:
        ga, gb, gr = (design_mimo(r, **kwargs) for r in (a, b, renamed))
        assert ga.lambda_J == pytest.approx(gb.lambda_J, rel=1e-12)
        for name in GAIN_NAMES:
            A, B, R = (getattr(g, name) for g in (ga, gb, gr))
            # LQR solves a Riccati equation: its gains agree across joint orders to ~1e-9 relative, not exactly
            # (measured 2.6e-9 on a stiff 1e5 N m/rad example)
            tol = 1e-8 if "lqr" in kwargs else 1e-9
            np.testing.assert_allclose(B, A[sel], rtol=0, atol=tol * np.abs(A).max())
            np.testing.assert_array_equal(R, A)  # new names, same order: bit for bit
        for ma, mb in zip(ga.modes, gb.modes, strict=True):
            assert mb.M_Q == pytest.approx(ma.M_Q, rel=1e-9)
        assert gr.joints == renamed.joints


def test_permuting_the_testbed_pair_gives_the_permuted_controller() -> None:
    tb = proportional(flexjoint.load_model("testbed-45"))
    g = tb.groups[0]
    swapped_joints = ("j5", "j4")
    grp = make_group(g.joints, swapped_joints, g.stiffness, g.damping, g.coupling)
    M = tb.rigid_body.M[::-1, ::-1]
    sw = FlexibleJointRobot(
        "swapped", swapped_joints, (grp,), Motors.create(tb.motors.inertia[::-1]), ConstantInertia(M)
    )
    np.testing.assert_allclose(sw.K, tb.K[::-1, ::-1])
    np.testing.assert_allclose(sw.J, tb.J[::-1, ::-1])
    ga, gb = design_mimo(tb), design_mimo(sw)
    for name in GAIN_NAMES:
        A = getattr(ga, name)
        np.testing.assert_allclose(getattr(gb, name), A[::-1, ::-1], rtol=0, atol=1e-10 * np.abs(A).max())


@SETTINGS
@given(
    log_uniform(1e2, 1e4),
    log_uniform(1e-3, 1.0),
    log_uniform(1e-2, 1.0),
    log_uniform(1e-5, 1e-1),
    st.sampled_from([1.0, -1.0, 0.5, 2.0]),
    st.integers(0, 2**32 - 1),
)
def test_a_group_of_one_is_the_scalar_design(K, M, J_m, D, c, seed) -> None:
    group = make_group(["j"], ["j"], K, D, [[c]])
    robot = FlexibleJointRobot("one", ("j",), (group,), Motors.create([J_m]), ConstantInertia([[M]]))
    J = J_m / c**2  # eq. 20
    assert robot.J[0, 0] == pytest.approx(J, rel=1e-12)
    (poles,) = random_mode_poles([M / K], seed)
    for lambda_J in (None, 0.3 * J / K, 2.0 * J / K):
        gains = design_mimo(robot, poles=[poles], lambda_J=lambda_J)
        lj = 0.5 * J / K if lambda_J is None else lambda_J
        assert gains.lambda_J == pytest.approx(lj, rel=1e-12)
        g = place_mode(M / K, lj, D / K, poles)
        for name, k in zip(GAIN_NAMES, g.as_array(), strict=True):
            assert getattr(gains, name)[0, 0] == pytest.approx(
                K * k, rel=1e-9, abs=1e-12 * K * np.abs(g.as_array()).max()
            )
        (mode,) = gains.modes
        assert mode.M_Q == pytest.approx(M / K, rel=1e-12)
        assert mode.lambda_D == pytest.approx(D / K, rel=1e-12)
        assert matched_error(closed_loop_eigenvalues(robot, gains, gravity=False), np.asarray(poles)) < 1e-6
        # and SISO is the same design for a single joint
        siso = design_siso(robot, poles=[poles], lambda_J=lambda_J)
        for name in GAIN_NAMES:
            np.testing.assert_allclose(getattr(siso, name), getattr(gains, name), rtol=1e-12)


@SETTINGS
@given(st.lists(group_specs(1), min_size=1, max_size=5), log_uniform(1e-4, 1e-2), st.integers(0, 2**32 - 1))
def test_siso_equals_mimo_on_an_uncoupled_robot(specs, lambda_D, seed) -> None:
    robot = build_robot(specs, lambda_D)
    assert not robot.is_coupled()
    poles = random_mode_poles([m.M_Q for m in design_mimo(robot).modes], seed)
    for kwargs in ({}, {"poles": poles}):
        mimo, siso = design_mimo(robot, **kwargs), design_siso(robot, **kwargs)
        assert (mimo.method, siso.method) == ("mimo", "siso")
        assert siso.lambda_J == mimo.lambda_J
        for name in GAIN_NAMES:
            np.testing.assert_allclose(getattr(siso, name), getattr(mimo, name), rtol=1e-12, atol=0)
        for A, B in ((siso.K_c, mimo.K_c), (siso.D_c, mimo.D_c), (siso.J_c, mimo.J_c)):
            np.testing.assert_allclose(A, B, rtol=1e-15)


def test_siso_equals_mimo_with_lqr_on_an_uncoupled_robot() -> None:
    rng = np.random.default_rng(7)
    specs = [
        GroupSpec(K=np.array([[k]]), M=np.array([[m]]), T=np.array([[c]]), J_m=np.array([j]), gravity=np.zeros(1))
        for k, m, c, j in zip(
            rng.uniform(1e3, 5e3, 3), rng.uniform(1e-2, 1.0, 3), (1.0, -1.0, 0.5), (0.1, 0.3, 0.2), strict=True
        )
    ]
    robot = build_robot(specs, 1e-3)
    lqr = {"Q": [1.0, 0.0, 1.0, 0.0], "R": 0.1}
    mimo, siso = design_mimo(robot, lqr=lqr), design_siso(robot, lqr=lqr)
    for name in GAIN_NAMES:
        np.testing.assert_allclose(getattr(siso, name), getattr(mimo, name), rtol=1e-12, atol=0)


# ------------------------------------------------------------------ lambda_J
@SETTINGS
@given(robot_specs())
def test_default_lambda_J_shapes_the_inertia_below_J(spec) -> None:
    """Default rule: ``lambda_J K_i <= J_i`` (Loewner) for every group, half the tightest ratio."""
    specs, order, lambda_D = spec
    robot = build_robot(specs, lambda_D, order)
    lj = design_mimo(robot).lambda_J
    margins = []
    for gi in range(len(robot.groups)):
        J_i, K_i = robot.block(robot.J, gi), robot.block(robot.K, gi)
        ev = np.linalg.eigvalsh(J_i - lj * K_i)
        assert ev[0] >= -1e-12 * np.abs(J_i).max()
        margins.append(np.linalg.eigvalsh(J_i - 2.0 * lj * K_i)[0] / np.abs(J_i).max())
    assert min(margins) == pytest.approx(0.0, abs=1e-9)  # 2 lambda_J is the tightest group's bound
    # SISO: the same rule on the diagonals
    lj_s = design_siso(robot).lambda_J
    assert lj_s == pytest.approx(0.5 * np.min(np.diag(robot.J) / np.diag(robot.K)), rel=1e-9)


@SETTINGS
@given(robot_specs(), log_uniform(1e-2, 1e1), st.integers(0, 2**32 - 1))
def test_a_given_lambda_J_is_respected_and_still_places_the_poles(spec, factor, seed) -> None:
    specs, order, lambda_D = spec
    robot = build_robot(specs, lambda_D, order)
    lj = factor * design_mimo(robot).lambda_J
    poles = random_mode_poles([m.M_Q for m in design_mimo(robot).modes], seed)
    gains = design_mimo(robot, poles=poles, lambda_J=lj)
    assert gains.lambda_J == lj
    err = matched_error(closed_loop_eigenvalues(robot, gains, gravity=False), np.concatenate(poles))
    assert err < 1e-6, f"worst relative pole error {err:.3g}"


@pytest.mark.parametrize(("lambda_J", "got"), [(0.0, "0.0"), (-1e-4, "-0.0001"), (float("nan"), "nan")])
@pytest.mark.parametrize("design", [design_mimo, design_siso])
def test_a_non_positive_lambda_J_is_rejected(testbed_prop, design, lambda_J, got) -> None:
    match = (
        r"lambda_J: expected a positive value \[s\^2\] "
        rf"\(the shaped inertia lambda_J K must be positive definite\), got {got}"
    )
    with pytest.raises(DesignError, match=match):
        design(testbed_prop, lambda_J=lambda_J)


def test_a_lambda_J_that_is_not_a_number_is_rejected(testbed_prop) -> None:
    with pytest.raises(DesignError, match=r"lambda_J: expected a number \[s\^2\], got 'big'"):
        design_mimo(testbed_prop, lambda_J="big")


# ------------------------------------------------------ LQR and explicit gains
@SETTINGS
@given(robot_specs(), st.lists(log_uniform(1e-3, 1e3), min_size=4, max_size=4), log_uniform(1e-3, 1e2))
def test_lqr_per_mode_gives_a_stable_closed_loop(spec, q_diag, r) -> None:
    specs, order, lambda_D = spec
    robot = build_robot(specs, lambda_D, order)
    gains = design_mimo(robot, lqr={"Q": q_diag, "R": r})
    assert gains.design["rule"] == "lqr"
    ev = closed_loop_eigenvalues(robot, gains, gravity=False)
    assert np.all(ev.real < 0)
    # the closed loop is the union of the mode LQR loops, each stable
    assert_decoupled_into_modes(robot, gains)
    assert all(np.all(m.poles.real < 0) for m in gains.modes)
    m = gains.modes[-1]
    g = lqr_mode(m.M_Q, gains.lambda_J, m.lambda_D, np.array(q_diag), r)
    np.testing.assert_allclose([m.k_P, m.k_D, m.k_T, m.k_S], g.as_array(), rtol=1e-12)


def test_lqr_weights_per_mode(testbed_prop) -> None:
    weights = [{"Q": [1.0, 0.0, 10.0, 0.0], "R": 1e-2}, {"Q": np.diag([1.0, 1.0, 1.0, 1.0]), "R": 1.0}]
    gains = design_mimo(testbed_prop, lqr=weights)
    assert np.all(closed_loop_eigenvalues(testbed_prop, gains, gravity=False).real < 0)
    for m, w in zip(gains.modes, weights, strict=True):
        g = lqr_mode(m.M_Q, gains.lambda_J, m.lambda_D, np.asarray(w["Q"]), w["R"])
        np.testing.assert_allclose([m.k_P, m.k_D, m.k_T, m.k_S], g.as_array(), rtol=1e-12)
    assert gains.modes[0].k_P != gains.modes[1].k_P or gains.modes[0].M_Q == gains.modes[1].M_Q


@pytest.mark.parametrize(
    ("lqr", "match"),
    [
        ({"Q": [1, 1, 1, 1]}, r"lqr: expected a mapping \{'Q': 4 weights or 4x4, 'R': number\} per mode, got KeyError"),
        ([{"Q": [1, 1, 1, 1], "R": 1.0}], r"lqr: expected one value per mode \(2 modes\), got 1 values"),
        ({"Q": [1, 1, 1, 1], "R": -1.0}, r"lqr\.R: expected a positive input weight, got -1\.0"),
    ],
)
def test_bad_lqr_options_are_rejected(testbed_prop, lqr, match) -> None:
    with pytest.raises(DesignError, match=match):
        design_mimo(testbed_prop, lqr=lqr)


@SETTINGS
@given(robot_specs(), st.integers(0, 2**32 - 1))
def test_modal_gains_reproduce_given_gains(spec, seed) -> None:
    specs, order, lambda_D = spec
    robot = build_robot(specs, lambda_D, order)
    poles = random_mode_poles([m.M_Q for m in design_mimo(robot).modes], seed)
    placed = design_mimo(robot, poles=poles)
    rows = [[m.k_P, m.k_D, m.k_T, m.k_S] for m in placed.modes]
    explicit = design_mimo(robot, modal_gains=rows)
    assert explicit.design == {"rule": "modal_gains", "modal_gains": rows}
    for m, row in zip(explicit.modes, rows, strict=True):
        assert [m.k_P, m.k_D, m.k_T, m.k_S] == row
        assert m.requested is None
    for name in GAIN_NAMES:
        np.testing.assert_array_equal(getattr(explicit, name), getattr(placed, name))


def test_modal_gains_need_one_row_per_mode(testbed_prop) -> None:
    with pytest.raises(
        DesignError, match=r"modal_gains: expected \[k_P, k_D, k_T, k_S\] per mode \(2 modes\), got 1 entries"
    ):
        design_mimo(testbed_prop, modal_gains=[[1.0, 0.1, 0.0, 0.0]])
    # a ShapeError (a ValidationError, like DesignError), not a DesignError: see the report
    with pytest.raises(ValidationError, match=r"modal_gains\[1\]: expected shape \(4,\), got shape \(3,\)"):
        design_mimo(testbed_prop, modal_gains=[[1.0, 0.1, 0.0, 0.0], [1.0, 0.1, 0.0]])


# --------------------------------------------------------- option validation
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"poles": [[-1, -2, -3, -4]] * 2, "lqr": {"Q": [1, 1, 1, 1], "R": 1.0}},
            r"design options: expected one per-mode method, got poles and lqr together",
        ),
        (
            {"poles": [[-1, -2, -3, -4]] * 2, "damping_ratio": 0.7},
            r"design options: expected one per-mode method, got poles and bandwidth_hz/damping_ratio together",
        ),
        (
            {"modal_gains": [[1, 0, 0, 0]] * 2, "bandwidth_hz": 10.0},
            r"design options: expected one per-mode method, got modal_gains and bandwidth_hz/damping_ratio together",
        ),
        (
            {"poles": [[-1, -2, -3, -4]] * 2, "lqr": {"Q": [1, 1, 1, 1], "R": 1.0}, "modal_gains": [[1, 0, 0, 0]] * 2},
            r"got poles and lqr and modal_gains together",
        ),
    ],
)
def test_conflicting_options_are_rejected(testbed_prop, kwargs, match) -> None:
    with pytest.raises(DesignError, match=match):
        design_mimo(testbed_prop, **kwargs)


@pytest.mark.parametrize("design", [design_mimo, design_siso])
def test_damping_is_the_deprecated_name_of_damping_ratio(testbed_prop, design) -> None:
    """``damping`` (the matrix D elsewhere) still gives the damping ratio, with a warning; both at once is an error;
    the design's record names it ``damping_ratio``."""
    want = design(testbed_prop, bandwidth_hz=[60.0, 8.0], damping_ratio=0.7)
    assert want.design["damping_ratio"] == 0.7 and "damping" not in want.design
    with pytest.warns(DeprecationWarning, match=rf"^{design.__name__}: the keyword 'damping' is deprecated, use "
                      r"'damping_ratio'$"):  # fmt: skip
        old = design(testbed_prop, bandwidth_hz=[60.0, 8.0], damping=0.7)
    np.testing.assert_array_equal(old.K_P, want.K_P)
    np.testing.assert_array_equal(old.K_S, want.K_S)
    assert old.design == want.design
    with pytest.raises(DesignError, match=r"^damping_ratio: expected one value \(damping is its deprecated name\), "
                       r"got damping_ratio and damping$"):  # fmt: skip
        design(testbed_prop, damping_ratio=0.7, damping=0.7)
    with pytest.raises(DesignError, match=r"^damping_ratio: expected one value per mode \(2 modes\), got 3 values$"):
        design(testbed_prop, damping_ratio=[0.7, 0.8, 0.9])


@pytest.mark.parametrize(
    ("poles", "match"),
    [
        ([[-1, -2, -3, -4]], r"poles: expected one list of four poles per mode \(2 modes\), got 1 list\(s\)"),
        ([[-1, -2, -3, -4], [-1, -2, 3, -4]], r"poles\[1\]: expected poles with negative real part, got 3\+0j"),
        ([[-1, -2, -3], [-1, -2, -3, -4]], r"poles\[0\]: expected exactly four poles per mode, got 3"),
        ([[-1, -2, -3, -4], [-1, -2, -3 + 1j, -4]], r"poles\[1\]: expected complex poles in conjugate pairs"),
    ],
)
def test_bad_poles_are_rejected_with_the_mode_named(testbed_prop, poles, match) -> None:
    with pytest.raises(DesignError, match=match):
        design_mimo(testbed_prop, poles=poles)


@pytest.mark.parametrize("value", [np.int64(10), np.float32(10.0), 10, 10.0])
def test_numpy_scalars_are_scalars_for_the_bandwidth_rule(testbed_prop, value) -> None:
    """Regression: ``np.int64(10)`` was taken for a per-mode list and failed with a bare TypeError."""
    gains = design_mimo(testbed_prop, bandwidth_hz=value, damping_ratio=np.float32(0.75))
    for m in gains.modes:
        np.testing.assert_allclose(np.abs(m.requested), 20 * np.pi, rtol=1e-12)
        np.testing.assert_allclose(-m.requested.real / np.abs(m.requested), 0.75, rtol=1e-6)


def test_bandwidth_per_mode_needs_one_value_per_mode(testbed_prop) -> None:
    with pytest.raises(DesignError, match=r"bandwidth_hz: expected one value per mode \(2 modes\), got 3 values"):
        design_mimo(testbed_prop, bandwidth_hz=[10.0, 20.0, 30.0])


# -------------------------------------------------------------- gains JSON
@pytest.mark.parametrize("design", [design_mimo, design_siso])
def test_gains_json_round_trip(testbed_prop, tmp_path, design) -> None:
    gains = design(testbed_prop, poles=[[-300, -400, -500 + 100j, -500 - 100j], [-40, -60, -80, -100]])
    path = gains.save(tmp_path / "gains.json")
    data = json.loads(path.read_text(encoding="utf-8"))
    assert {"K_P", "K_D", "K_T", "K_S", "lambda_J"} <= set(data)
    back = load_gains(path, n=testbed_prop.n)
    for name in GAIN_NAMES:
        np.testing.assert_array_equal(getattr(back, name), getattr(gains, name))
    assert back.lambda_J == gains.lambda_J
    assert back.method == gains.method and back.joints == gains.joints and back.design == gains.design
    for A, B in ((back.K_c, gains.K_c), (back.D_c, gains.D_c), (back.J_c, gains.J_c)):
        np.testing.assert_array_equal(A, B)
    np.testing.assert_array_equal(back.configuration, gains.configuration)
    assert len(back.groups) == len(gains.groups) and len(back.modes) == len(gains.modes)
    for a, b in zip(back.modes, gains.modes, strict=True):
        np.testing.assert_array_equal(a.poles, b.poles)
        np.testing.assert_array_equal(a.requested, b.requested)
        assert (a.k_P, a.k_D, a.k_T, a.k_S, a.M_Q) == (b.k_P, b.k_D, b.k_T, b.k_S, b.M_Q)
    for a, b in zip(back.groups, gains.groups, strict=True):
        np.testing.assert_array_equal(a.Q, b.Q)
        assert a.indices == b.indices
    # the loaded gains give the same closed loop
    np.testing.assert_array_equal(
        closed_loop_eigenvalues(testbed_prop, back, gravity=False),
        closed_loop_eigenvalues(testbed_prop, gains, gravity=False),
    )


def test_a_file_with_only_the_five_keys_loads(tmp_path, testbed_prop) -> None:
    gains = design_mimo(testbed_prop)
    data = {name: getattr(gains, name).tolist() for name in GAIN_NAMES}
    data["lambda_J"] = gains.lambda_J
    path = tmp_path / "hand.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    back = load_gains(path, n=2)
    assert back.method == "file" and back.joints == ("j1", "j2")
    assert back.K_c is None and back.groups == [] and back.modes == []
    for name in GAIN_NAMES:
        np.testing.assert_array_equal(getattr(back, name), getattr(gains, name))
    # with K_c None the controller uses the robot's own model: same loop as the design
    np.testing.assert_allclose(
        closed_loop_eigenvalues(testbed_prop, back, gravity=False),
        closed_loop_eigenvalues(testbed_prop, gains, gravity=False),
        rtol=1e-12,
    )


def _five_keys() -> dict:
    return {name: np.eye(2).tolist() for name in GAIN_NAMES} | {"lambda_J": 1e-4}


@pytest.mark.parametrize(
    ("edit", "n", "key", "match"),
    [
        (lambda d: d.pop("K_S"), None, "K_S", r"K_S: required key is missing"),
        (lambda d: d.pop("lambda_J"), None, "lambda_J", r"lambda_J: required key is missing"),
        (lambda d: None, 3, "K_P", r"K_P: expected shape \(3, 3\), got shape \(2, 2\)"),
        (lambda d: d.update(K_T=np.eye(3).tolist()), None, "K_T", r"K_T: expected the size of K_P \(2x2\), got 3x3"),
        (lambda d: d["K_D"][0].__setitem__(1, float("nan")), None, "K_D", r"K_D: expected finite values, got nan"),
        (
            lambda d: d.update(lambda_J=-1e-3),
            None,
            "lambda_J",
            r"lambda_J: expected a positive number \[s\^2\], got -0\.001",
        ),
        (lambda d: d.update(lambda_J=0), None, "lambda_J", r"lambda_J: expected a positive number \[s\^2\], got 0"),
        (
            lambda d: d.update(lambda_J="1e-3"),
            None,
            "lambda_J",
            r"lambda_J: expected a positive number \[s\^2\], got '1e-3'",
        ),
        (lambda d: d.update(joints=["a"]), None, "joints", r"joints: expected 2 names, got 1"),
        (
            lambda d: d.update(controller_model={"K": np.eye(2).tolist()}),
            None,
            "controller_model",
            r"expected keys K, D, J",
        ),
    ],
)
def test_bad_gains_files_name_the_key(tmp_path, edit, n, key, match) -> None:
    data = _five_keys()
    edit(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data), encoding="utf-8")  # NaN is written as the (non-standard) token NaN
    with pytest.raises(ModelFileError, match=match) as info:
        load_gains(path, n=n)
    assert info.value.key == key
    assert str(info.value).startswith(f"{path}: {key}: ")


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("[1, 2]", r"bad\.json: expected a JSON object, got list"),
        ("{not json", r"bad\.json: not a readable JSON file"),
    ],
)
def test_unreadable_gains_files(tmp_path, content, match) -> None:
    path = tmp_path / "bad.json"
    path.write_text(content, encoding="utf-8")
    with pytest.raises(ModelFileError, match=match):
        load_gains(path)


@pytest.mark.parametrize(
    ("section", "edit", "match"),
    [
        (
            "groups",
            lambda d: d["groups"][0].pop("Q"),
            r"groups: expected the entries written by Gains\.save \(KeyError: 'Q'\)",
        ),
        (
            "modes",
            lambda d: d["modes"][1].update(poles=[1.0, 2.0]),
            r"modes: expected the entries written by Gains\.save \(TypeError",
        ),
        (
            "modes",
            lambda d: d.update(modes=[{"group": 0}]),
            r"modes: expected the entries written by Gains\.save \(KeyError: 'index'\)",
        ),
    ],
)
def test_a_malformed_design_record_names_its_section(tmp_path, testbed_prop, section, edit, match) -> None:
    """Regression: a broken optional ``groups``/``modes`` section raised a bare KeyError/TypeError."""
    data = design_mimo(testbed_prop).to_dict()
    edit(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(ModelFileError, match=match) as info:
        load_gains(path)
    assert info.value.key == section


def test_a_missing_gains_file(tmp_path) -> None:
    with pytest.raises(ModelFileError, match=r"nope\.json: no such gains file"):
        load_gains(tmp_path / "nope.json")


# ----------------------------------------------------- the design's own record
def test_design_records_its_modes_and_poles(testbed_prop) -> None:
    poles = [[-300, -400, -500 + 100j, -500 - 100j], [-40, -60, -80, -100]]
    gains = design_mimo(testbed_prop, poles=poles)
    assert gains.method == "mimo" and gains.design["rule"] == "poles"
    assert [m.index for m in gains.modes] == [0, 1]
    assert gains.modes[0].M_Q < gains.modes[1].M_Q  # stiffest (fastest) mode first
    for m, p in zip(gains.modes, poles, strict=True):
        np.testing.assert_allclose(m.requested, np.sort_complex(np.asarray(p, dtype=complex)))
        np.testing.assert_allclose(
            m.poles, mode_poles(m.M_Q, gains.lambda_J, m.lambda_D, place_mode(m.M_Q, gains.lambda_J, m.lambda_D, p))
        )
        np.testing.assert_allclose(m.locked_hz, 1 / (2 * np.pi * np.sqrt(m.M_Q)))
    np.testing.assert_array_equal(gains.K_c, testbed_prop.K)
    np.testing.assert_array_equal(gains.configuration, np.zeros(2))


def test_damping_deviation_is_reported_for_the_real_testbed() -> None:
    """The built-in test-bed's D is far from proportional: the design says by how much."""
    tb = flexjoint.load_model("testbed-45")
    (gd,) = design_mimo(tb).groups
    assert gd.damping_deviation > 0.1
    assert gd.lambda_D == pytest.approx(np.trace(np.linalg.solve(tb.K, tb.D)) / 2, rel=1e-12)
