"""What an identification leaves behind: its files (model, report, JSON, uncertainty) and its summary lines.

:func:`save_identification` writes, into one folder, the identified model file, the validation
figures (and the elastic residual's), ``report.md`` (:func:`report_markdown`: the parameters with
their standard errors [their units], the measurement chain's offsets [N m] and delays [ms], the
validation fit, the experiment advice and the warnings), ``identification.json`` and
``uncertainty.yaml`` (the standard errors as an uncertainty for a robustness study,
:func:`~flexjoint.identification.fit.uncertainty_from_identification`).
:func:`summary_lines` and :func:`warning_lines` are what ``flexjoint identify`` prints.

No file and no line holds NaN or infinity: a standard error the data do not determine and a
validation fit of a model that diverged read ``undefined`` (the JSON: ``null``, with the reason in
``fit_undefined``); a parameter, offset, delay or model entry that is not finite is refused, naming it
(:meth:`~flexjoint.identification.result.Identification.check_finite`), before any file is written.
"""

from __future__ import annotations

import re
import shlex
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._json import jsonable
from .._output import json_text, safe_name
from ..errors import ValidationError
from ..model.robot import FlexibleJointRobot
from .advice import ExperimentAdvice
from .data import Measurements
from .fit import Identification
from .validate import Validation

__all__ = ["advice_of", "check_text", "checked_warnings", "diverges", "report_markdown", "save_identification",
           "summary_lines", "warning_lines"]

#: A number printed from NaN or infinity, in any of its spellings (Python, numpy, JSON, YAML), standing alone:
#: not a part of a word or a path (``info``, ``runs/inf-2/``)
_NONFINITE = re.compile(r"(?<![\w./\\-])[+-]?\.?(nan|inf|infinity)(?![\w/\\-])", re.IGNORECASE)


def _num(value: float, spec: str) -> str:
    """``value`` in the format ``spec``, or ``undefined`` when it is not a finite number."""
    return format(value, spec) if np.isfinite(value) else "undefined"


def check_text(what: str, text: str) -> str:
    """Refuse ``text`` (``what``: a file or the printed summary) that prints a NaN or an infinity, naming the
    line; return ``text``."""
    for i, line in enumerate(text.splitlines()):
        if _NONFINITE.search(line):
            raise ValidationError(what, "finite numbers to write", f"line {i + 1}: {line.strip()!r}")
    return text


def report_markdown(
    robot: FlexibleJointRobot, data: str, meas: Measurements, idn: Identification, val: Validation,
    model_file: str, figures: Sequence[Path], model: str | None = None,
) -> str:  # fmt: skip
    """``report.md``: the identification of ``robot`` from the measurement file ``data`` (module doc).

    ``model_file`` is the identified model's file name, ``figures`` the figures beside the report, ``model`` the
    model as the user named it (the advised command names it; default the model's name).
    """
    rows = [
        f"| {p.name} | {_num(p.value, '.6g')} | {_num(p.std_error, '.3g')} | {p.unit} "
        f"| {'yes' if p.excited else 'NO'} |"
        for p in idn.parameters
    ]
    warnings = checked_warnings(idn, val)
    trustworthy = idn.trustworthy and not val.warnings
    se = {p.name: p.std_error for p in idn.parameters}
    measured = [f"| {k} | offset | {_num(v, '+.4g')} | {_num(se[f'offset[{k}]'], '.2g')} | N m |"
                for k, v in idn.offsets.items()]  # fmt: skip
    measured += [f"| {k} | delay | {_num(1e3 * v, '+.4g')} | {_num(1e3 * se[f'delay[{k}]'], '.2g')} | ms |"
                 for k, v in idn.delays_s.items()]  # fmt: skip
    given = advice_of(idn, val)
    advice = [] if given is None else [
        "## Experiment advice", "", *(f"- {r}" for r in given.reasons), "",
        f"`{given.command(model or robot.name)}`", "",
    ]  # fmt: skip
    return "\n".join(
        [
            f"# Identification of {robot.name} from {data}",
            "",
            f"{meas.t.size} samples at {meas.rate_hz:.0f} Hz, excited {idn.band_hz[0]:.3g}-{idn.band_hz[1]:.3g} Hz. "
            f"Model file: `{model_file}`.",
            "",
            *(f"- record: {note}" for note in meas.notes),
            *([""] if meas.notes else []),
            "**The standard errors count sensor noise only and are not trustworthy: see the warnings.**"
            if not trustworthy else "Residual checks passed: the standard errors are the noise's.",
            "",
            "| parameter | value | std. error | unit | excited |",
            "|---|---|---|---|---|",
            *rows,
            "",
            "## Measurement chain (against the commanded current)",
            "",
            *(["| column | kind | value | std. error | unit |", "|---|---|---|---|---|", *measured]
              if measured else ["not estimated"]),
            "",
            "## Validation (identified model simulated on the measured current)",
            "",
            "```",
            val.table(),
            "```",
            "",
            *(f"![{f.stem}]({f.name})" for f in figures),
            "",
            *advice,
            *(f"- warning: {w}" for w in warnings),
            "",
        ]
    )  # fmt: skip


