"""Parameter uncertainty: distributions of factors on a nominal model, and the perturbed plants.

An uncertainty file (YAML) gives, per parameter, a distribution of *factors* on the
nominal value; the controller keeps the nominal model, only the plant is perturbed.
Keys, each optional:

==================  ===============================================================
``stiffness``        one factor per joint group, on its whole ``K`` block
``damping``          one factor per joint group, on its ``D`` block
``motor_inertia``    one factor per motor (``J_m``)
``link_inertia``     one factor on the whole rigid body's inertia, ``M(q)`` and ``C(q, dq) dq`` (a payload)
``gravity``          one factor on ``g(q)``
``coulomb``          one factor per motor (eq. 14's ``f_c``)
``viscous``          one factor per motor (eq. 14's viscous coefficient)
==================  ===============================================================

Distributions: ``{distribution: uniform, low: a, high: b}`` (``0 < a <= b``);
``{distribution: normal, sigma: s}``, factor ``1 + s N(0, 1)``, a non-positive draw
redrawn (the redraws are counted); ``{distribution: lognormal, sigma: s}``, factor
``exp(s N(0, 1))``. Every factor is positive, so the scaled ``K``, ``D``, ``J_m`` and
``M`` stay positive definite.

:func:`draw` makes the factors of one sample from a generator seeded with
``(seed, sample index)`` only: a sample's plant does not depend on how the samples are
split into batches or workers.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, create_model, field_validator

from .._checks import FloatArray
from .._input import InputProblem, parse_input, short, yaml_dump
from ..errors import ModelFileError, ValidationError
from .rigid import ConstantInertia, RigidBody
from .robot import FlexibleJointRobot, JointGroup

__all__ = ["PARAMETERS", "Distribution", "Factors", "ScaledRigidBody", "Uncertainty", "draw", "load_uncertainty",
           "perturbed_robot"]  # fmt: skip

#: parameter -> what one factor applies to ("group", "motor" or "robot")
PARAMETERS: dict[str, str] = {
    "stiffness": "group",
    "damping": "group",
    "motor_inertia": "motor",
    "link_inertia": "robot",
    "gravity": "robot",
    "coulomb": "motor",
    "viscous": "motor",
}
_REDRAW_LIMIT = 1000


@dataclass(frozen=True)
class Distribution:
    """One parameter's factor distribution (module doc)."""

    kind: str
    low: float = 1.0
    high: float = 1.0
    sigma: float = 0.0

    def sample(self, rng: np.random.Generator, size: int) -> tuple[FloatArray, int]:
        """``size`` positive factors and the number of redrawn ones."""
        if self.kind == "uniform":
            return rng.uniform(self.low, self.high, size), 0
        if self.kind == "lognormal":
            return np.exp(self.sigma * rng.standard_normal(size)), 0
        out = 1.0 + self.sigma * rng.standard_normal(size)
        redrawn = 0
        for _ in range(_REDRAW_LIMIT):
            bad = out <= 0.0
            if not bad.any():
                return out, redrawn
            redrawn += int(bad.sum())
            out[bad] = 1.0 + self.sigma * rng.standard_normal(int(bad.sum()))
        raise ModelFileError("<uncertainty>", "normal", f"sigma {self.sigma:g} gives no positive factor")

    def describe(self) -> str:
        """``uniform [0.7, 1.3]``, ``normal sigma 0.05``, ..."""
        if self.kind == "uniform":
            return f"uniform [{self.low:g}, {self.high:g}]"
        return f"{self.kind} sigma {self.sigma:g}"

    def to_dict(self) -> dict[str, Any]:
        """The file's entry."""
        if self.kind == "uniform":
            return {"distribution": "uniform", "low": self.low, "high": self.high}
        return {"distribution": self.kind, "sigma": self.sigma}


