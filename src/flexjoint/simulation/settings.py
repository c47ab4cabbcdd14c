"""How a simulated run is made, besides the robot, the controller and the scenario: one frozen record.

A :class:`SimulationSettings` bundles the options of the simulated loop (the controller's rate and the
integrator's substeps, the plant's friction and its compensation, the sensors, the torque limits, the
seed, the size bound of a run), as Drake bundles a simulator's options in one configuration struct. It
checks itself when it is made, so that a run, a batch, a comparison and a robustness study refuse a bad
option with the same message before any work; :func:`~flexjoint.simulation.simulate`,
:func:`~flexjoint.simulation.simulate_batch`, :func:`~flexjoint.reports.compare.compare` and
:func:`~flexjoint.robustness.robustness` take it, and their keyword options build or override it
(:func:`with_options`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np

from .._checks import MAX_RUN_BYTES, check_samples, check_seed
from .._modes import Compensation, Integration
from ..errors import ValidationError
from ..model.sensors import Sensors
from ..runtime.collision import CollisionDetection

__all__ = [
    "BYTES_PER_PERIOD_AND_JOINT",
    "COMPENSATIONS",
    "DEFAULT_COMPENSATION",
    "MAX_RATE_HZ",
    "MAX_SUBSTEPS",
    "SETTINGS_FIELDS",
    "SimulationSettings",
    "check_simulation_options",
    "with_options",
]

COMPENSATIONS = tuple(Compensation.names())
#: The friction compensation of :func:`~flexjoint.simulation.simulate`, the command line and
#: :func:`~flexjoint.reports.compare.compare` when none is given: the friction observer, as the robot runs it.
DEFAULT_COMPENSATION = "observer"

#: The memory of one control period of a run [bytes per joint]: the loop's records and inputs, the
#: result's signals and their table (what :meth:`SimulationSettings.check_run` bounds)
BYTES_PER_PERIOD_AND_JOINT = 8 * 48
#: The fastest controller rate simulated [Hz]
MAX_RATE_HZ = 1e6
#: The most Runge-Kutta steps per period
MAX_SUBSTEPS = 1000


@dataclass(frozen=True)
class SimulationSettings:
    """Everything a simulated run needs besides the robot, the controller and the scenario.

    Checked when made (a :class:`~flexjoint.errors.ValidationError` naming the field); change one
    field with :func:`dataclasses.replace`, which checks again.

    Attributes
    ----------
    rate_hz : float
        Controller rate [Hz] (at most :data:`MAX_RATE_HZ`); the command is held between samples.
    substeps : int
        Runge-Kutta steps per control period (1 to :data:`MAX_SUBSTEPS`) where a motor's friction switches
        (it sticks, reverses or breaks away: the resolution of stiction), and in every period with
        ``smooth_substeps=None``.
    friction : bool
        Include the model's motor friction (eq. 14) in the plant.
    compensation : Compensation
        ``"none"``, ``"exact"`` (the true friction cancelled) or ``"observer"`` (default,
        :data:`DEFAULT_COMPENSATION`); a plain string is accepted.
    observer_bandwidth_hz : float
        Bandwidth of the friction observer [Hz].
    sensors : Sensors or None
        Measurement model; ``None`` for the robot's own (``robot.sensors``, from its model file).
    torque_limits : bool
        Saturate the command at the motors' torque limits (when the model has them).
    gravity_compensation : bool
        Use ``g(q_d)`` in ``theta_d`` and the feed-forward (eq. 33, 39).
    seed : int
        Seed of every random draw of the run (a non-negative integer).
    integration : Integration or None
        For a configuration-dependent rigid body (a URDF): ``"fast"``, ``"exact"`` or ``"per-period"``
        (docs/simulation.md); ``None`` for the default (``"fast"`` when a C compiler is present).
        Ignored for a constant-inertia robot.
    max_run_bytes : float
        The most memory the arrays of one run may take [bytes]; a longer run is refused before it starts
        (:meth:`check_run`).
    collision : CollisionDetection or None
        Estimate the external torque and detect collisions (:mod:`flexjoint.simulation.collision`): the result's
        ``tau_ext_estimate`` and ``metadata["collision"]``; ``None`` for none.
    friction_feedforward : bool
        With the feed-forward (``simulate(..., feedforward=True)``), add the model's friction along the reference
        velocity (:func:`~flexjoint.runtime.feedforward.friction_feedforward`; default on) where the plant has
        friction and it is not cancelled exactly: the observer then estimates what the feed-forward leaves.
    smooth_substeps : int or None
        Runge-Kutta steps of a period in which no motor's friction switches (default 1), raised where the
        plant's fastest mode needs more, at most ``substeps``; ``None`` for ``substeps`` in every period.

    Examples
    --------
    >>> from flexjoint.simulation import SimulationSettings
    >>> s = SimulationSettings(rate_hz=4000.0, compensation="exact")
    >>> s.compensation, s.substeps
    (<Compensation.EXACT: 'exact'>, 2)
    """

    rate_hz: float = 3000.0
    substeps: int = 2
    friction: bool = True
    compensation: Compensation = Compensation.OBSERVER  # DEFAULT_COMPENSATION
    observer_bandwidth_hz: float = 20.0
    sensors: Sensors | None = None
    torque_limits: bool = True
    gravity_compensation: bool = True
    seed: int = 0
    integration: Integration | None = None
    max_run_bytes: float = MAX_RUN_BYTES
    collision: CollisionDetection | None = None
    friction_feedforward: bool = True
    smooth_substeps: int | None = 1

    def __post_init__(self) -> None:
        if self.sensors is not None:
            self.sensors.check()
        set_ = object.__setattr__
        set_(self, "compensation", Compensation.parse(self.compensation, "compensation"))
        rate = self.rate_hz
        if not (np.isfinite(rate) and rate > 0.0):
            raise ValidationError("rate_hz", "a positive controller rate [Hz]", repr(rate))
        if rate > MAX_RATE_HZ:
            raise ValidationError("rate_hz", f"a controller rate up to {MAX_RATE_HZ:g} Hz", repr(rate))
        substeps = self.substeps
        if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
            raise ValidationError("substeps", "at least 1", repr(substeps))
        if substeps > MAX_SUBSTEPS:
            raise ValidationError("substeps", f"at most {MAX_SUBSTEPS}", repr(substeps))
        smooth = self.smooth_substeps
        if smooth is not None and (isinstance(smooth, bool) or not isinstance(smooth, (int, np.integer))
                                   or not 1 <= smooth <= MAX_SUBSTEPS):  # fmt: skip
            raise ValidationError("smooth_substeps", f"None or an integer from 1 to {MAX_SUBSTEPS}", repr(smooth))
        if smooth is not None:
            set_(self, "smooth_substeps", int(smooth))
        check_seed(self.seed)
        bw = self.observer_bandwidth_hz
        if not (np.isfinite(bw) and bw > 0.0):
            raise ValidationError("observer_bandwidth_hz", "a positive bandwidth [Hz]", repr(bw))
        if self.integration is not None:
            set_(self, "integration", Integration.parse(self.integration, "integration"))
        limit = self.max_run_bytes
        if (
            isinstance(limit, bool)
            or not isinstance(limit, (int, float, np.number))
            or not (np.isfinite(limit) and limit > 0.0)
        ):
            raise ValidationError("max_run_bytes", "a positive number of bytes", repr(limit))
        if self.collision is not None and not isinstance(self.collision, CollisionDetection):
            raise ValidationError("collision", "a CollisionDetection or None", type(self.collision).__name__)
        for name, kind in (("rate_hz", float), ("substeps", int), ("observer_bandwidth_hz", float), ("seed", int),
                           ("max_run_bytes", float)):  # fmt: skip
            set_(self, name, kind(getattr(self, name)))
        for name in ("friction", "torque_limits", "gravity_compensation", "friction_feedforward"):
            set_(self, name, bool(getattr(self, name)))

    @property
    def dt(self) -> float:
        """The control period ``1 / rate_hz`` [s]."""
        return 1.0 / self.rate_hz

    def feeds_friction_forward(self, feedforward: bool) -> bool:
        """Whether a run with ``feedforward`` adds the friction feed-forward: asked for, and a plant with friction
        not cancelled exactly (``compensation`` ``"observer"`` or ``"none"``).

        Parameters
        ----------
        feedforward
            The run tracks a reference with the feed-forward.
        """
        return bool(feedforward and self.friction_feedforward and self.friction
                    and self.compensation is not Compensation.EXACT)  # fmt: skip

    @property
    def observer(self) -> bool:
        """Whether the friction observer runs: the ``"observer"`` compensation of a plant with friction."""
        return self.compensation is Compensation.OBSERVER and self.friction

    def check_run(self, duration: float, n: int) -> int:
        """The control periods of a run of ``duration`` [s] with ``n`` joints, refused (``duration`` named) when
        its arrays would take more than :attr:`max_run_bytes` (:func:`~flexjoint._checks.check_samples`).

        Parameters
        ----------
        duration
            The run's length [s] (a scenario's ``duration``).
        n
            The robot's number of joints; a run takes :data:`BYTES_PER_PERIOD_AND_JOINT` times ``n`` bytes per
            control period.

        Returns
        -------
        int
            The number of samples, ``floor(duration * rate_hz) + 1``.

        Raises
        ------
        ValidationError
            Naming ``duration``, for a run over :attr:`max_run_bytes` or a ``duration * rate_hz`` that is not
            finite.
        """
        return check_samples(duration, self.rate_hz, BYTES_PER_PERIOD_AND_JOINT * n, max_bytes=self.max_run_bytes)

    def to_dict(self) -> dict[str, Any]:
        """The settings as plain data (the modes as their names, the sensors as a mapping or ``None``)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["compensation"] = str(self.compensation)
        out["integration"] = None if self.integration is None else str(self.integration)
        out["sensors"] = None if self.sensors is None else self.sensors.to_dict()
        out["collision"] = None if self.collision is None else asdict(self.collision)
        return out