def advice_of(idn: Identification, val: Validation) -> ExperimentAdvice | None:
    """The experiment advice to give: the identification's, but none when the validation warned (a model that
    does not fit its record needs another model, not another excitation) or the residual checks failed.

    Parameters
    ----------
    idn, val
        The identification and its validation.
    """
    return idn.advice if idn.trustworthy and not val.warnings else None


def diverges(val: Validation) -> bool:
    """The identified model diverged when simulated on its own record (:func:`~.validate.validate`).

    Parameters
    ----------
    val
        The validation.
    """
    return val.undefined is not None and val.undefined.startswith("the identified model diverged")


def checked_warnings(idn: Identification, val: Validation) -> list[str]:
    """The identification's and the validation's warnings; when the validation failed, the poorly excited
    parameters' advice to excite more is replaced by the cause (a model that does not fit its record needs
    another model, not another excitation).

    Parameters
    ----------
    idn, val
        The identification and its validation.
    """
    from .table import MORE_EXCITATION

    if not val.warnings:
        return [*idn.warnings]
    cause = "a check failed: the validation's, not the excitation, is the likely cause"
    return [w.replace(MORE_EXCITATION, cause) for w in idn.warnings] + list(val.warnings)


def save_identification(
    folder: str | Path, robot: FlexibleJointRobot, data: str, meas: Measurements, idn: Identification,
    val: Validation, *, final: str | Path | None = None, model: str | None = None,
) -> dict[str, Any]:  # fmt: skip
    """Write the identification's files into ``folder`` (module doc); return ``identification.json``'s content.

    Parameters
    ----------
    folder
        An existing folder.
    robot
        The model identified (its name names the model file).
    data
        The measurement file's name, as the report cites it.
    meas, idn, val
        The measurements, the identification and its validation.
    final
        Where the folder will be when the caller is done (a temporary folder that is then moved):
        the paths recorded in the JSON are there (default ``folder``).
    model
        The model as the user named it (a file or a built-in name): the advised ``flexjoint excite`` command
        names it (default the model's name).
    """
    from ..model.io import save_model
    from .fit import COLOUR_LIMIT, uncertainty_from_identification
    from .residuals import plot_residuals
    from .validate import plot_validation

    out = Path(folder)
    there = out if final is None else Path(final)
    idn.check_finite()  # a parameter or model entry that is not finite: refused, named, before any file
    bad = diverges(val)  # not a model to design on: its name says so
    model_name = f"{safe_name(robot.name)}-identified{'-DIVERGES-not-a-model' if bad else ''}.yaml"

    def finite(fits: dict[str, list[float]]) -> dict[str, list[float | None]]:  # NaN: the model diverged
        return {k: [v if np.isfinite(v) else None for v in vals] for k, vals in fits.items()}

    warnings = checked_warnings(idn, val)
    if bad:
        warnings.append(f"the identified model diverges on its own record: written as {model_name}, not as a model "
                        "file to design with")  # fmt: skip
    result = {**idn.to_dict(), "fit": finite(val.fits), "model_fit": finite(val.model_fits),
              "fit_undefined": val.undefined, "warnings": warnings, "model_diverges": bad,
              "trustworthy": idn.trustworthy and not val.warnings, "model_file": str(there / model_name),
              "report": str(there / "report.md"), "record_notes": list(meas.notes)}  # fmt: skip
    given = advice_of(idn, val)
    result["advice"] = None if given is None else given.to_dict(model or robot.name)
    text = json_text(result, "identification.json")  # refuses NaN and infinity, naming the entry
    uncertainty = uncertainty_from_identification(idn)
    json_text(uncertainty.to_dict(), "uncertainty.yaml")
    model_path = save_model(idn.robot, out / model_name)  # refuses NaN and infinity too
    figs = plot_validation(val, out)
    if idn.elastic_residual is not None:  # a long record's figure from its first 200 s: the spectrum is the same
        shown = idn.elastic_residual[: int(200.0 * idn.rate_hz)]
        figs.append(plot_residuals(shown, idn.rate_hz, idn.band_hz, out, COLOUR_LIMIT))
    report = check_text("report.md", report_markdown(robot, data, meas, idn, val, model_path.name, figs, model))
    (out / "report.md").write_text(report, encoding="utf-8")
    (out / "identification.json").write_text(text, encoding="utf-8")
    uncertainty.save(out / "uncertainty.yaml")  # feeds flexjoint robustness
    return dict(jsonable(result))