@dataclass(frozen=True)
class Uncertainty:
    """The parameters' distributions, in :data:`PARAMETERS` order; a missing key is not perturbed.

    Attributes
    ----------
    parameters : dict of str to Distribution
        The distribution of each perturbed parameter's factor [-], by the uncertainty file's key.
    source : str
        What it was read from (a file name), for the messages.
    """

    parameters: dict[str, Distribution] = field(default_factory=dict)
    source: str = "<dict>"

    @classmethod
    def from_dict(cls, data: Any, source: str = "<dict>") -> Uncertainty:
        """Validate an uncertainty file's content (module doc); errors name the key.

        Parameters
        ----------
        data
            The content: a mapping from parameter names (the keys of the module doc, each optional)
            to distributions (``{distribution: uniform, low: a, high: b}``, ...); ``None`` (an empty
            file) perturbs nothing.
        source
            What ``data`` came from (a file name), for the messages and :attr:`source`.

        Returns
        -------
        Uncertainty

        Raises
        ------
        ModelFileError
            Naming ``source`` and the key: an unknown parameter or distribution, a missing or extra
            parameter of a distribution, a number that is not finite, a factor or spread out of range.
        """
        spec = parse_input(_UncertaintyFile, {} if data is None else data, source, explain=_explain)
        entries = {key: getattr(spec, key) for key in PARAMETERS}
        return cls({key: e.distribution_() for key, e in entries.items() if e is not None}, source)

    def to_dict(self) -> dict[str, Any]:
        """The file's content."""
        return {k: d.to_dict() for k, d in self.parameters.items()}

    def save(self, path: str | Path) -> Path:
        """Write the YAML file.

        Parameters
        ----------
        path
            The YAML file to write (the content of :meth:`to_dict`), atomically; checked before any
            work, and a non-finite number is refused, naming its key.

        Returns
        -------
        pathlib.Path
            The file written.
        """
        from .._output import check_output, json_text, write_text

        p = check_output(path, "path")
        json_text(self.to_dict(), "uncertainty")  # refuses NaN and infinity, naming the key
        return write_text(p, yaml_dump(self.to_dict(), sort_keys=False))


#: The factors a distribution may give [-]: a plausible plant of the nominal robot, not another robot
FACTOR_RANGE = (1e-3, 1e3)
#: The largest spread per distribution: normal 1 + sigma N(0, 1) and lognormal exp(sigma N(0, 1)) within
#: FACTOR_RANGE out to 6 standard deviations
MAX_SIGMA = {"normal": 100.0, "lognormal": 1.0}


class _Factors(BaseModel):
    """A distribution as written: numbers strict (no text, no booleans) and finite, unknown keys refused."""

    model_config = ConfigDict(strict=True, allow_inf_nan=False, extra="forbid")


def _plausible(value: float, name: str) -> float:
    lo, hi = FACTOR_RANGE
    if not lo <= value <= hi:
        raise ValidationError(name, f"a factor from {lo:g} to {hi:g} (a plausible plant, not another robot)",
                              f"{value:g}")  # fmt: skip
    return value


class _Uniform(_Factors):
    """``{distribution: uniform, low: a, high: b}``: factors uniform on ``[a, b]``, ``0 < a <= b``."""

    distribution: Literal["uniform"]
    low: float
    high: float

    @field_validator("low")
    @classmethod
    def _positive(cls, low: float) -> float:
        if low <= 0.0:
            raise ValidationError("low", "a positive factor", f"{low:g}")
        return _plausible(low, "low")

    @field_validator("high")
    @classmethod
    def _at_least_low(cls, high: float, info: ValidationInfo) -> float:
        low = info.data.get("low")
        if low is not None and high < low:
            raise ValidationError("high", f"at least low ({low:g})", f"{high:g}")
        return _plausible(high, "high")

    def distribution_(self) -> Distribution:
        return Distribution("uniform", low=self.low, high=self.high)


class _Spread(_Factors):
    """``{distribution: <kind>, sigma: s}``: a spread ``0 < s <=`` :data:`MAX_SIGMA` of the kind."""

    kind: ClassVar[str]
    sigma: float

    @field_validator("sigma")
    @classmethod
    def _within_max(cls, sigma: float) -> float:
        if sigma <= 0.0:
            raise ValidationError("sigma", "a positive spread", f"{sigma:g}")
        if sigma > MAX_SIGMA[cls.kind]:
            lo, hi = FACTOR_RANGE
            raise ValidationError("sigma", f"a spread up to {MAX_SIGMA[cls.kind]:g} for {cls.kind} (its factors "
                                  f"stay within {lo:g} to {hi:g})", f"{sigma:g}")  # fmt: skip
        return sigma

    def distribution_(self) -> Distribution:
        return Distribution(self.kind, sigma=self.sigma)


