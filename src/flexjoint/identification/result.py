"""The result of an identification: the parameters with their standard errors, the identified robot, and
the uncertainty they give a robustness study (:func:`uncertainty_from_identification`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._checks import FloatArray
from ..errors import ValidationError
from ..model.robot import FlexibleJointRobot
from ..model.uncertainty import Uncertainty
from .advice import ExperimentAdvice
from .data import Measurements

__all__ = ["Identification", "Parameter", "uncertainty_from_identification"]


@dataclass(frozen=True)
class Parameter:
    """One identified parameter.

    Attributes
    ----------
    name : str
        ``K[j4,j5]``, ``J_m[1]``, ...
    value, std_error : float
        Estimate and its standard error, in ``unit``.
    unit : str
    excited : bool
        The data determine it (relative standard error below 10 %, or the estimate is
        consistent with zero and so is the truth it bounds; for an offset or a delay,
        a standard error below ``resolution``).
    resolution : float or None
        The standard error [``unit``] that determines an offset or a delay; None for the
        joint parameters, which are judged relative to their value.
    """

    name: str
    value: float
    std_error: float
    unit: str
    excited: bool
    resolution: float | None = None


@dataclass(eq=False)
class Identification:
    """Identified parameters, the identified robot (with its measurement chain) and what to watch out for."""

    #: Every identified parameter with its estimate, standard error and unit.
    parameters: list[Parameter]
    #: The model with the identified values (and its measurement chain: offsets, delays).
    robot: FlexibleJointRobot
    #: What to watch out for, one sentence each (a failed residual check, a poorly excited parameter).
    warnings: list[str] = field(default_factory=list)
    #: Samples left out at each end, where the zero-phase filter starts up (and the delays shift).
    edge_samples: int = 0
    #: ``tau_j`` -> torque-sensor offset [N m] (empty when not estimated).
    offsets: dict[str, float] = field(default_factory=dict)
    #: ``theta_m_k`` / ``tau_j`` / ``q_j`` -> delay [s] against the commanded current (empty when not estimated).
    delays_s: dict[str, float] = field(default_factory=dict)
    #: False when a residual check failed or a delay reached its bound: the standard errors count noise only.
    trustworthy: bool = True
    #: ``tau_j`` -> in-band over noise-floor power of the elasticity residual (1 for white; None: not measurable).
    residual_colour: dict[str, float | None] = field(default_factory=dict)
    #: The excitation band of the data [Hz], read off the current.
    band_hz: tuple[float, float] = (0.0, 0.0)
    #: What excitation would determine the poorly excited parameters (None when every one is).
    advice: ExperimentAdvice | None = None
    #: ``tau - o - K Delta`` on the samples inside the edges [N m], shape ``(N - 2 edge, n)``: what the
    #: whiteness check looks at (:func:`~flexjoint.identification.residuals.plot_residuals`).
    elastic_residual: FloatArray | None = None
    #: The sample rate of the data [Hz].
    rate_hz: float = 0.0
    #: The record as fitted: the measurements given, with any faulty span left out as a gap
    #: (:mod:`flexjoint.identification.faults`); what to validate the identified model on.
    record: Measurements | None = None

    def get(self, name: str) -> Parameter:
        """A parameter by name.

        Parameters
        ----------
        name
            The parameter's name as listed in :attr:`parameters` (``K[j4,j5]``, ``J_m[1]``, ...).

        Returns
        -------
        Parameter

        Raises
        ------
        ValidationError
            When no parameter has that name (the message lists the names there are).
        """
        for p in self.parameters:
            if p.name == name:
                return p
        raise ValidationError("name", f"one of {[p.name for p in self.parameters]}", repr(name))

    def check_finite(self) -> Identification:
        """Refuse an identification whose parameters, offsets, delays or identified model hold NaN or
        infinity, naming the first such entry; return ``self``.

        A standard error that is not finite is allowed: the data do not determine that parameter,
        and the report says ``undefined`` for it (:attr:`Parameter.excited` is then False).

        Returns
        -------
        Identification
            ``self``.

        Raises
        ------
        ValidationError
            Naming the parameter (``K[j4,j4]``, ``offset[tau_1]``, ...) or the model entry.
        """
        from .._output import _first_nonfinite
        from ..model.io import model_to_dict

        for p in self.parameters:
            if not np.isfinite(p.value):
                raise ValidationError(f"identified parameter {p.name}",
                                      "a finite value (the fit is undefined: the data cannot determine it)",
                                      f"{p.value}")  # fmt: skip
        for what, values in (("offset", self.offsets), ("delay", self.delays_s)):
            for k, v in values.items():
                if not np.isfinite(v):
                    raise ValidationError(f"identified {what}[{k}]", "a finite value", f"{v}")
        where = _first_nonfinite(model_to_dict(self.robot), "")
        if where is not None:
            raise ValidationError(f"identified model {self.robot.name!r}", "finite numbers", where)
        return self

    def to_dict(self) -> dict[str, Any]:
        """JSON content: ``stiffness``, ``damping`` (group blocks) and per motor ``inertia``,
        ``torque_constant``, ``coulomb``, ``viscous``, ``load`` at the top level, ``offsets``
        (``tau_j`` -> N m) and ``delays_s`` (column -> s), with the rest."""
        r = self.robot
        fr = r.friction
        kt = r.motors.torque_constant
        held = r.rigid_body.constant_dynamics()  # the identified M and gravity amplitude
        return {
            "stiffness": [g.stiffness.tolist() for g in r.groups],
            "damping": [g.damping.tolist() for g in r.groups],
            "inertia": r.motors.inertia.tolist(),
            "torque_constant": None if kt is None else kt.tolist(),
            "coulomb": fr.coulomb.tolist(),
            "viscous": fr.viscous.tolist(),
            "load": fr.load.tolist(),
            "mass_matrix": None if held is None else held[0].tolist(),
            "gravity_amplitude": None if held is None else held[1].tolist(),
            "offsets": dict(self.offsets),
            "delays_s": dict(self.delays_s),
            "parameters": [
                {
                    "name": p.name,
                    "value": p.value,
                    "std_error": p.std_error if np.isfinite(p.std_error) else None,
                    "unit": p.unit,
                    "excited": p.excited,
                }
                for p in self.parameters
            ],
            "trustworthy": self.trustworthy,
            "residual_colour": dict(self.residual_colour),
            "excitation_band_hz": list(self.band_hz),
            "advice": None if self.advice is None else self.advice.to_dict(self.robot.name.removesuffix("-identified")),
            # (identify's JSON replaces it by the advice given, naming the model file: report.save_identification)
            "warnings": self.warnings,
        }


#: identified parameter name prefix -> uncertainty parameter (:mod:`flexjoint.model.uncertainty`)
_UNCERTAIN = {"K": "stiffness", "D": "damping", "J_m": "motor_inertia", "M": "link_inertia", "a": "gravity",
              "f_c": "coulomb", "f_v": "viscous"}  # fmt: skip


def uncertainty_from_identification(identification: Identification) -> Uncertainty:
    """Normal factor distributions from the standard errors: per parameter kind, ``sigma`` the largest
    relative standard error ``se / |value|`` over its entries (the diagonal ones for ``K``, ``D``, ``M``;
    entries consistent with zero, ``|value| < 3 se``, left out: a factor on them says nothing), so that
    identification feeds a robustness study directly."""
    sigmas: dict[str, float] = {}
    for p in identification.parameters:
        prefix, _, rest = p.name.partition("[")
        key = _UNCERTAIN.get(prefix)
        if key is None or not (np.isfinite(p.value) and np.isfinite(p.std_error)) or abs(p.value) < 3 * p.std_error:
            continue
        if prefix in ("K", "D", "M"):
            a, _, b = rest.rstrip("]").partition(",")
            if a != b:
                continue  # the off-diagonal entries: the factor scales the whole block
        rel = abs(p.std_error / p.value)
        if rel > 0.0:
            sigmas[key] = max(sigmas.get(key, 0.0), rel)
    data = {k: {"distribution": "normal", "sigma": float(s)} for k, s in sigmas.items()}
    return Uncertainty.from_dict(data, "<identification>")
