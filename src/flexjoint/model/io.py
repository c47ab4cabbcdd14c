"""Model files: YAML, read with ``yaml.safe_load``, structure checked with pydantic.

The keys (see ``docs/model.md``)::

    name: testbed-45
    description: ...                 # optional
    joints: [j4, j5]                 # link order
    groups:                          # a partition of the joints
      - joints: [j4, j5]
        coupling: differential       # 'identity' (default), 'differential' or a square matrix
        stiffness: [[...], [...]]    # K_i [N m/rad], link coordinates
        damping: [[...], [...]]      # D_i [N m s/rad], link coordinates
    motors:                          # motor coordinates, one entry per motor
      inertia: [...]                 # J_m [kg m^2]
      torque_constant: [...]         # optional [N m/A]
      torque_limit: [...]            # optional [N m]; default a URDF's <limit effort> (docs/model.md)
      friction: {coulomb: [...], viscous: [...], load: [...], stick_velocity: 1.0e-3}  # optional
    rigid_body:                      # either a constant inertia ...
      kind: constant
      mass_matrix: [[...], [...]]    # M [kg m^2]
      gravity_amplitude: [...]       # g_i(q) = a_i sin(q_i) [N m]
    rigid_body:                      # ... or a URDF (Pinocchio)
      kind: urdf
      path: arm.urdf                 # relative to the model file
      gravity: [0, 0, -9.81]         # optional [m/s^2], base frame, at most 1e3 m/s^2 long
      locked: {finger_joint1: 0.02}  # optional: URDF joints not in `joints` are locked, here or at 0
    home: [...]                      # optional operating point [rad], within the joint limits
    sensors:                         # optional, each key too (defaults: flexjoint.model.sensors)
      encoder_resolution: 2.996e-06  # [rad], motor side after the gear; or a list, one per motor
      torque_noise: [0.02, 0.05]     # [N m]; one value for all joints, or a list, one per joint
      derivative: filtered           # or ideal
      derivative_cutoff_hz: 1000.0   # [Hz]
      link_encoder_resolution: 5.992e-06  # [rad], link side (recordings); or a list, one per joint
    measurement:                     # optional: how a test-bed records (flexjoint.model.measurement)
      offsets: {tau_1: 0.3}          # torque-sensor offsets [N m]
      delays_s: {tau_1: 0.001}       # delays against the commanded current [s]

Pydantic checks the structure (unknown or missing keys, types); the numerical
checks (shapes, finiteness, symmetry, positive definiteness, invertibility, the
partition) are the package's own, so that every message names the file and the
key path. A 1x1 block may be written as a number.
"""

from __future__ import annotations

import importlib.resources
from dataclasses import replace
from pathlib import Path
from typing import Any, Literal

import pydantic
import yaml
from pydantic import BaseModel, ConfigDict, Field

from .._checks import FloatArray, as_matrix, as_vector
from ..errors import ModelFileError, ValidationError
from .friction import Friction
from .group import make_group
from .limits import effort_torque_limit
from .measurement import MeasurementChain
from .rigid import ConstantInertia, RigidBody
from .robot import FlexibleJointRobot, Motors
from .sensors import Sensors

__all__ = ["available_models", "load_model", "model_from_dict", "model_to_dict", "save_model"]

_LIBRARY = "flexjoint.model.library"


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


class _FrictionSpec(_Spec):
    coulomb: Any
    viscous: Any
    load: Any = None
    stick_velocity: float = 1e-3


class _MotorsSpec(_Spec):
    inertia: Any
    torque_constant: Any = None
    torque_limit: Any = None
    friction: _FrictionSpec | None = None


class _GroupSpec(_Spec):
    joints: list[str]
    coupling: Any = None
    stiffness: Any
    damping: Any


class _ConstantRigidSpec(_Spec):
    kind: Literal["constant"]
    mass_matrix: Any
    gravity_amplitude: Any = None


class _UrdfRigidSpec(_Spec):
    kind: Literal["urdf"]
    path: str
    gravity: Any = None
    locked: dict[str, Any] | None = None


class _SensorsSpec(_Spec):
    encoder_resolution: Any = None
    torque_noise: Any = None
    derivative: str | None = None
    derivative_cutoff_hz: Any = None
    link_encoder_resolution: Any = None


class _MeasurementSpec(_Spec):
    offsets: dict[str, Any] | None = None
    delays_s: dict[str, Any] | None = None


class _ModelSpec(_Spec):
    name: str
    description: str = ""
    joints: list[str]
    groups: list[_GroupSpec]
    motors: _MotorsSpec
    rigid_body: _ConstantRigidSpec | _UrdfRigidSpec = Field(discriminator="kind")
    sensors: _SensorsSpec | None = None
    home: Any = None
    measurement: _MeasurementSpec | None = None


def _loc(loc: tuple[int | str, ...]) -> str:
    out = ""
    for i, part in enumerate(loc):
        if i > 0 and loc[i - 1] == "rigid_body" and part in ("constant", "urdf"):
            continue  # pydantic's tag of the rigid-body kind, not a key of the file
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _pydantic_message(err: Any) -> str:
    kind = err["type"]
    if kind == "missing":
        return "required key is missing"
    if kind == "extra_forbidden":
        return "unknown key"
    return str(err["msg"])