class _Normal(_Spread):
    """Factor ``1 + sigma N(0, 1)``, a non-positive draw redrawn."""

    kind: ClassVar[str] = "normal"
    distribution: Literal["normal"]


class _Lognormal(_Spread):
    """Factor ``exp(sigma N(0, 1))``."""

    kind: ClassVar[str] = "lognormal"
    distribution: Literal["lognormal"]


#: distribution -> its model (pydantic tells them apart by the key ``distribution``)
_KINDS: dict[str, type[_Uniform | _Spread]] = {"uniform": _Uniform, "normal": _Normal, "lognormal": _Lognormal}
_Entry = Annotated[_Uniform | _Normal | _Lognormal, Field(discriminator="distribution")]
#: The file: one optional entry per parameter; null is no entry
_UncertaintyFile = create_model(
    "_UncertaintyFile",
    __base__=_Factors,
    **{key: (_Entry, None) for key in PARAMETERS},  # type: ignore[call-overload]
)


def _explain(p: InputProblem, data: Any) -> tuple[str, str] | None:
    """The uncertainty file's words for pydantic's problems."""
    kinds = "uniform, normal or lognormal"
    if not p.loc:
        if p.error is None:
            return "", f"expected a mapping of parameters, got {type(p.value).__name__}"
    elif len(p.loc) == 1:
        if p.kind in ("extra_forbidden", "invalid_key"):
            return p.key, f"unknown parameter (expected one of {list(PARAMETERS)})"
        if p.kind == "union_tag_invalid":
            return f"{p.key}.distribution", f"expected {kinds}, got {short(p.value['distribution'])}"
        return p.key, f"expected {{distribution: uniform|normal|lognormal, ...}}, got {short(p.value, 80)}"
    elif len(p.loc) == 3 and p.error is None:
        kind = str(p.loc[1])
        if p.kind in ("extra_forbidden", "invalid_key"):
            takes = sorted(set(_KINDS[kind].model_fields) - {"distribution"})
            return p.key, f"not a parameter of {kind} (it takes {takes})"
        if p.kind == "missing":
            return p.key, f"required by {kind}"
        return p.key, f"expected a finite number, got {short(p.value)}"
    return None


def load_uncertainty(path: str | Path) -> Uncertainty:
    """Read an uncertainty file (YAML, module doc).

    Parameters
    ----------
    path
        The YAML file, as written by :meth:`Uncertainty.save` or by hand (module doc).

    Returns
    -------
    Uncertainty

    Raises
    ------
    ModelFileError
        For a file that cannot be read or is not YAML, and for the checks of
        :meth:`Uncertainty.from_dict`, naming the file and the key.
    """
    from .._input import read_text, yaml_load

    return Uncertainty.from_dict(yaml_load(read_text(path, "uncertainty file"), str(path)), str(path))


@dataclass(frozen=True)
class Factors:
    """One sample's factors: ``values[parameter]`` of shape ``(groups,)``, ``(motors,)`` or ``(1,)``; and the
    number of normal draws that were redrawn."""

    values: dict[str, FloatArray]
    redrawn: int = 0

    def columns(self, robot: FlexibleJointRobot) -> dict[str, float]:
        """Flat named factors: ``stiffness_<group>``, ``motor_inertia_m<k>``, ``gravity``, ..."""
        out: dict[str, float] = {}
        for key, v in self.values.items():
            for name, x in zip(factor_names(robot, key), v, strict=True):
                out[name] = float(x)
        return out


def factor_names(robot: FlexibleJointRobot, key: str) -> list[str]:
    """The names of a parameter's factors (module doc): per group by its joints, per motor, or one."""
    per = PARAMETERS[key]
    if per == "group":
        return [f"{key}_{'-'.join(g.joints)}" for g in robot.groups]
    if per == "motor":
        return [f"{key}_m{k + 1}" for k in range(robot.n)]
    return [key]


