"""``flexjoint identify`` on degenerate records: a refusal naming the column, or finite files.

Each record is one short good record with one change: a column scaled by 1e-300 (nothing but
quantisation against its sensor), a column's sign reversed, two columns swapped, ``q_j`` a copy of
``theta_m_j``. The command either exits 2 with one line naming what is wrong, or exits 0 with no NaN
or infinity in any file it wrote nor in what it printed (a fit it cannot define reads ``undefined``).
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from cli_runner import Cli
from flexjoint.errors import ValidationError
from flexjoint.identification import columns_for, multisine, simulate_experiment
from flexjoint.identification.data import Measurements
from flexjoint.identification.report import check_text
from flexjoint.identification.result import Identification, Parameter
from flexjoint.identification.validate import Validation
from flexjoint.model import FlexibleJointRobot

#: NaN or infinity as any writer spells it (Python, numpy, JSON, YAML)
NONFINITE = re.compile(r"(?<![A-Za-z])[+-]?\.?(nan|inf|infinity)(?![A-Za-z])", re.IGNORECASE)

HEADER = columns_for(2)
Change = Callable[[np.ndarray], None]


@pytest.fixture(scope="module")
def good(testbed: FlexibleJointRobot, tmp_path_factory: pytest.TempPathFactory) -> np.ndarray:
    """One short good record of the test-bed (4 s at 2 kHz), as its table ``(N, 9)``."""
    t, cur = multisine(testbed, duration=4.0, rate_hz=2000.0, seed=1)
    m = simulate_experiment(testbed, t, cur, seed=2)
    return np.hstack([m.t[:, None], m.current, m.theta_m, m.tau, m.q])


def scale(col: str, factor: float) -> Change:
    def change(a: np.ndarray) -> None:
        a[:, HEADER.index(col)] *= factor

    return change


def swap(c1: str, c2: str) -> Change:
    def change(a: np.ndarray) -> None:
        i, j = HEADER.index(c1), HEADER.index(c2)
        a[:, [i, j]] = a[:, [j, i]]

    return change


def copy(src: str, dst: str) -> Change:
    def change(a: np.ndarray) -> None:
        a[:, HEADER.index(dst)] = a[:, HEADER.index(src)]

    return change


def run(cli: Cli, good: np.ndarray, tmp_path: Path, change: Change) -> tuple[int, str, str, Path]:
    a = good.copy()
    change(a)
    data, out = tmp_path / "record.csv", tmp_path / "out"
    np.savetxt(data, a, delimiter=",", header=",".join(HEADER), comments="", fmt="%.17g")
    code, stdout, stderr = cli("identify", str(data), "--model", "testbed-45", "-o", str(out))
    return code, stdout, stderr, out


def error_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("flexjoint: error: "), err
    return lines[0]


#: refused before anything is fitted: case -> (change, the message's column and what it says)
REFUSED = {
    "tau_1 x 1e-300": (scale("tau_1", 1e-300), r"tau_1: expected a joint torque that varies by more than its sensor "
                       r"resolves \(the model's torque-sensor noise, 0\.02 N m\).*got a range of [0-9.e-]+ N m$"),
    "tau_2 x 1e-300": (scale("tau_2", 1e-300), r"tau_2: expected a joint torque that varies by more than"),
    "theta_m_1 x 1e-300": (scale("theta_m_1", 1e-300), r"theta_m_1: expected a motor position that varies by more "
                           r"than its sensor resolves \(two counts of the model's motor encoder"),
    "q_2 x 1e-300": (scale("q_2", 1e-300), r"q_2: expected a link position that varies by more than its sensor "
                     r"resolves \(1e-12 rad, finer than any sensor resolves\)"),
    "q_1 = theta_m_1": (copy("theta_m_1", "q_1"), r"q_1: expected a link position measured by its own sensor .*the "
                        r"deflection T theta_m - q is not measured and the stiffness cannot be identified, got q_1 "
                        r"equal to theta_m_1 in every row$"),
    "q_2 = theta_m_2": (copy("theta_m_2", "q_2"), r"q_2: expected .* got q_2 equal to theta_m_2 in every row$"),
    "tau_1 x -1": (scale("tau_1", -1.0), r"tau_1: expected a joint torque that grows with the deflection T theta_m - q "
                   r"of its joint j4 \(a spring; a static fit tau = o \+ K \(T theta_m - q\) gives its K\[j4,j4\]\), "
                   r"got -[0-9.e+]+ N m/rad: a sign reversed \(tau_1, or a theta_m or q column\) or two columns "
                   r"swapped\?$"),
    "tau_2 x -1": (scale("tau_2", -1.0), r"tau_2: expected a joint torque that grows with the deflection .* "
                   r"K\[j5,j5\]"),
    "tau_1 <-> tau_2": (swap("tau_1", "tau_2"), r"tau_1: expected a joint torque that grows with the deflection .* "
                        r"K\[j4,j4\]\), got -[0-9.e+]+ N m/rad: a sign reversed"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(REFUSED))
def test_a_record_that_cannot_define_the_fit_is_refused(cli: Cli, good: np.ndarray, tmp_path: Path,
                                                        case: str) -> None:  # fmt: skip
    change, message = REFUSED[case]
    code, out, err, folder = run(cli, good, tmp_path, change)
    assert code == 2, err
    line = error_line(err)
    assert re.search(r"record\.csv: " + message, line), line
    assert not folder.exists() and out == ""


#: the fit decides: refused (exit 2, one line) or written with finite numbers (exit 0)
FITTED = {
    "theta_m_1 x -1": scale("theta_m_1", -1.0),
    "q_1 x -1": scale("q_1", -1.0),
    "q_2 x -1": scale("q_2", -1.0),
    "theta_m_1 <-> q_1": swap("theta_m_1", "q_1"),
    "current_1 <-> current_2": swap("current_1", "current_2"),
    "q_1 <-> q_2": swap("q_1", "q_2"),
    "theta_m_1 <-> theta_m_2": swap("theta_m_1", "theta_m_2"),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(FITTED))
def test_a_degenerate_record_gives_a_refusal_or_finite_files(cli: Cli, good: np.ndarray, tmp_path: Path,
                                                             case: str) -> None:  # fmt: skip
    code, out, err, folder = run(cli, good, tmp_path, FITTED[case])
    assert code in (0, 2, 3), err
    if code == 2:
        # the record's checks name the column; the motor fit names the motor that slows with its current
        line = error_line(err)
        named = re.search(r"record\.csv: (current|theta_m|tau|q)_[12]: expected .*, got ", line)
        motor = re.search(r"record\.csv: current_[12] / theta_m_[12]: expected a motor that accelerates with its "
                          r"current \(positive J_m and torque constant\), got J_m\[[12]\] = ", line)  # fmt: skip
        assert named or motor, line
        assert not folder.exists()
        return
    assert not NONFINITE.search(out + err), out + err
    written = sorted(p for p in folder.iterdir() if p.suffix in (".md", ".json", ".yaml"))
    result = json.loads((folder / "identification.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    # a model that diverges on its own record: exit 3, and its file's name says it is not a model to use
    diverges = result["model_diverges"]
    model = f"testbed-45-identified{'-DIVERGES-not-a-model' if diverges else ''}.yaml"
    assert code == (3 if diverges else 0), err
    assert [p.name for p in written] == sorted(["identification.json", "report.md", model, "uncertainty.yaml"])
    for p in written:
        text = p.read_text(encoding="utf-8")
        assert not NONFINITE.search(text), f"{p.name}: {NONFINITE.search(text)}"
    if result["fit_undefined"] is not None:  # the model diverged: said so, in words, in the report and the table
        assert result["fit_undefined"].startswith("the identified model diverged at t = ")
        assert f"undefined: {result['fit_undefined']}" in (folder / "report.md").read_text()
        assert f"undefined: {result['fit_undefined']}" in out


def test_an_undefined_fit_reads_undefined_with_its_reason(good: np.ndarray) -> None:
    m = Measurements(good[:, 0], good[:, 1:3], good[:, 3:5], good[:, 5:7], good[:, 7:9])
    nan = {name: [float("nan"), 0.5] for name in ("tau", "q")}
    v = Validation(m, None, nan, dict(nan), [], undefined="the identified model diverged at t = 1.25 ms")
    lines = v.table().splitlines()
    assert lines[1].split() == ["tau", "undefined", "50.0%"], lines
    assert lines[-1] == "undefined: the identified model diverged at t = 1.25 ms"
    assert "nan" not in v.table().lower()


def test_nothing_non_finite_is_written(testbed: FlexibleJointRobot) -> None:
    with pytest.raises(ValidationError, match=r"^report\.md: expected finite numbers to write, got line 2: "
                       r"'\| K\[j4,j4\] \| nan \|'$"):  # fmt: skip
        check_text("report.md", "# title\n| K[j4,j4] | nan |\n")
    for bad in ("-inf", "(nan %)", "K = inf,", "nan%", "Infinity", ".nan"):
        with pytest.raises(ValidationError, match=r"^the summary: expected finite numbers to write, got line 1: "):
            check_text("the summary", f"value {bad} here")
    fine = "information: infinitely many, finite; report: runs/inf-2/report.md, nan_out/x.yaml, my-inf\n"
    assert check_text("the summary", fine) == fine
    idn = Identification([Parameter("K[j4,j4]", 3e3, float("inf"), "N m/rad", False)], testbed)
    assert idn.check_finite() is idn  # a standard error the data do not determine is allowed ...
    assert idn.to_dict()["parameters"][0]["std_error"] is None  # ... and written as null
    bad = Identification([Parameter("K[j4,j4]", float("nan"), 1.0, "N m/rad", True)], testbed)
    with pytest.raises(ValidationError, match=r"^identified parameter K\[j4,j4\]: expected a finite value \(the fit "
                       r"is undefined: the data cannot determine it\), got nan$"):  # fmt: skip
        bad.check_finite()