def model_from_dict(data: Any, source: str = "<dict>", base_dir: Path | None = None) -> FlexibleJointRobot:
    """Build a robot from the parsed content of a model file.

    Parameters
    ----------
    data
        The mapping that ``yaml.safe_load`` returned.
    source
        The file's name, for messages.
    base_dir
        Folder that relative paths inside the file refer to.

    Raises
    ------
    ModelFileError
        Naming ``source`` and the key path of the first problem found.
    """
    if not isinstance(data, dict):
        raise ModelFileError(source, "", f"expected a mapping of keys at the top level, got {type(data).__name__}")
    try:
        spec = _ModelSpec.model_validate(data)
    except pydantic.ValidationError as exc:
        err = exc.errors()[0]
        raise ModelFileError(source, _loc(tuple(err["loc"])), _pydantic_message(err)) from None
    try:
        return _build(spec, base_dir)
    except ValidationError as exc:
        raise ModelFileError(source, exc.name, f"expected {exc.expected}, got {exc.got}") from None


def _build(spec: _ModelSpec, base_dir: Path | None = None) -> FlexibleJointRobot:
    joints = tuple(spec.joints)
    if len(set(joints)) != len(joints):
        dup = sorted({j for j in joints if joints.count(j) > 1})
        raise ValidationError("joints", "unique joint names", f"duplicates {dup}")
    groups = []
    for gi, g in enumerate(spec.groups):
        groups.append(make_group(g.joints, joints, g.stiffness, g.damping, g.coupling, where=f"groups[{gi}]"))
    listed = [j for g in spec.groups for j in g.joints]
    missing = [j for j in joints if j not in listed]
    twice = sorted({j for j in listed if listed.count(j) > 1})
    if missing or twice:
        got = []
        if missing:
            got.append(f"joints in no group: {missing}")
        if twice:
            got.append(f"joints in several groups: {twice}")
        raise ValidationError("groups", "a partition of the joints (each joint in exactly one group)", "; ".join(got))
    n = len(joints)
    m = spec.motors
    friction = None
    if m.friction is not None:
        f = m.friction
        try:
            friction = Friction.create(f.coulomb, f.viscous, f.load, f.stick_velocity, n=n)
        except ValidationError as exc:
            raise ValidationError("motors." + exc.name, exc.expected, exc.got) from None
    as_vector(m.inertia, "motors.inertia", n)
    Motors.create(m.inertia, m.torque_constant, m.torque_limit, friction)  # checked before the rigid body loads
    rb = spec.rigid_body
    rigid: RigidBody
    if isinstance(rb, _UrdfRigidSpec):
        from .pinocchio_model import PinocchioModel, check_gravity

        urdf = Path(rb.path)
        if not urdf.is_absolute():
            urdf = (base_dir if base_dir is not None else importlib.resources.files(_LIBRARY)) / urdf  # type: ignore[operator]
        grav = (0.0, 0.0, -9.81) if rb.gravity is None else tuple(check_gravity(rb.gravity, "rigid_body.gravity"))
        if not Path(str(urdf)).is_file():
            raise ValidationError("rigid_body.path", "an existing URDF file (relative to the model file)", str(urdf))
        try:
            rigid = PinocchioModel(str(urdf), joints, grav, locked=rb.locked)
        except ValidationError as exc:
            raise ValidationError("rigid_body." + exc.name, exc.expected, exc.got) from None
        # a ModelFileError names the URDF and what in it is wrong: it goes up as it is
    else:
        try:
            as_matrix(rb.mass_matrix, "mass_matrix", n)
            rigid = ConstantInertia(rb.mass_matrix, rb.gravity_amplitude)
        except ValidationError as exc:
            raise ValidationError("rigid_body." + exc.name, exc.expected, exc.got) from None
    # no torque limit in the file: the URDF's effort, where it is a motor's torque (flexjoint.model.limits)
    limit = m.torque_limit if m.torque_limit is not None else effort_torque_limit(joints, groups, rigid)[0]
    motors = Motors.create(m.inertia, m.torque_constant, limit, friction)
    sensors = Sensors()
    if spec.sensors is not None:
        given = {k: v for k, v in spec.sensors.model_dump().items() if v is not None}
        sensors = replace(sensors, **given).check("sensors", len(joints), joints)
    home = None if spec.home is None else as_vector(spec.home, "home", n)
    chain = MeasurementChain()
    if spec.measurement is not None:
        chain = MeasurementChain.create(len(joints), spec.measurement.offsets, spec.measurement.delays_s)
    return FlexibleJointRobot(spec.name, joints, tuple(groups), motors, rigid, spec.description, sensors, home, chain)


def _number(x: float) -> float:
    # plain floats; integral values stay floats so that a file round-trips exactly
    return float(x)


def _mat(A: FloatArray) -> Any:
    if A.shape == (1, 1):
        return _number(A[0, 0])
    return [[_number(v) for v in row] for row in A]


