"""SISO versus MIMO on the coupled test-bed: the paper's experiment (Figs. 5-6) and its report.

Default comparison: trajectory scenario (0.1 rad in 0.4 s on both joints), every
mode/joint at 1.5 x the slowest mode's frequency with damping 1, friction on with the
momentum observer, 3 kHz, seed 0. The paper's finding on the coupled pair: the MIMO
controller has the lower position error (especially on the coupled joint the SISO
design models worst) and the faster torque response on joint 4.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from flexjoint import SimulationSettings, ValidationError, load_model
from flexjoint._progress import ProgressEvent
from flexjoint.reports.compare import BANDWIDTH_FACTOR, Comparison, compare, default_bandwidth_hz
from flexjoint.reports.metrics import METRICS


@pytest.fixture(scope="module")
def cmp() -> Comparison:
    return compare(load_model("testbed-45"))


def row(cmp: Comparison, controller: str, joint: str) -> dict[str, Any]:
    (r,) = [r for r in cmp.rows() if r["controller"] == controller and r["joint"] == joint]
    return r


def test_default_specification(cmp: Comparison) -> None:
    robot = cmp.robot
    slowest = min(float(np.min(gm.locked_hz)) for gm in robot.modal_analysis())
    assert cmp.settings["bandwidth_hz"] == pytest.approx(BANDWIDTH_FACTOR * slowest)
    assert default_bandwidth_hz(robot) == pytest.approx([1.5 * slowest])  # one group: one bandwidth
    assert cmp.settings["group_bandwidth_hz"] == pytest.approx([1.5 * slowest])
    assert cmp.settings["damping_ratio"] == cmp.damping_ratio == 1.0
    assert cmp.settings["scenario"]["name"] == "trajectory"
    assert cmp.settings["compensation"] == "observer" and cmp.settings["friction"] is True
    assert set(cmp.gains) == set(cmp.results) == set(cmp.certificates) == {"SISO", "MIMO", "MIMO-certified"}
    assert cmp.certificates["MIMO-certified"].certified  # the proof-backed reference design
    assert cmp.gains["SISO"].lambda_J == cmp.gains["MIMO"].lambda_J == cmp.settings["lambda_J"]
    for label, res in cmp.results.items():
        assert res.metadata["seed"] == 0 and res.metadata["compensation"] == "observer", label
        assert res.metadata["controller"] == label.lower().removesuffix("-certified")
    # both simulated on the same reference with the same noise
    np.testing.assert_array_equal(cmp.results["SISO"].q_d, cmp.results["MIMO"].q_d)
    siso, mimo = cmp.results["SISO"], cmp.results["MIMO"]
    np.testing.assert_allclose(siso.tau_measured - siso.tau, mimo.tau_measured - mimo.tau, rtol=0, atol=1e-14)


def test_mimo_has_the_lower_position_error(cmp: Comparison) -> None:
    s4, s5, m4, m5 = (row(cmp, c, j) for c in ("SISO", "MIMO") for j in ("j4", "j5"))
    numbers = (
        f"RMS error [rad]: SISO j4 {s4['rms_error_rad']:.5g}, j5 {s5['rms_error_rad']:.5g}; "
        f"MIMO j4 {m4['rms_error_rad']:.5g}, j5 {m5['rms_error_rad']:.5g}. "
        f"Peak error j5 [rad]: SISO {s5['peak_error_rad']:.5g}, MIMO {m5['peak_error_rad']:.5g}"
    )
    assert m4["rms_error_rad"] + m5["rms_error_rad"] < s4["rms_error_rad"] + s5["rms_error_rad"], numbers
    assert m5["rms_error_rad"] < s5["rms_error_rad"], numbers
    assert m5["peak_error_rad"] < s5["peak_error_rad"], numbers
    assert m4["rms_error_rad"] <= 1.01 * s4["rms_error_rad"], numbers


def test_mimo_torque_response_on_joint_4_is_faster(cmp: Comparison) -> None:
    s4, m4 = row(cmp, "SISO", "j4"), row(cmp, "MIMO", "j4")
    numbers = f"torque response j4 [s]: SISO {s4['torque_response_s']:.5g}, MIMO {m4['torque_response_s']:.5g}"
    assert m4["torque_response_s"] < s4["torque_response_s"], numbers


def test_table_and_dict(cmp: Comparison) -> None:
    table = cmp.table()
    lines = table.splitlines()
    assert len(lines) == 7
    assert lines[0].split()[:2] == ["controller", "joint"]
    assert "rms_error [rad]" in lines[0] and "torque_response [s]" in lines[0]
    labels = ("SISO", "MIMO", "MIMO-certified")
    assert [ln.split()[:2] for ln in lines[1:]] == [[c, j] for c in labels for j in ("j4", "j5")]
    assert len({len(ln) for ln in lines}) == 1  # aligned
    data = cmp.to_dict()
    json.dumps(data)
    assert data["model"] == "testbed-45"
    assert set(data["certificates"]) == {"SISO", "MIMO", "MIMO-certified"}
    assert len(data["metrics"]) == 6 and set(data["metrics"][0]) == {"controller", "joint", *METRICS}


def test_write_report(cmp: Comparison, tmp_path: Path) -> None:
    report = cmp.write_report(tmp_path / "out")
    out = tmp_path / "out"
    assert report == out / "report.md"
    names = [
        "report.md",
        "torques.png",
        "errors.png",
        "metrics.csv",
        "metrics.json",
        "gains_siso.json",
        "gains_mimo.json",
        "gains_mimo-certified.json",
    ]
    for name in names:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    for png in ("torques.png", "errors.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = report.read_text(encoding="utf-8")
    assert "![torques](torques.png)" in text and "![errors](errors.png)" in text
    assert text.startswith("# SISO vs MIMO on testbed-45")
    assert cmp.table() in text
    csv = (out / "metrics.csv").read_text(encoding="utf-8").splitlines()
    assert csv[0] == ",".join(["controller", "joint", *METRICS]) and len(csv) == 7
    mj = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert mj["metrics"] == json.loads(json.dumps(cmp.to_dict()))["metrics"]
    for label in ("siso", "mimo"):
        g = json.loads((out / f"gains_{label}.json").read_text(encoding="utf-8"))
        assert g["method"] == label
        np.testing.assert_allclose(g["K_P"], cmp.gains[label.upper()].K_P)


def test_a_record_of_flexjoint_0_1_still_reads(cmp: Comparison, tmp_path: Path) -> None:
    """The record's ``damping_ratio`` was ``damping``: a comparison rebuilt from such a record reads it."""
    old = {k: v for k, v in cmp.settings.items() if k != "damping_ratio"} | {"damping": 0.7}
    again = Comparison(cmp.robot, old, cmp.gains, cmp.certificates, cmp.results, cmp.metrics, cmp.motors)
    assert again.damping_ratio == 0.7
    assert "damping 0.7, lambda_J" in again.write_report(tmp_path / "out").read_text(encoding="utf-8")


