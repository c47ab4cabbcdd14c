"""The gains file: the JSON that :meth:`~flexjoint.design.gains.Gains.save` writes, as a pydantic model.

The keys::

    K_P, K_D, K_T, K_S: [[...], ...]    # required: n x n, link coordinates (eq. 33)
                                         # [N m/rad], [N m s/rad], [N m/rad], [N m s/rad]
    lambda_J: 1.2e-4                     # required: the shaped motor inertia factor [s^2] (eq. 22)
    joints: [j4, j5]                     # the link order (default: the model's, else j1, j2, ...)
    method: mimo                         # default "file"
    design: {rule: bandwidth, ...}       # the design's record: a free mapping
    controller_model: {K: ..., D: ..., J: ...}   # the model the control law uses (eq. 22, 39)
    configuration: [...]                 # where M was taken [rad]
    model: {name: ..., fingerprint: ...} # the model the gains were designed for
    groups: [...]                        # one key per field of GroupDesign
    modes: [...]                         # one key per field of ModeDesign
    units: {...}                         # written for the reader; keys not listed here are not read

Numbers are numbers (no text, no booleans) and finite. The matrices are checked against the
model's ``n`` and its joint names when given (pydantic's validation context), as are their sizes
against each other, the entries against :data:`MAX_GAIN`, ``lambda_J`` against the range of the model's
(within :data:`~flexjoint.design.torque_shaping.LAMBDA_J_SPAN` of its ``eig(K^-1 J)``, as a design's), and the
controller model for being a robot's (``K``, ``J`` positive definite, ``D`` positive semidefinite).
``lambda_J`` lies between :data:`~flexjoint.design.torque_shaping.MIN_LAMBDA_J` and :data:`MAX_GAIN`.

Old files still load. Files of flexjoint 0.1 wrote the design record as ``spec`` and each mode's
locked frequency as ``open_loop_hz``. Design records written before the names were settled
say ``damping`` for ``damping_ratio``, ``mode_speed_factors`` for ``speed_factors`` and
``mode_damping_ratios`` for ``damping_ratios`` (:data:`RENAMED_DESIGN_KEYS`; a record that has both
keeps the new one).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Any

import numpy as np
from pydantic import (
    AfterValidator,
    AliasChoices,
    BaseModel,
    ConfigDict,
    Field,
    ValidationInfo,
    field_validator,
    model_validator,
)

from .._checks import FloatArray, as_matrix, as_vector, check_symmetric
from .._input import InputProblem, key_text, parse_input, short
from ..errors import ValidationError
from ..model.robot import MAX_ANGLE
from .torque_shaping import LAMBDA_J_SPAN, MIN_LAMBDA_J

__all__ = ["MAX_GAIN", "RENAMED_DESIGN_KEYS", "GainsFile", "current_design_record", "parse_gains"]

#: The largest gain entry a gains file may hold: far beyond any motor's torque per unit of state
MAX_GAIN = 1e12
#: Old key of a design record -> its name now
RENAMED_DESIGN_KEYS = {
    "damping": "damping_ratio",
    "mode_speed_factors": "speed_factors",
    "mode_damping_ratios": "damping_ratios",
}


def current_design_record(record: dict[str, Any]) -> dict[str, Any]:
    """``record`` with its old keys (:data:`RENAMED_DESIGN_KEYS`) under their names now, in its order; a
    record that has both names keeps the value of the new one."""
    out: dict[str, Any] = {}
    for key, value in record.items():
        new = RENAMED_DESIGN_KEYS.get(key, key)
        if new == key or new not in record:
            out[new] = value
    return out


class _Entry(BaseModel):
    """Numbers strict (no text, no booleans) and finite; keys the model does not know are not read."""

    model_config = ConfigDict(strict=True, allow_inf_nan=False, extra="ignore")


def _float_array(rows: list[Any]) -> FloatArray:
    return np.array(rows, dtype=float)  # ValueError for ragged rows


def _complex_array(pairs: list[list[float]]) -> np.ndarray:
    return np.array([complex(re, im) for re, im in pairs])


_Pair = Annotated[list[float], Field(min_length=2, max_length=2)]  # a complex number as [re, im]
_Array = Annotated[list[float] | list[list[float]], AfterValidator(_float_array)]
_Complex = Annotated[list[_Pair], AfterValidator(_complex_array)]
_Names = Annotated[list[str], AfterValidator(tuple)]
_Indices = Annotated[list[int], AfterValidator(tuple)]


class GroupRecord(_Entry):
    """A :class:`~flexjoint.design.gains.GroupDesign` as written (one key per field)."""

    joints: _Names
    indices: _Indices
    Q: _Array
    M_Q: _Array
    lambda_D: float
    damping_deviation: float
    modal_damping_coupling: float


class ModeRecord(_Entry):
    """A :class:`~flexjoint.design.gains.ModeDesign` as written (one key per field; ``open_loop_hz`` in 0.1)."""

    group: int
    index: int
    joints: _Names
    M_Q: float
    lambda_D: float
    k_P: float
    k_D: float
    k_T: float
    k_S: float
    poles: _Complex
    requested: _Complex | None
    locked_hz: float = Field(validation_alias=AliasChoices("locked_hz", "open_loop_hz"))


class ControllerModel(_Entry):
    """``K``, ``D``, ``J`` of the control law [N m/rad], [N m s/rad], [kg m^2] (checked by :class:`GainsFile`)."""

    K: Any
    D: Any
    J: Any


class ModelRecord(_Entry):
    """The model the gains were designed for."""

    name: str
    fingerprint: str


def _gain(x: Any, name: str, n: int | None) -> FloatArray:
    """A gain matrix: finite, square, entries within :data:`MAX_GAIN`."""
    try:
        a = as_matrix(x, name, n)
    except OverflowError:  # an integer beyond the float range
        raise ValidationError(name, "a matrix of finite numbers", "an integer too large for a float") from None
    big = float(np.max(np.abs(a))) if a.size else 0.0
    if big > MAX_GAIN:
        raise ValidationError(name, f"gains up to {MAX_GAIN:.0e} in size (larger is no controller)", f"{big:.3g}")
    return a


def _controller_matrix(x: Any, name: str, n: int | None, what: str, semi: bool = False) -> FloatArray:
    """A matrix of the controller's model: symmetric, positive (semi)definite, not too large to be ``what``."""
    a = _gain(x, name, n)
    try:
        s = check_symmetric(a, name)
    except ValidationError:
        raise ValidationError(name, f"a symmetric matrix ({what})", "an asymmetric one") from None
    ev = np.linalg.eigvalsh(s)
    if (ev[0] < 0.0) if semi else (ev[0] <= 1e-12 * max(float(ev[-1]), 1e-300)):
        word = "positive semidefinite" if semi else "positive definite"
        raise ValidationError(name, f"a {word} matrix ({what}; the controller model is singular otherwise)",
                              f"smallest eigenvalue {ev[0]:.3g}")  # fmt: skip
    return s


