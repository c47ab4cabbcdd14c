"""The robot's sensors: what the controller measures and how it differentiates (part of the robot).

The simulator measures with these values and the design predicts the command noise
they cause (:mod:`flexjoint.design.command_noise`); a model file may set them in its
``sensors:`` section, with the defaults below where it does not::

    sensors:
      encoder_resolution: 2.996e-06   # motor encoder quantum [rad], after the gear; 0 for none
      torque_noise: 0.02              # standard deviation of the torque-sensor noise [N m]; 0 for none
      derivative: filtered            # 'filtered' differences or 'ideal' (true) derivatives
      derivative_cutoff_hz: 1000.0    # cut-off of the first-order derivative filters [Hz]
      link_encoder_resolution: 5.992e-06  # link-side encoder quantum [rad] of a recording; 0 for none

Each resolution and the noise is one value for every joint, or a list of one value per
motor (``encoder_resolution``, in motor order) or per joint (``torque_noise``,
``link_encoder_resolution``, in the order of ``joints``)::

    sensors:
      encoder_resolution: [2.996e-06, 2.996e-06, 1.198e-05]  # the third motor has a 19-bit encoder
      torque_noise: [0.02, 0.02, 0.0]                        # the third joint has no torque noise

A list is kept as a tuple of floats (the settings stay hashable); the per-joint arrays are
:meth:`Sensors.encoder_resolutions`, :meth:`Sensors.torque_noises` and
:meth:`Sensors.link_encoder_resolutions`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from numbers import Real
from typing import Any

import numpy as np

from ..errors import ValidationError

__all__ = ["DERIVATIVES", "LINK_ENCODER_RESOLUTION", "MAX_SENSOR", "PerJoint", "Sensors"]

#: How the controller gets velocities and torque rates.
DERIVATIVES = ("filtered", "ideal")
#: The largest encoder quantum [rad] (six counts a turn), torque-sensor noise [N m] (the range of any torque
#: sensor, as :data:`~flexjoint.model.measurement.MAX_OFFSET`) and link encoder quantum [rad] accepted: 1e300
#: overflowed the noise's variance
MAX_SENSOR = {"encoder_resolution": (1.0, "rad"), "torque_noise": (1e7, "N m"), "link_encoder_resolution": (1.0, "rad")}
#: The default link-side encoder quantum [rad], a 20-bit encoder (the synthetic recordings of identification)
LINK_ENCODER_RESOLUTION = 2.0 * np.pi / 2**20
#: One value for every joint (motor), or one per joint (motor)
PerJoint = float | tuple[float, ...]
# what each per-joint setting has one value of
_ONE_PER = {"encoder_resolution": "motor", "torque_noise": "joint", "link_encoder_resolution": "joint"}


def _is_number(v: object) -> bool:
    return isinstance(v, Real) and not isinstance(v, bool)


@dataclass(frozen=True)
class Sensors:
    """What the controller measures, and how it differentiates.

    Attributes
    ----------
    encoder_resolution : float or tuple of float
        Motor position quantum [rad] (motor coordinates, after the gear); 0 for none. One value for
        every motor, or one per motor (a list is kept as a tuple). Default: a 21-bit encoder, ``2 pi / 2^21``.
    torque_noise : float or tuple of float
        Standard deviation of the torque-sensor noise [N m], white per control period; 0 for none. One
        value for every joint, or one per joint.
    derivative : str
        ``"filtered"`` (differences, first-order low-pass) or ``"ideal"`` (true values).
    derivative_cutoff_hz : float
        Cut-off of the derivative filter [Hz].
    link_encoder_resolution : float or tuple of float
        Link-side position quantum [rad] of a recording (the controller reads no link encoder); 0 for
        none. One value for every joint, or one per joint. Default :data:`LINK_ENCODER_RESOLUTION`.
    """

    encoder_resolution: PerJoint = 2.0 * np.pi / 2**21
    torque_noise: PerJoint = 0.02
    derivative: str = "filtered"
    derivative_cutoff_hz: float = 1000.0
    link_encoder_resolution: PerJoint = LINK_ENCODER_RESOLUTION

    def __post_init__(self) -> None:
        for name in MAX_SENSOR:
            v = getattr(self, name)
            if isinstance(v, np.ndarray):
                v = v.tolist()
            if isinstance(v, (list, tuple)):  # a list of numbers: a tuple of floats (check() refuses others)
                object.__setattr__(self, name, tuple(_as_float(x) for x in v))

    @classmethod
    def ideal(cls) -> Sensors:
        """Exact measurements and derivatives: for checks against an ODE solver."""
        return cls(0.0, 0.0, "ideal", 1000.0, 0.0)

    def check(self, where: str = "sensors", n: int | None = None, joints: Sequence[str] | None = None) -> Sensors:
        """Validate the settings (messages name ``where.<field>``); return ``self``.

        Parameters
        ----------
        where
            Prefix of the names in the messages, e.g. ``"sensors"`` for the model file's entry.
        n
            Number of joints (and motors): a list of another length is refused. ``None``: any length.
        joints
            The joint names, for the messages (``n`` defaults to their number).

        Raises
        ------
        ValidationError
            For an unknown ``derivative``, a negative or non-finite resolution or noise (or one beyond
            :data:`MAX_SENSOR`), a list of them of the wrong length or with such an entry,
            or a cut-off that is not a positive frequency.
        """
        if self.derivative not in DERIVATIVES:
            raise ValidationError(f"{where}.derivative", "'filtered' or 'ideal'", repr(self.derivative))
        if n is None and joints is not None:
            n = len(joints)
        for name, (high, unit) in MAX_SENSOR.items():
            v = getattr(self, name)
            if isinstance(v, tuple):
                if n is not None and len(v) != n:
                    one = _ONE_PER[name]
                    named = "" if joints is None else f" ({', '.join(joints)})"
                    if one == "motor" and joints is not None:
                        named = f", in the order of the joints{named}"
                    expected = f"{n} values, one per {one}{named}"
                    raise ValidationError(f"{where}.{name}", expected, f"{len(v)} value" + "s" * (len(v) != 1))
                if not v:
                    raise ValidationError(f"{where}.{name}", f"one value per {_ONE_PER[name]}", "an empty list")
                for i, x in enumerate(v):
                    _check_value(f"{where}.{name}[{i}]", x, high, unit)
            else:
                _check_value(f"{where}.{name}", v, high, unit)
        f = self.derivative_cutoff_hz
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not (np.isfinite(f) and f > 0.0):
            raise ValidationError(f"{where}.derivative_cutoff_hz", "a positive frequency [Hz]", repr(f))
        return self

    def _per_joint(self, name: str, n: int) -> np.ndarray:
        """The setting ``name`` as an array of shape ``(n,)`` (checked: a list must have ``n`` values)."""
        v = getattr(self, name)
        if isinstance(v, tuple):
            if len(v) != n:
                self.check(n=n)  # raises, naming the setting
            return np.array(v, dtype=float)
        return np.full(n, float(v))

    def encoder_resolutions(self, n: int) -> np.ndarray:
        """The motor encoder quantum of each motor [rad], shape ``(n,)`` (0: none).

        Parameters
        ----------
        n
            Number of motors.

        Raises
        ------
        ValidationError
            When a list of resolutions does not have ``n`` values.
        """
        return self._per_joint("encoder_resolution", n)

    def torque_noises(self, n: int) -> np.ndarray:
        """The standard deviation of each joint's torque-sensor noise [N m], shape ``(n,)`` (0: none).

        Parameters
        ----------
        n
            Number of joints (torque sensors).

        Raises
        ------
        ValidationError
            When a list of noises does not have ``n`` values.
        """
        return self._per_joint("torque_noise", n)

    def link_encoder_resolutions(self, n: int) -> np.ndarray:
        """The link encoder quantum of each joint [rad], shape ``(n,)`` (0: none).

        Parameters
        ----------
        n
            Number of joints.

        Raises
        ------
        ValidationError
            When a list of resolutions does not have ``n`` values.
        """
        return self._per_joint("link_encoder_resolution", n)

    def torque_noise_samples(self, N: int, n: int, seed: int) -> np.ndarray:
        """The torque-sensor noise of a run [N m], shape ``(N, n)``: white, seeded (zeros without noise).

        Each column has its joint's standard deviation (:meth:`torque_noises`); one value for every joint
        draws the same numbers as a list of that value.

        Parameters
        ----------
        N
            Number of samples (control periods).
        n
            Number of torque sensors (joints).
        seed
            Seed of the random generator (``numpy.random.default_rng``): the same seed gives the same draw.
        """
        sigma = self.torque_noises(n)
        if not np.any(sigma > 0):
            return np.zeros((N, n))
        scale = sigma if isinstance(self.torque_noise, tuple) else self.torque_noise
        # ``normal(0, scale)`` draws ``0 + scale z``: the same numbers, scaled in place (one array, not two)
        z = np.random.default_rng(seed).standard_normal((N, n))
        z *= scale
        return z

    def quantise(self, theta_m: np.ndarray) -> np.ndarray:
        """Motor positions [rad] as the encoders read them (the simulation kernel does the same per sample).

        Parameters
        ----------
        theta_m
            Motor positions [rad] in motor coordinates, any shape; with one resolution per motor, the
            motors along the last axis.
        """
        res = self.encoder_resolution
        if not isinstance(res, tuple):
            if res <= 0:
                return theta_m
            return np.asarray(np.round(theta_m / res) * res)
        q = self.encoder_resolutions(np.shape(theta_m)[-1])
        if not np.any(q > 0):
            return theta_m
        step = np.where(q > 0, q, 1.0)
        return np.asarray(np.where(q > 0, np.round(theta_m / step) * step, theta_m))

    def filter_coefficient(self, dt: float) -> float:
        """``1 - exp(-2 pi f_c dt)`` of the first-order derivative filters at the control period ``dt`` [s].

        Parameters
        ----------
        dt
            Control period [s].
        """
        return float(1.0 - np.exp(-2.0 * np.pi * self.derivative_cutoff_hz * dt))

    def to_dict(self) -> dict[str, Any]:
        """The ``sensors:`` entry of a model file (every field; a per-joint setting as a list)."""
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)}


def _plain(v: Any) -> Any:
    """A tuple as a list (YAML and JSON write lists); anything else as it is."""
    return list(v) if isinstance(v, tuple) else v


def _as_float(x: Any) -> Any:
    """A number as a float (an integer beyond the float range, and anything else, as it is: check() refuses it)."""
    if not _is_number(x):
        return x
    try:
        return float(x)
    except OverflowError:
        return x


def _check_value(key: str, v: object, high: float, unit: str) -> None:
    """Refuse anything but a finite number from 0 to ``high`` [``unit``], naming ``key``."""
    if not _is_number(v):
        raise ValidationError(key, "a non-negative value", repr(v))
    try:
        x = float(v)  # type: ignore[arg-type]
    except OverflowError:  # an integer beyond the float range
        x = np.inf
    if not (np.isfinite(x) and x >= 0.0):
        raise ValidationError(key, "a non-negative value", repr(v))
    if x > high:
        raise ValidationError(key, f"a value up to {high:g} {unit}", repr(v))