def _vec(a: FloatArray) -> list[float]:
    return [_number(v) for v in a]


def model_to_dict(robot: FlexibleJointRobot, base_dir: Path | None = None) -> dict[str, Any]:
    """The model-file content of a robot (inverse of :func:`model_from_dict`).

    A URDF path is written relative to ``base_dir`` (the folder of the file being
    written) when given, else absolute.
    """
    rigid_entry = robot.rigid_body.model_file_entry(base_dir)
    groups = []
    for g in robot.groups:
        entry: dict[str, Any] = {"joints": list(g.joints)}
        if g.coupling_kind == "differential":
            entry["coupling"] = "differential"
        elif g.coupling_kind == "matrix":
            entry["coupling"] = _mat(g.coupling)
        entry["stiffness"] = _mat(g.stiffness)
        entry["damping"] = _mat(g.damping)
        groups.append(entry)
    mo = robot.motors
    motors: dict[str, Any] = {"inertia": _vec(mo.inertia)}
    if mo.torque_constant is not None:
        motors["torque_constant"] = _vec(mo.torque_constant)
    if mo.torque_limit is not None:
        motors["torque_limit"] = _vec(mo.torque_limit)
    if mo.friction is not None:
        f = mo.friction
        motors["friction"] = {
            "coulomb": _vec(f.coulomb),
            "viscous": _vec(f.viscous),
            "load": _vec(f.load),
            "stick_velocity": float(f.stick_velocity),
        }
    out: dict[str, Any] = {"name": robot.name}
    if robot.description:
        out["description"] = robot.description
    out.update(
        {
            "joints": list(robot.joints),
            "groups": groups,
            "motors": motors,
            "rigid_body": rigid_entry,
        }
    )
    if robot.sensors != Sensors():
        out["sensors"] = robot.sensors.to_dict()
    if robot.home is not None:
        out["home"] = [float(v) for v in robot.home]
    if not robot.measurement.is_ideal:
        out["measurement"] = robot.measurement.to_dict()
    return out


def save_model(robot: FlexibleJointRobot, path: str | Path) -> Path:
    """Write a robot to a YAML model file that :func:`load_model` reads back to an equal robot.

    Parameters
    ----------
    robot
        The robot to write.
    path
        The YAML file to write (atomically; missing folders are made); a URDF the model refers to is
        written as a path relative to the file's folder.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import flexjoint as fj
    >>> robot = fj.load_model("testbed-45")
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = fj.save_model(robot, Path(folder) / "testbed.yaml")
    ...     print(path.name, fj.load_model(path) == robot)
    testbed.yaml True
    """
    from .._output import check_output, json_text, write_text

    path = check_output(path, "path")
    data = model_to_dict(robot, path.parent)
    json_text(data, f"model {robot.name!r}")  # refuses NaN and infinity, naming the key
    from .._input import yaml_dump

    text = yaml_dump(data, sort_keys=False, default_flow_style=None, width=100)
    return write_text(path, text)


def available_models() -> list[str]:
    """Names of the built-in models, sorted."""
    root = importlib.resources.files(_LIBRARY)
    return sorted(p.name[: -len(".yaml")] for p in root.iterdir() if p.name.endswith(".yaml"))


class _UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a key written twice in one mapping (PyYAML keeps the last)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {key!r} is written twice", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def _read_yaml(text: str, source: str) -> Any:
    from .._input import yaml_load

    return yaml_load(text, source, _UniqueKeyLoader)  # a SafeLoader subclass


def load_model(name_or_path: str | Path) -> FlexibleJointRobot:
    """Load a built-in model by name or a model file by path.

    Parameters
    ----------
    name_or_path
        A built-in name (see :func:`available_models`) or the path of a YAML model file.

    Raises
    ------
    ModelFileError
        If the name is neither a file nor a built-in, or the file is invalid.

    Examples
    --------
    >>> import flexjoint as fj
    >>> robot = fj.load_model("testbed-45")  # or the path of a YAML model file
    >>> robot.joints
    ('j4', 'j5')
    >>> robot.K.tolist()  # joint stiffness [N m/rad], link coordinates
    [[2976.0, -884.7], [-884.7, 2815.0]]
    >>> [round(float(f), 1) for f in robot.modal_analysis()[0].locked_hz]  # modes with the motors held [Hz]
    [112.7, 10.0]
    """
    p = Path(name_or_path)
    try:
        is_file = p.is_file()
    except (OSError, ValueError):  # a name too long for the file system, or with a NUL character
        is_file = False
    if is_file:
        from .._input import read_text

        return model_from_dict(_read_yaml(read_text(p, "model file"), str(p)), str(p), p.parent)
    name = str(name_or_path)
    if name in available_models():
        res = importlib.resources.files(_LIBRARY).joinpath(name + ".yaml")
        return model_from_dict(_read_yaml(res.read_text(encoding="utf-8"), name), name)
    known = ", ".join(available_models())
    raise ModelFileError(name[:80], "", f"expected a model file or a built-in model ({known}); no such file or model")