def _size(info: ValidationInfo) -> int | None:
    """The matrices' size: ``K_P``'s when it passed, else the model's ``n`` (``None``: any)."""
    first = info.data.get("K_P")
    return int(first.shape[0]) if first is not None else (info.context or {}).get("n")


class GainsFile(_Entry):
    """The content of a gains file (module doc); the matrices as ``(n, n)`` float arrays once validated.

    The validation context gives the model: ``{"n": n, "joints": joints, "lambda_J_range": (lo, hi)}`` (each
    optional).
    """

    K_P: Any
    K_D: Any
    K_T: Any
    K_S: Any
    lambda_J: float
    joints: list[str] | None = None
    controller_model: ControllerModel | None = None
    configuration: Any = None
    design: dict[str, Any] | None = Field(None, validation_alias=AliasChoices("design", "spec"))
    method: str = "file"
    groups: list[GroupRecord] = []
    modes: list[ModeRecord] = []
    model: ModelRecord | None = None

    @field_validator("K_P", "K_D", "K_T", "K_S")
    @classmethod
    def _gain_matrix(cls, value: Any, info: ValidationInfo) -> FloatArray:
        name = str(info.field_name)
        a = _gain(value, name, (info.context or {}).get("n"))
        first = info.data.get("K_P")
        if first is not None and a.shape != first.shape:
            k = first.shape[0]
            raise ValidationError(name, f"the size of K_P ({k}x{k})", f"{a.shape[0]}x{a.shape[0]}")
        return a

    @field_validator("lambda_J")
    @classmethod
    def _shaping_factor(cls, value: float, info: ValidationInfo) -> float:
        if value <= 0.0:
            raise ValidationError("lambda_J", "a positive number [s^2]", repr(value))
        if value > MAX_GAIN:
            raise ValidationError("lambda_J", f"a number up to {MAX_GAIN:.0e} [s^2]", repr(value))
        if value < MIN_LAMBDA_J:
            raise ValidationError("lambda_J", f"a shaped inertia factor of at least {MIN_LAMBDA_J:g} s^2 (smaller "
                                  "shapes no motor's inertia)", repr(value))  # fmt: skip
        span = (info.context or {}).get("lambda_J_range")
        if span is not None and not span[0] <= value <= span[1]:
            raise ValidationError("lambda_J", f"a shaped inertia within {LAMBDA_J_SPAN:.0e} of the model's motor "
                                  f"inertias ({span[0]:.3g} to {span[1]:.3g} s^2)", repr(value))  # fmt: skip
        return value

    @field_validator("controller_model")
    @classmethod
    def _robot_matrices(cls, cm: ControllerModel | None, info: ValidationInfo) -> ControllerModel | None:
        if cm is None:
            return None
        size = _size(info)
        return ControllerModel.model_construct(
            K=_controller_matrix(cm.K, "controller_model.K", size, "a stiffness [N m/rad]"),
            D=_controller_matrix(cm.D, "controller_model.D", size, "a damping [N m s/rad]", semi=True),
            J=_controller_matrix(cm.J, "controller_model.J", size, "a motor inertia [kg m^2]"),
        )

    @field_validator("configuration")
    @classmethod
    def _angles(cls, value: Any, info: ValidationInfo) -> FloatArray | None:
        if value is None:
            return None
        q = as_vector(value, "configuration", _size(info))
        if np.max(np.abs(q)) > MAX_ANGLE:  # a model's home may be as far (a joint without limits)
            raise ValidationError("configuration", f"joint angles [rad] of a configuration, up to {MAX_ANGLE:g}",
                                  f"{float(np.max(np.abs(q))):.3g}")  # fmt: skip
        return q

    @field_validator("design")
    @classmethod
    def _record(cls, value: dict[str, Any] | None) -> dict[str, Any]:
        return {} if value is None else current_design_record(value)

    @model_validator(mode="after")
    def _joint_names(self, info: ValidationInfo) -> GainsFile:
        size = int(self.K_P.shape[0])
        model: Sequence[str] | None = (info.context or {}).get("joints")
        names = self.joints
        if names is None:
            names = list(model) if model is not None else [f"j{i + 1}" for i in range(size)]
        if len(names) != size:
            raise ValidationError("joints", f"{size} names", f"{len(names)}")
        if model is not None and tuple(names) != tuple(model):
            raise ValidationError("joints", f"the model's joints {list(model)}", str(names)[:80])
        self.joints = list(names)
        return self