#: The names of the settings' fields, in order (the keyword options that build them).
SETTINGS_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(SimulationSettings))


def with_options(settings: SimulationSettings | None, options: Mapping[str, Any], caller: str) -> SimulationSettings:
    """``settings`` (default :class:`SimulationSettings`) with the fields in ``options`` replaced.

    Raises
    ------
    TypeError
        For an option that is no field, as Python does for an unknown keyword of ``caller``.
    ValidationError
        For a bad value (:class:`SimulationSettings`).
    """
    for name in options:
        if name not in SETTINGS_FIELDS:
            raise TypeError(f"{caller}() got an unexpected keyword argument {name!r}")
    if settings is None:
        return SimulationSettings(**options)
    if not isinstance(settings, SimulationSettings):
        raise ValidationError("settings", "a SimulationSettings", type(settings).__name__)
    return replace(settings, **options) if options else settings


def check_simulation_options(
    *,
    compensation: str = DEFAULT_COMPENSATION,
    rate_hz: float = 3000.0,
    substeps: int = 2,
    observer_bandwidth_hz: float = 20.0,
    seed: int = 0,
    duration: float | None = None,
    n: int = 1,
) -> None:
    """Validate the loop options of :func:`~flexjoint.simulation.simulate` (the command line checks them before it
    starts): :class:`SimulationSettings` made of them; with ``duration`` [s] and ``n`` joints, the run's size
    too (:meth:`SimulationSettings.check_run`)."""
    settings = SimulationSettings(
        compensation=Compensation.parse(compensation, "compensation"), rate_hz=rate_hz, substeps=substeps,
        observer_bandwidth_hz=observer_bandwidth_hz, seed=seed,
    )  # fmt: skip
    if duration is not None:
        settings.check_run(duration, n)
