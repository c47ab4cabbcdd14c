"""The robot's sensors: what the controller measures and how it differentiates (part of the robot).

The simulator measures with these values and the design predicts the command noise
they cause (:mod:`flexjoint.design.command_noise`); a model file may set them in its
``sensors:`` section, with the defaults below where it does not::

    sensors:
      encoder_resolution: 2.996e-06   # motor encoder quantum [rad], after the gear; 0 for none
      torque_noise: 0.02              # standard deviation of the torque-sensor noise [N m]; 0 for none
      derivative: filtered            # 'filtered' differences or 'ideal' (true) derivatives
      derivative_cutoff_hz: 1000.0    # cut-off of the first-order derivative filters [Hz]
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..errors import ValidationError

__all__ = ["DERIVATIVES", "MAX_SENSOR", "Sensors"]

#: How the controller gets velocities and torque rates.
DERIVATIVES = ("filtered", "ideal")
#: The largest encoder quantum [rad] (six counts a turn) and torque-sensor noise [N m] (the range of any torque
#: sensor, as :data:`~flexjoint.model.measurement.MAX_OFFSET`) accepted: 1e300 overflowed the noise's variance
MAX_SENSOR = {"encoder_resolution": (1.0, "rad"), "torque_noise": (1e7, "N m")}


@dataclass(frozen=True)
class Sensors:
    """What the controller measures, and how it differentiates.

    Attributes
    ----------
    encoder_resolution : float
        Motor position quantum [rad] (motor coordinates, after the gear); 0 for none.
        Default: a 21-bit encoder, ``2 pi / 2^21``.
    torque_noise : float
        Standard deviation of the torque-sensor noise [N m], white per control period; 0 for none.
    derivative : str
        ``"filtered"`` (differences, first-order low-pass) or ``"ideal"`` (true values).
    derivative_cutoff_hz : float
        Cut-off of the derivative filter [Hz].
    """

    encoder_resolution: float = 2.0 * np.pi / 2**21
    torque_noise: float = 0.02
    derivative: str = "filtered"
    derivative_cutoff_hz: float = 1000.0

    @classmethod
    def ideal(cls) -> Sensors:
        """Exact measurements and derivatives: for checks against an ODE solver."""
        return cls(0.0, 0.0, "ideal", 1000.0)

    def check(self, where: str = "sensors") -> Sensors:
        """Validate the settings (messages name ``where.<field>``); return ``self``.

        Parameters
        ----------
        where
            Prefix of the names in the messages, e.g. ``"sensors"`` for the model file's entry.

        Raises
        ------
        ValidationError
            For an unknown ``derivative``, a negative or non-finite resolution or noise (or one beyond
            :data:`MAX_SENSOR`),
            or a cut-off that is not a positive frequency.
        """
        if self.derivative not in DERIVATIVES:
            raise ValidationError(f"{where}.derivative", "'filtered' or 'ideal'", repr(self.derivative))
        for name, (high, unit) in MAX_SENSOR.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (np.isfinite(v) and v >= 0.0):
                raise ValidationError(f"{where}.{name}", "a non-negative value", repr(v))
            if v > high:
                raise ValidationError(f"{where}.{name}", f"a value up to {high:g} {unit}", repr(v))
        f = self.derivative_cutoff_hz
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not (np.isfinite(f) and f > 0.0):
            raise ValidationError(f"{where}.derivative_cutoff_hz", "a positive frequency [Hz]", repr(f))
        return self

    def torque_noise_samples(self, N: int, n: int, seed: int) -> np.ndarray:
        """The torque-sensor noise of a run [N m], shape ``(N, n)``: white, seeded (zeros without noise).

        Parameters
        ----------
        N
            Number of samples (control periods).
        n
            Number of torque sensors (joints).
        seed
            Seed of the random generator (``numpy.random.default_rng``): the same seed gives the same draw.
        """
        if self.torque_noise <= 0:
            return np.zeros((N, n))
        return np.random.default_rng(seed).normal(0.0, self.torque_noise, (N, n))

    def quantise(self, theta_m: np.ndarray) -> np.ndarray:
        """Motor positions [rad] as the encoder reads them (the simulation kernel does the same per sample).

        Parameters
        ----------
        theta_m
            Motor positions [rad] in motor coordinates, any shape.
        """
        if self.encoder_resolution <= 0:
            return theta_m
        return np.asarray(np.round(theta_m / self.encoder_resolution) * self.encoder_resolution)

    def filter_coefficient(self, dt: float) -> float:
        """``1 - exp(-2 pi f_c dt)`` of the first-order derivative filters at the control period ``dt`` [s].

        Parameters
        ----------
        dt
            Control period [s].
        """
        return float(1.0 - np.exp(-2.0 * np.pi * self.derivative_cutoff_hz * dt))

    def to_dict(self) -> dict[str, Any]:
        """The ``sensors:`` entry of a model file (every field)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}