#: key -> what it must be, for pydantic's type errors (the value's repr after it)
_EXPECTED = {"lambda_J": "a positive number [s^2]", "method": "a string (mimo, siso, ...)"}


def _record_problem(p: InputProblem) -> tuple[str, str]:
    """A broken ``groups`` or ``modes`` entry: named by its section, the entry's key in the detail."""
    if p.kind == "missing":
        detail, got = f"KeyError: {p.parts[-1]!r}", f"{key_text(p.parts[:-1])} without it"
    else:
        kind = "ValueError" if p.error is not None or p.kind in ("finite_number", "too_short", "too_long") else (
            "TypeError")  # fmt: skip
        detail, got = f"{kind}: {p.key}: {str(p.error if p.error is not None else p.text)[:80]}", short(p.value)
    return str(p.loc[0]), f"expected the entries written by Gains.save ({detail}), got {got}"


def _explain(p: InputProblem, data: Any) -> tuple[str, str] | None:
    """The gains file's words for pydantic's problems (the messages of the checks before pydantic)."""
    if not p.loc:
        return None if p.error is not None else ("", f"expected a JSON object, got {type(p.value).__name__}")
    head = str(p.loc[0])
    if head in ("groups", "modes"):
        return _record_problem(p)
    if p.error is not None or (p.kind == "missing" and len(p.loc) == 1):
        return None  # a validator's message, or a required key
    if head == "controller_model":
        return head, f"expected a mapping with the expected keys K, D, J, got {short(data[head], 60)}"
    if head == "model":
        return head, f"expected {{'name': ..., 'fingerprint': ...}}, got {short(data[head], 80)}"
    if head == "joints":
        return head, f"expected a list of joint names, got {short(data[head], 60)}"
    if head in ("design", "spec"):
        return "design", f"expected a mapping (the design's record), got {type(p.value).__name__}"
    if head in _EXPECTED:
        return head, f"expected {_EXPECTED[head]}, got {short(p.value)}"
    return None


def parse_gains(data: Any, source: str = "<dict>", n: int | None = None, joints: Sequence[str] | None = None, *,
                lambda_J_range: tuple[float, float] | None = None) -> GainsFile:  # fmt: skip
    """A gains file's content, validated (module doc); ``n``, ``joints`` and the range of ``lambda_J`` [s^2]
    are the model's (:func:`~flexjoint.design.torque_shaping.lambda_J_range`; ``None``: not checked).

    Raises
    ------
    ModelFileError
        Naming ``source``, the key and what was expected and came.
    """
    context = {"n": n, "joints": joints, "lambda_J_range": lambda_J_range}
    return parse_input(GainsFile, data, source, context=context, explain=_explain)
