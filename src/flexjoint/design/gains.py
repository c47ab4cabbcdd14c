"""The result of a controller design: the gains of eq. 33 and everything that explains them.

Saved as JSON. The keys ``K_P``, ``K_D``, ``K_T``, ``K_S`` (``n x n`` lists, link
coordinates, the paper's gains of eq. 33) and ``lambda_J`` are at the top level, so a
hand-written file with only those five keys is a valid gains file; everything else
(the controller's model, the groups, the modes) is optional on loading. The file's keys, their
checks and the old names still read: :mod:`flexjoint.design.gains_file`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import FloatArray, as_matrix
from .._json import jsonable
from ..errors import ValidationError
from .gains_file import MAX_GAIN, GroupRecord, ModeRecord, current_design_record, parse_gains
from .torque_shaping import MIN_LAMBDA_J

__all__ = ["MAX_GAIN", "Gains", "GroupDesign", "ModeDesign", "load_gains"]


@dataclass(frozen=True, eq=False)
class ModeDesign:
    """The design of one decoupled mode (eq. 25, 27).

    Attributes
    ----------
    group, index : int
        The group, and the mode's place in it (ascending ``M_Q``).
    joints : tuple of str
        The group's joints.
    M_Q : float
        Modal inertia [s^2].
    lambda_D : float
        Modal damping ``(Q^-1 D Q^-T)_jj`` [s]; equal to the group's ``lambda_D`` when
        ``D = lambda_D K``.
    k_P, k_D, k_T, k_S : float
        The modal gains of eq. 27 ([-], [s], [-], [s]).
    poles : numpy.ndarray of complex, shape (4,)
        The closed-loop poles of the mode model under these gains [rad/s].
    requested : numpy.ndarray of complex or None, shape (4,)
        The poles that were asked for (pole placement), else ``None``.
    locked_hz : float
        Natural frequency of the mode with the motor held, ``1 / (2 pi sqrt(M_Q))`` [Hz].
    """

    group: int
    index: int
    joints: tuple[str, ...]
    M_Q: float
    lambda_D: float
    k_P: float
    k_D: float
    k_T: float
    k_S: float
    poles: np.ndarray
    requested: np.ndarray | None
    locked_hz: float

    @property
    def designed_hz(self) -> FloatArray:
        """Natural frequencies of the closed-loop poles [Hz], shape ``(4,)``."""
        return np.abs(self.poles) / (2.0 * np.pi)

    @property
    def damping_ratios(self) -> FloatArray:
        """Damping ratios ``-Re(p)/|p|`` of the closed-loop poles, shape ``(4,)``."""
        return -self.poles.real / np.abs(self.poles)


@dataclass(frozen=True, eq=False)
class GroupDesign:
    """Per group: the double diagonalisation (eq. 24) and the damping fit.

    Attributes
    ----------
    joints : tuple of str
    indices : tuple of int
    Q : numpy.ndarray, shape (k, k)
        ``K_i = Q Q^T``, ``M_i = Q diag(M_Q) Q^T``.
    M_Q : numpy.ndarray, shape (k,)
        [s^2], ascending.
    lambda_D : float
        Least-squares scalar with ``D_i ~ lambda_D K_i``: ``trace(K_i^-1 D_i) / k`` [s].
    damping_deviation : float
        How far ``D_i`` is from ``lambda_D K_i``: ``||D_Q - lambda_D I||_F / ||D_Q||_F`` with
        ``D_Q = Q^-1 D_i Q^-T``; zero when ``D_i`` is exactly proportional to ``K_i``.
    modal_damping_coupling : float
        The part of that the per-mode design cannot see: ``||offdiag(D_Q)||_F / ||D_Q||_F``.
    """

    joints: tuple[str, ...]
    indices: tuple[int, ...]
    Q: FloatArray
    M_Q: FloatArray
    lambda_D: float
    damping_deviation: float
    modal_damping_coupling: float


@dataclass(eq=False)
class Gains:
    """Link-coordinate gains of eq. 33 with the data of their design.

    Attributes
    ----------
    joints : tuple of str
        Link order of the matrices.
    K_P, K_D, K_T, K_S : numpy.ndarray, shape (n, n)
        [N m/rad], [N m s/rad], [N m/rad], [N m s/rad]; block diagonal, symmetric for
        a modal design (eq. 29).
    lambda_J : float
        Shaped motor inertia factor [s^2] (eq. 22), at least
        :data:`~flexjoint.design.torque_shaping.MIN_LAMBDA_J`.
    method : str
        ``"mimo"``, ``"siso"`` or ``"file"`` (loaded without design data).
    design : dict
        How the modal gains were chosen (``{"rule": "poles" | "bandwidth" | "lqr" |
        "modal_gains", ...}``; a certified search adds ``certified``, ``speed_factor``,
        ``margin`` and ``limited_by``). JSON key ``design`` (``spec`` in files written
        by flexjoint 0.1, still read).
    K_c, D_c, J_c : numpy.ndarray or None, shape (n, n)
        The model the control law uses for ``K^-1 tau``, ``theta_d`` (eq. 39) and the
        torque feedback (eq. 22): the robot's ``K, D, J`` for MIMO, their diagonals for
        SISO; ``None`` means "the robot's".
    groups : list of GroupDesign
        Per joint group: its double diagonalisation (eq. 24) and damping fit.
    modes : list of ModeDesign
        In design order: by group, then ascending ``M_Q``.
    configuration : numpy.ndarray or None, shape (n,)
        Where ``M`` was taken for the design [rad].
    model : dict or None
        The model the gains were designed for: ``{"name": ..., "fingerprint": ...}``
        (:attr:`~flexjoint.model.robot.FlexibleJointRobot.fingerprint`); ``None`` for a hand-written file.
    """

    joints: tuple[str, ...]
    K_P: FloatArray
    K_D: FloatArray
    K_T: FloatArray
    K_S: FloatArray
    lambda_J: float
    method: str = "file"
    design: dict[str, Any] = field(default_factory=dict)
    K_c: FloatArray | None = None
    D_c: FloatArray | None = None
    J_c: FloatArray | None = None
    groups: list[GroupDesign] = field(default_factory=list)
    modes: list[ModeDesign] = field(default_factory=list)
    configuration: FloatArray | None = None
    model: dict[str, str] | None = None

    def __post_init__(self) -> None:
        self.joints = tuple(self.joints)
        n = len(self.joints)
        for name in ("K_P", "K_D", "K_T", "K_S"):
            setattr(self, name, as_matrix(getattr(self, name), name, n))
        for name in ("K_c", "D_c", "J_c"):
            if getattr(self, name) is not None:
                setattr(self, name, as_matrix(getattr(self, name), name, n))
        lj = float(self.lambda_J)
        if not (np.isfinite(lj) and lj > 0.0):
            raise ValidationError("lambda_J", "a positive number [s^2]", repr(self.lambda_J))
        if lj < MIN_LAMBDA_J:
            raise ValidationError("lambda_J", f"a shaped inertia factor of at least {MIN_LAMBDA_J:g} s^2 (smaller "
                                  "shapes no motor's inertia)", repr(self.lambda_J))  # fmt: skip
        self.lambda_J = lj

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)

    def controller_model(
        self, K: FloatArray, D: FloatArray, J: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(K_c, D_c, J_c)``: the gains' own controller model, or the given robot matrices.

        Parameters
        ----------
        K, D
            The robot's stiffness [N m/rad] and damping [N m s/rad], link coordinates, shape
            ``(n, n)``; returned where the gains carry no controller model (``K_c``, ``D_c``).
        J
            The robot's motor inertia in link coordinates (eq. 20) [kg m^2], shape ``(n, n)``;
            returned where the gains carry no ``J_c``.

        Returns
        -------
        tuple of numpy.ndarray
            ``(K_c, D_c, J_c)``, each of shape ``(n, n)``: the model the control law uses for
            ``K^-1 tau``, ``theta_d`` (eq. 39) and the torque feedback (eq. 22).
        """
        return (
            K if self.K_c is None else self.K_c,
            D if self.D_c is None else self.D_c,
            J if self.J_c is None else self.J_c,
        )

    def is_symmetric(self, rtol: float = 1e-9) -> bool:
        """True when all four gain matrices are symmetric (eq. 29 guarantees it for modal designs).

        Parameters
        ----------
        rtol
            Relative tolerance [-]: ``G`` counts as symmetric when ``max |G - G^T|`` is at most
            ``rtol * max(1, max |G|)``, for each of ``K_P``, ``K_D``, ``K_T``, ``K_S``.
        """
        return all(
            np.max(np.abs(G - G.T)) <= rtol * max(1.0, float(np.max(np.abs(G))))
            for G in (self.K_P, self.K_D, self.K_T, self.K_S)
        )

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        """The JSON content (see module doc); the design record under the names it is read with
        (:func:`~flexjoint.design.gains_file.current_design_record`), so that saving and loading agree."""

        out: dict[str, Any] = {
            "K_P": self.K_P,
            "K_D": self.K_D,
            "K_T": self.K_T,
            "K_S": self.K_S,
            "lambda_J": self.lambda_J,
            "joints": list(self.joints),
            "method": self.method,
            "design": current_design_record(self.design),  # the names a file is read under
            "units": {
                "K_P": "N m/rad",
                "K_D": "N m s/rad",
                "K_T": "N m/rad",
                "K_S": "N m s/rad",
                "lambda_J": "s^2",
                "poles": "rad/s as [re, im]",
                "M_Q": "s^2",
            },
        }
        if self.K_c is not None and self.D_c is not None and self.J_c is not None:
            out["controller_model"] = {"K": self.K_c, "D": self.D_c, "J": self.J_c}
        if self.configuration is not None:
            out["configuration"] = self.configuration
        if self.model is not None:
            out["model"] = dict(self.model)
        out["groups"] = [_to_record(g) for g in self.groups]
        out["modes"] = [_to_record(m) for m in self.modes]
        return jsonable(out)

    def save(self, path: str | Path) -> Path:
        """Write the gains as JSON, atomically; non-finite gains are refused (:mod:`flexjoint._output`), and so
        are gains that :func:`load_gains` would refuse (entries or ``lambda_J`` beyond :data:`MAX_GAIN`).

        Parameters
        ----------
        path
            The JSON file to write (the content of :meth:`to_dict`); checked before any work, its
            parent folders made as needed.

        Returns
        -------
        pathlib.Path
            The file written.

        Raises
        ------
        ValidationError
            Naming the matrix (or ``lambda_J``) beyond :data:`MAX_GAIN`: a design for a model whose numbers need
            such gains (a damping of 1e6 N m s/rad on a stiffness of 3e3 N m/rad) is no controller.
        """
        from .._output import check_output, json_text, write_text

        for name in ("K_P", "K_D", "K_T", "K_S", "lambda_J"):
            big = float(np.max(np.abs(getattr(self, name))))
            if big > MAX_GAIN:
                raise ValidationError(name, f"gains up to {MAX_GAIN:.0e} in size to save (larger is no controller, and "
                                      "no gains file holds it)", f"{big:.3g}")  # fmt: skip
        return write_text(check_output(path, "path"), json_text(self.to_dict(), "gains"))

    @classmethod
    def from_dict(
        cls, data: Any, source: str = "<dict>", n: int | None = None, joints: Sequence[str] | None = None, *,
        lambda_J_range: tuple[float, float] | None = None,
    ) -> Gains:  # fmt: skip
        """Read gains from their JSON content; ``n`` checks the matrix size against a model, ``joints`` the
        joint names (a file without names takes these).

        Parameters
        ----------
        data
            The JSON content: a mapping with at least ``K_P``, ``K_D``, ``K_T``, ``K_S`` (``n x n``
            lists, link coordinates) and ``lambda_J`` [s^2] (module doc).
        source
            What ``data`` came from (a file name), for the messages.
        n
            The model's number of joints, to check the matrices' size; default not checked.
        joints
            The model's joint names, in link order; a file that names its joints must name these,
            a file without names takes them; default not checked (a file without names gets
            ``j1, j2, ...``).
        lambda_J_range
            The model's range of ``lambda_J`` [s^2]
            (:func:`~flexjoint.design.torque_shaping.lambda_J_range`); default not checked (only against
            :data:`~flexjoint.design.torque_shaping.MIN_LAMBDA_J` and :data:`MAX_GAIN`).

        Returns
        -------
        Gains

        Raises
        ------
        ModelFileError
            Naming ``source`` and the key for a missing key, a matrix that is not
            ``n x n``, not finite or too large to be a gain (:data:`MAX_GAIN`), a bad
            ``lambda_J`` (or one outside ``lambda_J_range``), a controller model that is not
            a robot's (``K``, ``J`` positive definite, ``D`` symmetric positive semidefinite), a
            configuration that is not ``n`` finite angles, or joint names that are not the model's
            (:mod:`~flexjoint.design.gains_file`).
        """
        spec = parse_gains(data, source, n, joints, lambda_J_range=lambda_J_range)
        cm = spec.controller_model
        return cls(
            joints=tuple(spec.joints or ()),
            K_P=spec.K_P,
            K_D=spec.K_D,
            K_T=spec.K_T,
            K_S=spec.K_S,
            lambda_J=spec.lambda_J,
            method=spec.method,
            design=dict(spec.design or {}),
            K_c=None if cm is None else cm.K,
            D_c=None if cm is None else cm.D,
            J_c=None if cm is None else cm.J,
            groups=[_from_record(GroupDesign, row) for row in spec.groups],
            modes=[_from_record(ModeDesign, row) for row in spec.modes],
            configuration=spec.configuration,
            model=None if spec.model is None else {"name": spec.model.name, "fingerprint": spec.model.fingerprint},
        )

    def designed_for(self, robot: Any) -> str | None:
        """``None`` when these gains were made for ``robot`` (or do not say), else a sentence saying for which.

        Parameters
        ----------
        robot
            The model the gains are to be used with
            (:class:`~flexjoint.model.robot.FlexibleJointRobot`); its
            :attr:`~flexjoint.model.robot.FlexibleJointRobot.fingerprint` is compared with the one
            recorded in :attr:`model`.

        Returns
        -------
        str or None
            The sentence naming both models and their fingerprints, or ``None``.
        """
        if self.model is None or self.model.get("fingerprint") == robot.fingerprint:
            return None
        return (
            f"gains designed for model {self.model.get('name')!r} (fingerprint {self.model.get('fingerprint')}), "
            f"used with {robot.name!r} (fingerprint {robot.fingerprint})"
        )


