"""Experiment advice: which excitation would determine the parameters the data left poorly excited.

A parameter's standard error falls about in proportion to the excitation's amplitude
and to the square root of the record's length (the noise stays, the signal grows),
so a relative error ``r`` needs ``r / (POOR_EXCITATION / 2)`` times more of both
together: first the amplitude, up to the motors' torque limit, then the length.
What the band must hold depends on the parameter:

* stiffness ``K`` and damping ``D`` of a group show in the joint dynamics: the band must
  reach past the group's highest free resonance (:meth:`~flexjoint.model.FlexibleJointRobot.modal_analysis`);
* gravity ``a`` needs large, slow link motion: the band starts low (0.2 Hz at most);
* the rest (link and motor inertia, torque constant, friction, offsets, delays)
  need amplitude and length.

The advice is the options of ``flexjoint excite`` (:func:`~flexjoint.identification.excitation.multisine`)
that produce the excitation. :func:`load_advice_settings` reads them back from identify's JSON
(its ``advice`` entry, ``flexjoint excite --advice``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Protocol

import numpy as np
import pydantic
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from ..errors import DesignError
from ..model.robot import FlexibleJointRobot
from .data import Measurements

__all__ = ["MAX_ADVISED_DURATION_S", "POOR_EXCITATION", "ExperimentAdvice", "advise", "load_advice_settings",
           "longest_excitation"]

#: Relative standard error above which a parameter is reported as poorly excited.
POOR_EXCITATION = 0.1

#: Longest record advised [s].
MAX_ADVISED_DURATION_S = 600.0
#: Share of the motors' current limit (torque limit through the torque constant) advised at most.
LIMIT_SHARE = 0.8


@dataclass
class ExperimentAdvice:
    """An excitation for ``flexjoint excite`` and why.

    Attributes
    ----------
    reasons : list[str]
        One line per poorly excited parameter: what it needs.
    band_hz : tuple[float, float]
        ``(f_low, f_high)`` [Hz].
    peak_current : tuple of float
        Per motor [A], each within its motor's limit (:data:`LIMIT_SHARE` of it).
    duration_s, rate_hz : float
        [s], [Hz] (the rate of the data, which is enough for the model's resonances).
    """

    reasons: list[str] = field(default_factory=list)
    band_hz: tuple[float, float] = (0.5, 40.0)
    peak_current: tuple[float, ...] = (1.0,)
    duration_s: float = 20.0
    rate_hz: float = 2000.0
    #: for a closed-loop experiment, the options of ``excite`` that hold the robot (``--gains FILE``, ``--q-start``):
    #: the command then leaves the peaks to ``excite``, which scales them to the loop (:meth:`in_loop`)
    held: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if isinstance(self.peak_current, (int, float)):  # one peak for every motor
            self.peak_current = (float(self.peak_current),)
        self.peak_current = tuple(float(v) for v in self.peak_current)

    def command(self, model: str) -> str:
        """The ``flexjoint excite`` command line for ``model`` (the model file as given to ``identify``)."""
        import shlex

        lo, hi = self.band_hz
        peaks = ",".join(f"{v:.3g}" for v in self.peak_current)
        amplitude = f"--peak-current {peaks}" if not self.held else " ".join(shlex.quote(a) for a in self.held)
        return (f"flexjoint excite {shlex.quote(model)} --band-hz {lo:.3g},{hi:.4g} {amplitude} "
                f"--duration {self.duration_s:.4g} --rate-hz {self.rate_hz:.6g}")  # fmt: skip

    def in_loop(self, gains_file: str, q_start: Sequence[float] | None = None) -> ExperimentAdvice:
        """The same advice for a closed-loop experiment: held by the controller of ``gains_file`` (at ``q_start``
        [rad], default home), the peaks left to ``flexjoint excite --gains``, which scales them to the loop (a
        wider band spreads the same peak over more lines: fixed peaks would leave the motors too still).

        Parameters
        ----------
        gains_file
            The gains JSON of the controller that held the robot, as the user named it.
        q_start
            Where it held the robot [rad], or ``None`` for home.
        """
        from dataclasses import replace

        held: tuple[str, ...] = ("--gains", gains_file)
        if q_start is not None:
            held += ("--q-start", ",".join(f"{v:.6g}" for v in q_start))
        return replace(self, held=held)

    def to_dict(self, model: str) -> dict[str, Any]:
        """JSON content, with the command line for ``model`` (the model file as given to ``identify``)."""
        return {"reasons": list(self.reasons), "band_hz": list(self.band_hz), "peak_current": list(self.peak_current),
                "duration_s": self.duration_s, "rate_hz": self.rate_hz, "command": self.command(model)}  # fmt: skip


def _group_of(robot: FlexibleJointRobot, name: str) -> int | None:
    joint = name[name.index("[") + 1 :].split(",")[0].rstrip("]")
    for gi, g in enumerate(robot.groups):
        if joint in g.joints:
            return gi
    return None


class _Estimate(Protocol):
    """What advice reads of an identified parameter (:class:`~flexjoint.identification.fit.Parameter`)."""

    @property
    def name(self) -> str: ...
    @property
    def value(self) -> float: ...
    @property
    def std_error(self) -> float: ...
    @property
    def excited(self) -> bool: ...
    @property
    def resolution(self) -> float | None: ...


def advise(parameters: Sequence[_Estimate], band_hz: tuple[float, float], identified: FlexibleJointRobot,
           data: Measurements, robot: FlexibleJointRobot) -> ExperimentAdvice | None:  # fmt: skip
    """The excitation that would determine every poorly excited parameter, or None when none is.

    ``band_hz`` is the band of ``data`` [Hz]; ``robot`` the model given to identification
    (its torque limits bound the current); the resonances are those of ``identified``.
    """
    poor = [p for p in parameters if not p.excited]
    if not poor:
        return None
    rate = data.rate_hz
    lo, hi = band_hz
    duration = float(data.t[-1] - data.t[0]) + 1.0 / rate
    peaks = np.max(np.abs(data.excitation), axis=0)  # per motor [A]: the excitation's, not the controller's share
    ident = identified
    kt = ident.motors.torque_constant
    limit = robot.motors.torque_limit
    most = limit / kt * LIMIT_SHARE if limit is not None and kt is not None else 2.0 * peaks
    most = np.maximum(most, peaks)  # never advise less than the record had
    modes = ident.modal_analysis()
    new_lo, new_hi, new_duration = lo, hi, duration
    new_peaks = peaks.copy()
    reasons = []
    for p in poor:
        prefix = p.name.partition("[")[0]
        rel = abs(p.std_error / p.value) if p.value != 0 else np.inf
        if p.resolution is not None:  # an offset or a delay: judged against its resolution
            ratio = p.std_error / (0.5 * p.resolution)
        else:
            ratio = rel / (0.5 * POOR_EXCITATION)
        gain = float(min(ratio, 1e3)) if np.isfinite(ratio) else 1e3
        if prefix in ("K", "D") and (gi := _group_of(ident, p.name)) is not None:
            f_r = float(np.max(modes[gi].free_hz))
            if hi < 1.25 * f_r:
                new_hi = max(new_hi, min(1.25 * f_r, 0.45 * rate))
                reasons.append(f"{p.name}: the excitation ends at {hi:.3g} Hz, below the group's resonance at "
                               f"{f_r:.3g} Hz where the joint dynamics show: excite up to {new_hi:.3g} Hz")  # fmt: skip
                continue
        if prefix == "a" and lo > 0.2:
            new_lo = 0.2
            reasons.append(f"{p.name}: gravity needs large, slow link motion: start the band at 0.2 Hz "
                           "(and raise the amplitude)")  # fmt: skip
        motors = _motors_of(ident, p.name)
        amp = np.minimum(peaks[motors] * gain, most[motors])
        rest = gain / max(float(np.min(amp / np.maximum(peaks[motors], 1e-300))), 1.0)
        need = min(duration * rest**2, MAX_ADVISED_DURATION_S)
        new_peaks[motors] = np.maximum(new_peaks[motors], amp)
        new_duration = max(new_duration, need)
        on = f" on motor{'s' if len(motors) > 1 else ''} {', '.join(str(k + 1) for k in motors)}"
        what = f"{', '.join(f'{a:.3g}' for a in amp)} A peak{on}" + (f" for {need:.4g} s" if need > duration else "")
        short = " (even so it may stay short of 10 %: the record is at its longest advised)" if (
            duration * rest**2 > MAX_ADVISED_DURATION_S) else ""  # fmt: skip
        share = f"{100 * min(rel, 9.99):.0f} % of the value" if p.resolution is None else f"{p.std_error:.3g}"
        reasons.append(f"{p.name}: standard error {share} needs about {gain:.2g} times the excitation: "
                       f"{what}{short}")  # fmt: skip
    duration_s = float(np.ceil(new_duration))
    longest = longest_excitation(robot.n, (new_lo, new_hi), rate)
    if duration_s > longest:  # what excite makes: the advice must run as printed
        reasons.append(f"the record is advised at {longest:g} s, not {duration_s:g} s: flexjoint excite sums at most "
                       f"its limit of sine samples at {rate:g} Hz over {new_lo:.3g}-{new_hi:.3g} Hz")  # fmt: skip
        duration_s = longest
    return ExperimentAdvice(reasons, (new_lo, new_hi), tuple(float(v) for v in new_peaks), duration_s,
                            rate)  # fmt: skip


def longest_excitation(n: int, band_hz: tuple[float, float], rate_hz: float) -> float:
    """The longest whole number of seconds [s] :func:`~flexjoint.identification.excitation.multisine` accepts for
    ``n`` motors, ``band_hz`` [Hz] and ``rate_hz`` [Hz]: its sine samples (samples x frequencies x motors) within
    :data:`~flexjoint.identification.excitation.MAX_SINE_EVALUATIONS` and its arrays within the run's memory.

    Parameters
    ----------
    n
        Motors.
    band_hz
        ``(f_low, f_high)`` [Hz].
    rate_hz
        Sample rate [Hz].
    """
    from .._checks import MAX_RUN_BYTES
    from .excitation import MAX_SINE_EVALUATIONS

    lo, hi = band_hz
    d = float(np.floor(min(MAX_ADVISED_DURATION_S,
                           np.sqrt(MAX_SINE_EVALUATIONS / max(rate_hz * max(hi - lo, 1e-9) * n, 1e-300)) + 1.0,
                           MAX_RUN_BYTES / (8 * (3 * n + 2) + 8 * 64) / rate_hz)))  # fmt: skip
    while d > 1.0:
        freqs = int(np.floor(hi * d)) - int(np.ceil(lo * d)) + 1
        if float(round(d * rate_hz)) * max(freqs, 0) * n <= MAX_SINE_EVALUATIONS:
            break
        d -= 1.0
    return max(d, 1.0)


def _motors_of(robot: FlexibleJointRobot, name: str) -> list[int]:
    """The motors (indices from 0) whose excitation determines the parameter ``name``: its motor (``J_m[3]``),
    the motors of its joints' group (``K[j2,j3]``), else every motor."""
    inside = name[name.index("[") + 1 :].rstrip("]") if "[" in name else ""
    if inside.isdigit():
        return [int(inside) - 1]
    if inside.startswith(("tau_", "theta_m_", "q_")) and inside.rsplit("_", 1)[1].isdigit():
        k = int(inside.rsplit("_", 1)[1]) - 1
        gi = next(i for i, g in enumerate(robot.groups) if k in g.indices)
        return list(robot.groups[gi].indices)
    gi_ = _group_of(robot, name)
    return list(robot.groups[gi_].indices) if gi_ is not None else list(range(robot.n))


# ------------------------------------------------------------------ identify's JSON, read back
def _as_list(value: Any) -> Any:
    """One peak for every motor, as the list of one (an older file's); anything else as it is, for the checks."""
    return [value] if isinstance(value, (int, float)) and not isinstance(value, bool) else value


class _AdviceEntry(BaseModel):
    """The ``advice`` entry of identify's JSON (:meth:`ExperimentAdvice.to_dict`): finite numbers; its reasons
    and command line are not read."""

    model_config = ConfigDict(strict=True, allow_inf_nan=False, extra="ignore")

    band_hz: Annotated[list[float], Field(min_length=2, max_length=2)]  # [f_low, f_high] [Hz]
    peak_current: Annotated[list[float], BeforeValidator(_as_list)]  # [A], one or per motor
    duration_s: float  # [s]
    rate_hz: float  # [Hz]


class _Identification(BaseModel):
    """identify's JSON as far as advice goes: ``advice`` is required, ``null`` when every parameter was well
    excited."""

    model_config = ConfigDict(strict=True, extra="ignore")

    advice: _AdviceEntry | None


def load_advice_settings(path: str | Path, option: str = "--advice") -> dict[str, Any]:
    """The settings of :func:`~flexjoint.identification.excitation.multisine` that identify's JSON advises.

    Parameters
    ----------
    path
        The ``identification.json`` of ``flexjoint identify`` (:meth:`ExperimentAdvice.to_dict` in ``advice``).
    option
        The option or argument that named the file, for messages.

    Returns
    -------
    dict
        ``band_hz`` ``(f_low, f_high)`` [Hz], ``peak_current`` [A] (one or per motor), ``duration`` [s] and
        ``rate_hz`` [Hz]:
        keyword arguments of ``multisine``.

    Raises
    ------
    ModelFileError
        If the file cannot be read as JSON.
    DesignError
        Naming ``option``: advice ``null`` (every parameter was well excited: nothing to advise), no
        ``advice`` entry, or an entry whose values are not finite numbers (the key named).
    """
    from .._input import first_problem, read_json, short

    data = read_json(path, option)
    try:
        advice = _Identification.model_validate(data).advice
    except pydantic.ValidationError as exc:
        p = first_problem(exc, data)
        if len(p.parts) <= 1:  # not a mapping, or no advice entry, or an advice that is not a mapping
            raise DesignError(option, "the identification.json of flexjoint identify, with an 'advice' entry",
                              str(path)) from None  # fmt: skip
        what = "missing" if p.kind == "missing" else short(p.value)
        raise DesignError(option, "advice with band_hz [f_low, f_high], peak_current, duration_s and rate_hz "
                          "numbers", f"{path} ({p.key}: {what})") from None  # fmt: skip
    if advice is None:
        raise DesignError(option, "an identification whose advice is not empty (every parameter was well "
                          "excited: nothing to advise)", f"{path}: advice null")  # fmt: skip
    return {"band_hz": (advice.band_hz[0], advice.band_hz[1]), "peak_current": advice.peak_current,
            "duration": advice.duration_s, "rate_hz": advice.rate_hz}  # fmt: skip
