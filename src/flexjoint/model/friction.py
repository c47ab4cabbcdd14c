"""Motor-side friction, eq. 14 of [LeTien2007], as corrected here.

As printed, eq. 14 switches on the motor *position* and writes the stick branch
as a ``Min``. Read physically (and as in the reference [1] of the paper) it is a
Coulomb + viscous + load-dependent friction on the motor *velocity*, with a
stick band:

* slip, ``|dtheta_m| > epsilon``::

      tau_fric = (f_c + mu |tau_m|) sign(dtheta_m) + f_v dtheta_m

* stick, ``|dtheta_m| <= epsilon``: friction balances the torque that drives the
  rotor, up to the breakaway level ``f_c + mu |tau_m|``::

      tau_fric = sat(tau_drive, f_c + mu |tau_m|)

  with ``sat(x, c) = clip(x, -c, c)``. ``tau_drive`` is the net torque on the rotor
  apart from friction (motor torque minus the joint's reaction, eq. 4), not the
  bare command ``u_m`` that the printed text writes: a motor held against a
  loaded spring would otherwise be treated as free.

Everything is per motor, in motor coordinates: velocities [rad/s], torques [N m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import FloatArray, as_vector, check_positive, check_range
from ..errors import ValidationError

__all__ = ["Friction"]


#: The stick band's accepted half-width [rad/s]
STICK_VELOCITY_RANGE = (1e-9, 1.0)


@dataclass(frozen=True, eq=False)
class Friction:
    """Friction of eq. 14 for ``n`` motors (motor coordinates).

    Parameters
    ----------
    coulomb
        ``f_c`` [N m], shape ``(n,)``, non-negative.
    viscous
        ``f_v`` [N m s/rad], shape ``(n,)``, non-negative.
    load
        ``mu`` [-], load-dependent coefficient on ``|tau_m|``, shape ``(n,)``, non-negative.
    stick_velocity
        ``epsilon`` [rad/s], half-width of the stick band, in :data:`STICK_VELOCITY_RANGE`.
    """

    coulomb: FloatArray
    viscous: FloatArray
    load: FloatArray
    stick_velocity: float = 1e-3

    @classmethod
    def create(
        cls,
        coulomb: object,
        viscous: object,
        load: object | None = None,
        stick_velocity: float = 1e-3,
        n: int | None = None,
    ) -> Friction:
        """Validate the parameters and build a :class:`Friction`.

        Parameters
        ----------
        coulomb
            ``f_c`` [N m], shape ``(n,)``, non-negative.
        viscous
            ``f_v`` [N m s/rad], shape ``(n,)``, non-negative.
        load
            ``mu`` [-], shape ``(n,)``, non-negative; default zeros (no load-dependent friction).
        stick_velocity
            ``epsilon`` [rad/s], half-width of the stick band, in :data:`STICK_VELOCITY_RANGE`.
        n
            Number of motors the vectors must have; default the length of ``coulomb``.
        """
        f_c = check_positive(as_vector(coulomb, "friction.coulomb", n), "friction.coulomb", allow_zero=True)
        n = f_c.shape[0]
        f_v = check_positive(as_vector(viscous, "friction.viscous", n), "friction.viscous", allow_zero=True)
        mu = np.zeros(n) if load is None else as_vector(load, "friction.load", n)
        check_positive(mu, "friction.load", allow_zero=True)
        check_range(f_c, "friction.coulomb", "a Coulomb friction", "N m", 1e6)
        check_range(f_v, "friction.viscous", "a viscous friction", "N m s/rad", 1e6)
        check_range(mu, "friction.load", "a load-dependent friction coefficient", "-", 10.0)
        eps = float(as_vector(stick_velocity, "friction.stick_velocity", 1)[0])
        if not STICK_VELOCITY_RANGE[0] <= eps <= STICK_VELOCITY_RANGE[1]:
            lo, hi = STICK_VELOCITY_RANGE
            expected = (f"a stick band from {lo:g} to {hi:g} rad/s (below, no integrator step resolves it; above, "
                        "a motor sticks while it turns)")  # fmt: skip
            raise ValidationError("friction.stick_velocity", expected, f"{eps:g}")
        return cls(f_c, f_v, mu, eps)

    @classmethod
    def none(cls, n: int) -> Friction:
        """No friction on ``n`` motors.

        Parameters
        ----------
        n
            Number of motors.
        """
        z = np.zeros(n)
        return cls(z, z.copy(), z.copy(), 1e-3)

    @property
    def n(self) -> int:
        """Number of motors."""
        return int(self.coulomb.shape[0])

    def breakaway(self, tau_m: FloatArray) -> FloatArray:
        """Breakaway (static) friction level ``f_c + mu |tau_m|`` [N m], shape ``(n,)``.

        Parameters
        ----------
        tau_m
            Joint torques in motor coordinates [N m], shape ``(n,)``, for the load term.
        """
        return self.coulomb + self.load * np.abs(tau_m)

    def slip_torque(self, dtheta_m: FloatArray, tau_m: FloatArray) -> FloatArray:
        """Friction while slipping, ``(f_c + mu|tau_m|) sign(v) + f_v v`` [N m], shape ``(n,)``.

        Parameters
        ----------
        dtheta_m
            Motor velocities ``v`` [rad/s], shape ``(n,)``.
        tau_m
            Joint torques in motor coordinates [N m], shape ``(n,)``, for the load term.
        """
        return self.breakaway(tau_m) * np.sign(dtheta_m) + self.viscous * dtheta_m

    def torque(self, dtheta_m: FloatArray, tau_drive: FloatArray, tau_m: FloatArray) -> FloatArray:
        """Friction torque of eq. 14 (corrected) [N m], shape ``(n,)``.

        Parameters
        ----------
        dtheta_m
            Motor velocities [rad/s], shape ``(n,)``.
        tau_drive
            Net torque on each rotor apart from friction [N m], shape ``(n,)``; used in
            the stick band only.
        tau_m
            Joint torques in motor coordinates [N m], shape ``(n,)``, for the load term.

        Returns
        -------
        numpy.ndarray
            Friction torque opposing motion, shape ``(n,)``.
        """
        c = self.breakaway(tau_m)
        stick = np.abs(dtheta_m) <= self.stick_velocity
        return np.where(stick, np.clip(tau_drive, -c, c), c * np.sign(dtheta_m) + self.viscous * dtheta_m)

    def is_zero(self) -> bool:
        """True when every coefficient is zero (no friction at all)."""
        return not (np.any(self.coulomb) or np.any(self.viscous) or np.any(self.load))