_COMPLEX = ("poles", "requested")  # complex arrays, stored as [[re, im], ...]


def _to_record(obj: GroupDesign | ModeDesign) -> dict[str, Any]:
    """A design record as JSON content, one key per dataclass field (so none can be forgotten)."""
    out: dict[str, Any] = {}
    for f in fields(obj):
        v = getattr(obj, f.name)
        if f.name in _COMPLEX:
            v = None if v is None else [[float(z.real), float(z.imag)] for z in v]
        elif isinstance(v, tuple):
            v = list(v)
        out[f.name] = v
    return out


def _from_record(cls: type[Any], row: GroupRecord | ModeRecord) -> Any:
    """Inverse of :func:`_to_record`: the dataclass of a validated entry (:mod:`~flexjoint.design.gains_file`)."""
    return cls(**{f.name: getattr(row, f.name) for f in fields(cls)})


def load_gains(path: str | Path, n: int | None = None, joints: Sequence[str] | None = None, *,
               lambda_J_range: tuple[float, float] | None = None) -> Gains:  # fmt: skip
    """Load a gains JSON file; ``n`` is the model's number of joints, to check shapes, ``joints`` its joint
    names, ``lambda_J_range`` its range of ``lambda_J`` (:meth:`Gains.from_dict`).

    Parameters
    ----------
    path
        The gains file (JSON, as written by :meth:`Gains.save`, or by hand with the five keys of the
        module doc).
    n
        The model's number of joints, to check the matrices' size; default not checked.
    joints
        The model's joint names, in link order, checked against the file's (a file without names
        takes them); default not checked.
    lambda_J_range
        The model's range of ``lambda_J`` [s^2] (:func:`~flexjoint.design.torque_shaping.lambda_J_range`);
        default not checked.

    Returns
    -------
    Gains

    Raises
    ------
    ModelFileError
        For a file that cannot be read or is not JSON, and for the checks of :meth:`Gains.from_dict`,
        naming the file.
    """
    from .._input import read_json

    return Gains.from_dict(read_json(path, "gains file"), str(path), n, joints, lambda_J_range=lambda_J_range)
