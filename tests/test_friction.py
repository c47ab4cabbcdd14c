"""Motor friction, eq. 14 of [LeTien2007] as corrected in flexjoint.model.friction."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from flexjoint import ShapeError, ValidationError
from flexjoint.model import Friction
from strategies import log_uniform, vectors


@st.composite
def frictions(draw: st.DrawFn) -> Friction:
    n = draw(st.integers(1, 4))
    return Friction.create(
        draw(vectors(n, 0.0, 5.0)),
        draw(vectors(n, 0.0, 5.0)),
        draw(vectors(n, 0.0, 0.5)),
        draw(log_uniform(1e-5, 1e-1)),
    )


@st.composite
def cases(draw: st.DrawFn) -> tuple[Friction, np.ndarray, np.ndarray, np.ndarray]:
    """A friction, velocities in units of the stick band, drive torques, joint torques."""
    f = draw(frictions())
    v = draw(vectors(f.n, -10.0, 10.0))
    return f, v, draw(vectors(f.n, -20.0, 20.0)), draw(vectors(f.n, -50.0, 50.0))


def slipping(f: Friction, v: np.ndarray) -> np.ndarray:
    """Velocities out of the stick band (at least 1.01 epsilon), same signs as ``v``."""
    sign = np.where(v < 0.0, -1.0, 1.0)
    return sign * f.stick_velocity * (1.01 + np.abs(v))


def sticking(f: Friction, v: np.ndarray) -> np.ndarray:
    """Velocities inside the stick band, ``|v| <= epsilon``."""
    return f.stick_velocity * np.clip(v / 10.0, -1.0, 1.0)


@given(cases(), st.floats(0.0, 5.0))
def test_slip_is_coulomb_plus_viscous_and_continuous_in_velocity(case: tuple, dv: float) -> None:
    f, v, drive, tau_m = case
    v1 = slipping(f, v)
    v2 = v1 + np.sign(v1) * dv * f.stick_velocity  # further out, same side of the band
    c = f.coulomb + f.load * np.abs(tau_m)
    t1 = f.torque(v1, drive, tau_m)
    np.testing.assert_allclose(t1, c * np.sign(v1) + f.viscous * v1, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(t1, f.slip_torque(v1, tau_m), rtol=1e-12, atol=1e-15)
    # on one side of the band the friction is affine in v with slope f_v: continuous
    t2 = f.torque(v2, drive, tau_m)
    assert np.all(np.abs((t2 - t1) - f.viscous * (v2 - v1)) <= 1e-12 * (1.0 + np.abs(t1) + np.abs(t2)))


@given(cases())
def test_slip_does_not_depend_on_the_drive(case: tuple) -> None:
    f, v, drive, tau_m = case
    v = slipping(f, v)
    np.testing.assert_array_equal(f.torque(v, drive, tau_m), f.torque(v, -3.0 * drive + 1.0, tau_m))


@given(cases())
def test_slip_is_dissipative(case: tuple) -> None:
    f, v, drive, tau_m = case
    v = slipping(f, v)
    t = f.torque(v, drive, tau_m)
    assert np.all(t * v >= 0.0)
    assert np.all(np.abs(t) >= f.breakaway(tau_m))  # never less than the breakaway level


@given(cases())
def test_friction_is_odd_in_velocity_and_drive_and_even_in_load(case: tuple) -> None:
    f, v, drive, tau_m = case
    for vel in (slipping(f, v), sticking(f, v)):
        t = f.torque(vel, drive, tau_m)
        np.testing.assert_array_equal(f.torque(-vel, -drive, tau_m), -t)
        np.testing.assert_array_equal(f.torque(vel, drive, -tau_m), t)
        np.testing.assert_array_equal(f.torque(-vel, -drive, -tau_m), -t)


@given(cases(), st.floats(-0.999, 0.999))
def test_stick_holds_the_motor_below_breakaway(case: tuple, s: float) -> None:
    f, v, _, tau_m = case
    c = f.breakaway(tau_m)
    drive = s * c
    t = f.torque(sticking(f, v), drive, tau_m)
    np.testing.assert_array_equal(t, drive)  # friction balances the drive: no net torque
    np.testing.assert_array_equal(drive - t, 0.0)


@given(cases(), st.floats(1.001, 10.0), st.floats(1e-3, 1.0))
def test_stick_saturates_at_breakaway_above_it(case: tuple, s: float, offset: float) -> None:
    f, v, drive, tau_m = case
    c = f.breakaway(tau_m)
    sign = np.where(drive < 0.0, -1.0, 1.0)
    drive = sign * (s * c + offset)  # strictly above the breakaway level
    t = f.torque(sticking(f, v), drive, tau_m)
    np.testing.assert_allclose(t, sign * (f.coulomb + f.load * np.abs(tau_m)), rtol=1e-15)
    net = drive - t
    assert np.all(net * sign > 0.0)  # the rest breaks the motor away, in the drive's direction


@given(cases(), st.floats(-1.0, 1.0))
def test_stick_does_not_depend_on_velocity_inside_the_band(case: tuple, w: float) -> None:
    f, v, drive, tau_m = case
    np.testing.assert_array_equal(
        f.torque(sticking(f, v), drive, tau_m), f.torque(w * f.stick_velocity * np.ones(f.n), drive, tau_m)
    )


@given(cases(), vectors(4, -1.0, 1.0))
def test_stick_is_continuous_in_the_drive(case: tuple, dd: np.ndarray) -> None:
    f, v, drive, tau_m = case
    d2 = drive + dd[: f.n]
    vel = sticking(f, v)
    t1 = f.torque(vel, drive, tau_m)
    t2 = f.torque(vel, d2, tau_m)
    assert np.all(np.abs(t2 - t1) <= np.abs(d2 - drive) + 1e-12)  # 1-Lipschitz: no jump
    assert np.all(np.abs(t1) <= f.breakaway(tau_m))


def test_stick_band_edge_belongs_to_stick() -> None:
    f = Friction.create([1.0], [2.0], stick_velocity=0.01)
    assert f.torque(np.array([0.01]), np.array([0.3]), np.array([0.0]))[0] == 0.3
    assert f.torque(np.array([0.0101]), np.array([0.3]), np.array([0.0]))[0] == pytest.approx(1.0202)


def test_load_dependent_breakaway() -> None:
    f = Friction.create([1.0, 2.0], [0.0, 0.0], [0.1, 0.2])
    np.testing.assert_allclose(f.breakaway(np.array([-10.0, 5.0])), [2.0, 3.0])


def test_defaults_and_no_friction() -> None:
    f = Friction.create([1.0, 0.0], [0.5, 0.0])
    np.testing.assert_array_equal(f.load, [0.0, 0.0])
    assert f.stick_velocity == 1e-3
    assert f.n == 2
    assert not f.is_zero()
    z = Friction.none(3)
    assert z.is_zero()
    assert z.n == 3
    np.testing.assert_array_equal(z.torque(np.array([1.0, 0.0, -1.0]), np.ones(3), np.ones(3)), 0.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"coulomb": [-1.0], "viscous": [0.0]},
            r"^friction\.coulomb: expected non-negative values, got -1 at index 0$",
        ),
        ({"coulomb": [1.0], "viscous": [0.0, -2.0]}, r"^friction\.viscous: expected shape \(1,\), got shape \(2,\)$"),
        (
            {"coulomb": [1.0, 1.0], "viscous": [0.0, -2.0]},
            r"^friction\.viscous: expected non-negative values, got -2 at index 1$",
        ),
        ({"coulomb": [1.0], "viscous": [0.0], "load": [-0.1]}, r"^friction\.load: expected non-negative values"),
        (
            {"coulomb": [1.0], "viscous": [0.0], "stick_velocity": 0.0},
            r"^friction\.stick_velocity: expected a stick band from 1e-09 to 1 rad/s \(below, no integrator step "
            r"resolves it; above, a motor sticks while it turns\), got 0$",
        ),
        (
            {"coulomb": [1.0], "viscous": [0.0], "stick_velocity": 2.0},
            r"^friction\.stick_velocity: expected a stick band from 1e-09 to 1 rad/s .*, got 2$",
        ),
        (
            {"coulomb": [1.0], "viscous": [0.0], "stick_velocity": float("nan")},
            r"^friction\.stick_velocity: expected finite values, got nan",
        ),
        ({"coulomb": [1.0], "viscous": [0.0], "n": 2}, r"^friction\.coulomb: expected shape \(2,\), got shape \(1,\)$"),
    ],
)
def test_bad_parameters_are_rejected(kwargs: dict, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        Friction.create(**kwargs)


def test_shape_errors_are_shape_errors() -> None:
    with pytest.raises(ShapeError, match=r"^friction\.load: expected shape \(1,\)"):
        Friction.create([1.0], [1.0], [[0.1]])