def warning_lines(result: dict[str, Any]) -> list[str]:
    """The warnings of :func:`save_identification`'s ``result``, and one more when it is not trustworthy."""
    out = [str(w) for w in result["warnings"]]
    if not result["trustworthy"]:
        if any("a unit mistake, not a test-bed" in w for w in out):
            out.append("a check against the model's values failed (a unit mistake, above): the identified model is "
                       "not trustworthy")  # fmt: skip
        else:
            out.append("a residual check failed: the standard errors count sensor noise only and are not "
                       "trustworthy")  # fmt: skip
    return out


def summary_lines(idn: Identification, val: Validation, model: str, result: dict[str, Any]) -> list[str]:
    """The parameters with their standard errors, the validation fit, the advice and where the files are.

    ``model`` is the model as the user named it (the advised ``flexjoint excite`` command names it so),
    ``result`` :func:`save_identification`'s.
    """
    model_path, report = Path(result["model_file"]), Path(result["report"])
    folder = report.parent
    out = [f"{'parameter':<22} {'value':>12} {'std. error':>11}  unit"]
    for p in idn.parameters:
        flag = "" if p.excited else "  (poorly excited)"
        out.append(f"{p.name:<22} {_num(p.value, '>12.6g'):>12} {_num(p.std_error, '>11.3g'):>11}  {p.unit}{flag}")
    out += ["", "validation fit (1 - ||y - y_sim|| / ||y - mean y||):", *val.table().split("\n")]
    given = advice_of(idn, val)
    if given is not None:
        out += ["", "experiment advice:", *(f"  {r}" for r in given.reasons)]
        held = "".join(f" {shlex.quote(a)}" for a in given.held)
        out.append(f"  {given.command(model)}  (or: flexjoint excite {shlex.quote(model)} --advice "
                   f"{shlex.quote(str(folder / 'identification.json'))}{held})")  # fmt: skip
    out += [f"record: {note}" for note in result.get("record_notes", [])]
    out += ["", f"identified model: {model_path}", f"report: {report}"]
    out.append(f"uncertainty from the standard errors (for flexjoint robustness): {folder / 'uncertainty.yaml'}")
    check_text("the summary", "\n".join(out))
    return out