def draw(uncertainty: Uncertainty, robot: FlexibleJointRobot, seed: int, index: int) -> Factors:
    """The factors of sample ``index``, from a generator seeded with ``(seed, index)`` only."""
    rng = np.random.default_rng([int(seed), int(index)])
    values: dict[str, FloatArray] = {}
    redrawn = 0
    sizes = {"group": len(robot.groups), "motor": robot.n, "robot": 1}
    for key in PARAMETERS:  # a fixed order: the draws do not depend on the file's key order
        dist = uncertainty.parameters.get(key)
        if dist is None:
            continue
        v, r = dist.sample(rng, sizes[PARAMETERS[key]])
        values[key], redrawn = v, redrawn + r
    return Factors(values, redrawn)


class ScaledRigidBody(RigidBody):
    """A rigid body with its inertia scaled by ``inertia`` and its gravity by ``gravity`` (a payload's
    effect, to first order): ``M = f_M M_0``, ``C dq = f_M C_0 dq``, ``g = f_g g_0``."""

    def __init__(self, base: RigidBody, inertia: float = 1.0, gravity: float = 1.0) -> None:
        self.base, self.inertia, self.gravity_factor = base, float(inertia), float(gravity)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.base.n

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """``f_M M_0(q)`` [kg m^2]."""
        return self.inertia * self.base.mass_matrix(q)

    def nonlinear_effects(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """``f_M C_0(q, dq) dq`` [N m]."""
        return self.inertia * self.base.nonlinear_effects(q, dq)

    def gravity(self, q: FloatArray) -> FloatArray:
        """``f_g g_0(q)`` [N m]."""
        return self.gravity_factor * self.base.gravity(q)

    def gravity_jacobian(self, q: FloatArray) -> FloatArray:
        """``f_g dg_0/dq`` [N m/rad]."""
        return self.gravity_factor * self.base.gravity_jacobian(q)

    def potential_energy(self, q: FloatArray) -> float:
        """``f_g U_0(q)`` [J]."""
        return self.gravity_factor * self.base.potential_energy(q)

    def joint_limits(self) -> tuple[FloatArray, FloatArray]:
        """The base's limits [rad]."""
        return self.base.joint_limits()

    def gravity_batch(self, q: FloatArray) -> FloatArray:
        """``f_g g_0`` row by row [N m], by the base's batch (compiled when it has it)."""
        return self.gravity_factor * self.base.gravity_batch(q)

    def compiled_terms(self) -> Any:
        """The base's compiled terms with the factors applied in the loop
        (:meth:`~flexjoint.model.rigid_body_code.CompiledRigidBody.scaled`: no build per sample), or ``None``."""
        base = self.base.compiled_terms()
        return None if base is None else base.scaled(self.inertia, self.gravity_factor)

    def describe(self) -> dict[str, Any]:
        """The base, and the factors."""
        return {"scaled": self.base.describe(), "inertia": self.inertia, "gravity": self.gravity_factor}


def perturbed_robot(robot: FlexibleJointRobot, factors: Factors) -> FlexibleJointRobot:
    """The plant of one sample: ``robot`` with its parameters times ``factors`` (module doc)."""
    v = factors.values
    groups = tuple(
        JointGroup(
            g.joints, g.indices, g.coupling,
            g.stiffness * float(v["stiffness"][i]) if "stiffness" in v else g.stiffness,
            g.damping * float(v["damping"][i]) if "damping" in v else g.damping,
            g.coupling_kind,
        )
        for i, g in enumerate(robot.groups)
    )
    mo = robot.motors
    fr = mo.friction
    if fr is not None and ("coulomb" in v or "viscous" in v):
        fr = replace(fr, coulomb=fr.coulomb * v.get("coulomb", 1.0), viscous=fr.viscous * v.get("viscous", 1.0))
    motors = replace(mo, inertia=mo.inertia * v.get("motor_inertia", 1.0), friction=fr)
    rb = robot.rigid_body
    f_M = float(v["link_inertia"][0]) if "link_inertia" in v else 1.0
    f_g = float(v["gravity"][0]) if "gravity" in v else 1.0
    if f_M != 1.0 or f_g != 1.0:
        held = rb.constant_dynamics()
        if isinstance(rb, ConstantInertia) and held is not None:
            rb = ConstantInertia(f_M * held[0], f_g * held[1])
        else:
            rb = ScaledRigidBody(rb, f_M, f_g)
    return replace(robot, groups=groups, motors=motors, rigid_body=rb)
