"""The exception hierarchy of flexjoint.

Every error raised on purpose by the package is a :class:`FlexJointError`. The
subclasses are also the matching built-in exception (``ValueError``,
``TypeError``, ...) so that code written against the built-ins keeps working.
Messages name the argument, what was expected and what came; the exceptions
keep that data as attributes.
"""

from __future__ import annotations

__all__ = [
    "CompilerError",
    "ControllabilityError",
    "DataError",
    "DesignError",
    "FlexJointError",
    "ModelFileError",
    "NotPositiveDefiniteError",
    "NotSymmetricError",
    "ShapeError",
    "SimulationError",
    "SingularMatrixError",
    "ValidationError",
]


class FlexJointError(Exception):
    """Base class of every error raised on purpose by flexjoint."""


class ValidationError(FlexJointError, ValueError):
    """An argument has the wrong value (not finite, out of range, inconsistent).

    Parameters
    ----------
    name
        Name of the offending argument as the caller wrote it.
    expected
        What was expected, in words.
    got
        What came, in words (a value, a shape, an eigenvalue).
    """

    def __init__(self, name: str, expected: str, got: str) -> None:
        self.name = name
        self.expected = expected
        self.got = got
        super().__init__(f"{name}: expected {expected}, got {got}")


class ShapeError(ValidationError):
    """An array argument has the wrong shape or cannot be read as numbers."""


class NotSymmetricError(ValidationError):
    """A matrix that must be symmetric is not (beyond the tolerance)."""


class NotPositiveDefiniteError(ValidationError):
    """A symmetric matrix that must be positive definite is not."""


class SingularMatrixError(ValidationError):
    """A matrix that must be invertible is singular or badly conditioned."""


class ModelFileError(FlexJointError, ValueError):
    """A model file cannot be read, or its content is invalid.

    Parameters
    ----------
    path
        The file (or ``"<string>"`` for text given directly).
    key
        The key path inside the file, for example ``groups[0].stiffness``;
        empty when the whole file is at fault.
    message
        What is wrong at that key.
    """

    def __init__(self, path: str, key: str, message: str) -> None:
        self.path = path
        self.key = key
        self.message = message
        where = f"{path}: {key}" if key else path
        super().__init__(f"{where}: {message}")


class DesignError(ValidationError):
    """A controller design request is ill-posed (bad poles, bad lambda_J, ...)."""


class ControllabilityError(DesignError):
    """A mode of the plant cannot be controlled from the motor input."""


class DataError(ValidationError):
    """Measurements that cannot be fitted (the message says which file, column or sample)."""


class SimulationError(FlexJointError, RuntimeError):
    """A simulation diverged or cannot be run.

    Parameters
    ----------
    message : str
        What happened, in words.
    time : float or None
        When it diverged [s].
    state : str or None
        Which state variable left the finite range first.

    Attributes
    ----------
    time : float or None
        When it diverged [s].
    state : str or None
        Which state variable left the finite range first (``q[j4]``, ``dtheta_m[2]``).
    """

    def __init__(self, message: str, time: float | None = None, state: str | None = None) -> None:
        self.time = time
        self.state = state
        super().__init__(message)


class CompilerError(FlexJointError, RuntimeError):
    """No C compiler, or generated C code did not compile (the compiler's message included)."""
