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
from typing import Any

import numpy as np
import yaml

from .._checks import FloatArray
from ..errors import ModelFileError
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
    """The parameters' distributions, in :data:`PARAMETERS` order; a missing key is not perturbed."""

    parameters: dict[str, Distribution] = field(default_factory=dict)
    source: str = "<dict>"

    @classmethod
    def from_dict(cls, data: Any, source: str = "<dict>") -> Uncertainty:
        """Validate an uncertainty file's content (module doc); errors name the key."""
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ModelFileError(source, "", f"expected a mapping of parameters, got {type(data).__name__}")
        unknown = sorted(set(data) - set(PARAMETERS))
        if unknown:
            raise ModelFileError(source, unknown[0], f"unknown parameter (expected one of {list(PARAMETERS)})")
        params: dict[str, Distribution] = {}
        for key in PARAMETERS:
            if key in data:
                params[key] = _distribution(data[key], source, key)
        return cls(params, source)

    def to_dict(self) -> dict[str, Any]:
        """The file's content."""
        return {k: d.to_dict() for k, d in self.parameters.items()}

    def save(self, path: str | Path) -> Path:
        """Write the YAML file."""
        from .._output import check_output, json_text, write_text

        p = check_output(path, "path")
        json_text(self.to_dict(), "uncertainty")  # refuses NaN and infinity, naming the key
        return write_text(p, yaml.safe_dump(self.to_dict(), sort_keys=False))


#: The factors a distribution may give [-]: a plausible plant of the nominal robot, not another robot
FACTOR_RANGE = (1e-3, 1e3)
#: The largest spread per distribution: normal 1 + sigma N(0, 1) and lognormal exp(sigma N(0, 1)) within
#: FACTOR_RANGE out to 6 standard deviations
MAX_SIGMA = {"normal": 100.0, "lognormal": 1.0}


def _number(value: Any, source: str, key: str) -> float:
    try:
        ok = not isinstance(value, bool) and isinstance(value, (int, float)) and bool(np.isfinite(float(value)))
    except OverflowError:  # an integer beyond the float range
        ok = False
    if not ok:
        raise ModelFileError(source, key, f"expected a finite number, got {repr(value)[:40]}")
    return float(value)


def _distribution(entry: Any, source: str, key: str) -> Distribution:
    if not isinstance(entry, dict) or "distribution" not in entry:
        raise ModelFileError(source, key, f"expected {{distribution: uniform|normal|lognormal, ...}}, got {entry!r}")
    kind = entry["distribution"]
    allowed = {"uniform": {"low", "high"}, "normal": {"sigma"}, "lognormal": {"sigma"}}
    if not isinstance(kind, str) or kind not in allowed:
        raise ModelFileError(source, f"{key}.distribution", f"expected uniform, normal or lognormal, got {kind!r}")
    extra = sorted(set(entry) - allowed[kind] - {"distribution"})
    if extra:
        takes = sorted(allowed[kind])
        raise ModelFileError(source, f"{key}.{extra[0]}", f"not a parameter of {kind} (it takes {takes})")
    missing = sorted(allowed[kind] - set(entry))
    if missing:
        raise ModelFileError(source, f"{key}.{missing[0]}", f"required by {kind}")
    if kind == "uniform":
        low, high = _number(entry["low"], source, f"{key}.low"), _number(entry["high"], source, f"{key}.high")
        if low <= 0.0:
            raise ModelFileError(source, f"{key}.low", f"expected a positive factor, got {low:g}")
        if high < low:
            raise ModelFileError(source, f"{key}.high", f"expected at least low ({low:g}), got {high:g}")
        lo, hi = FACTOR_RANGE
        for name, v in (("low", low), ("high", high)):
            if not lo <= v <= hi:
                raise ModelFileError(source, f"{key}.{name}", f"expected a factor from {lo:g} to {hi:g} (a plausible "
                                     f"plant, not another robot), got {v:g}")  # fmt: skip
        return Distribution("uniform", low=low, high=high)
    sigma = _number(entry["sigma"], source, f"{key}.sigma")
    if sigma <= 0.0:
        raise ModelFileError(source, f"{key}.sigma", f"expected a positive spread, got {sigma:g}")
    if sigma > MAX_SIGMA[kind]:
        lo, hi = FACTOR_RANGE
        raise ModelFileError(source, f"{key}.sigma", f"expected a spread up to {MAX_SIGMA[kind]:g} for {kind} (its "
                             f"factors stay within {lo:g} to {hi:g}), got {sigma:g}")  # fmt: skip
    return Distribution(kind, sigma=sigma)


def load_uncertainty(path: str | Path) -> Uncertainty:
    """Read an uncertainty file (YAML, module doc)."""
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