def test_settings_keywords_progress_and_the_former_damping_keyword() -> None:
    """``compare(robot, settings)`` is ``compare(robot, **fields)``; progress counts steps; ``damping=`` warns."""
    robot = load_model("testbed-45")
    seen: list[ProgressEvent] = []
    kw: dict[str, Any] = {"certified": False, "duration": 0.1, "command_budget": None}
    with pytest.warns(DeprecationWarning, match=r"damping_ratio"):
        old = compare(robot, damping=0.9, seed=2, rate_hz=2000.0, progress=seen.append, **kw)
    new = compare(robot, SimulationSettings(seed=2, rate_hz=2000.0), damping_ratio=0.9, **kw)
    assert old.settings["damping_ratio"] == new.settings["damping_ratio"] == 0.9 and "damping" not in old.settings
    assert old.settings["seed"] == 2 and old.settings["rate_hz"] == 2000.0
    for label in ("SISO", "MIMO"):
        assert old.results[label].equals(new.results[label]) and old.results[label].metadata["rate_hz"] == 2000.0
    assert [(e.done, e.total, e.unit) for e in seen] == [(0, 3, "steps"), (1, 3, "steps"), (2, 3, "steps")]
    assert [e.stage for e in seen] == [
        "designing and certifying SISO",
        "designing and certifying MIMO",
        "simulating SISO, MIMO: trajectory, 0.1 s at 2000 Hz",
    ]
    with pytest.raises(TypeError, match=r"^compare\(\) got an unexpected keyword argument 'speed'$"):
        compare(robot, speed=2.0)
    with pytest.raises(ValidationError, match=r"^compensation: expected one of \['none', 'exact', 'observer'\]"):
        compare(robot, compensation="magic")
