"""Gains files: every design record round-trips, files written by flexjoint 0.1 and 0.2.0 still load, and every
bad entry is named with what was expected and what came."""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.design import GroupDesign, ModeDesign
from flexjoint.model import FlexibleJointRobot


@pytest.fixture(scope="module")
def gains(testbed: FlexibleJointRobot) -> fj.Gains:
    return fj.design_mimo(testbed, poles=[[-400, -420, -450 + 30j, -450 - 30j], [-60, -62, -65 + 5j, -65 - 5j]])


def test_every_field_of_the_design_records_is_written(gains: fj.Gains) -> None:
    data = gains.to_dict()
    assert set(data["groups"][0]) == {f.name for f in fields(GroupDesign)}
    assert set(data["modes"][0]) == {f.name for f in fields(ModeDesign)}
    back = fj.Gains.from_dict(json.loads(json.dumps(data)))
    assert back.to_dict() == data
    for a, b in zip(back.modes, gains.modes, strict=True):
        np.testing.assert_array_equal(a.poles, b.poles)
        assert a.requested is not None and b.requested is not None
        np.testing.assert_array_equal(a.requested, b.requested)
        assert (a.group, a.index, a.joints, a.locked_hz) == (b.group, b.index, b.joints, b.locked_hz)


def test_a_file_of_flexjoint_0_1_loads(gains: fj.Gains) -> None:
    """0.1 wrote the design record as ``spec`` and each mode's locked frequency as ``open_loop_hz``."""
    data = json.loads(json.dumps(gains.to_dict()))
    old = dict(data)
    old["spec"] = old.pop("design")
    old["modes"] = [{("open_loop_hz" if k == "locked_hz" else k): v for k, v in m.items()} for m in data["modes"]]
    assert fj.Gains.from_dict(old).to_dict() == data


def test_a_broken_mode_entry_names_the_key(gains: fj.Gains) -> None:
    data = json.loads(json.dumps(gains.to_dict()))
    del data["modes"][1]["k_T"]
    match = r"g.json: modes: expected the entries written by Gains.save \(KeyError"
    with pytest.raises(fj.ModelFileError, match=match):
        fj.Gains.from_dict(data, "g.json")


def test_the_record_models_have_one_key_per_field() -> None:
    """The file's models of the design records (pydantic) and the records (dataclasses) list the same keys."""
    from flexjoint.design.gains_file import GroupRecord, ModeRecord

    assert list(GroupRecord.model_fields) == [f.name for f in fields(GroupDesign)]
    assert list(ModeRecord.model_fields) == [f.name for f in fields(ModeDesign)]


DATA = Path(__file__).parent / "data" / "gains"


def test_a_design_record_with_the_old_names_reads_under_the_new_ones(testbed: FlexibleJointRobot) -> None:
    """``flexjoint design testbed-45 --certified`` of 0.2.0 wrote ``damping``, ``mode_speed_factors`` and
    ``mode_damping_ratios``: they read as ``damping_ratio``, ``speed_factors``, ``damping_ratios``."""
    path = DATA / "testbed-45-certified-0.2.0.json"
    raw = json.loads(path.read_text(encoding="utf-8"))
    old = raw["design"]
    gains = fj.load_gains(path, testbed.n, testbed.joints)
    new = gains.design
    assert not {"damping", "mode_speed_factors", "mode_damping_ratios"} & set(new)
    assert new["damping_ratio"] == old["damping"]
    assert new["speed_factors"] == old["mode_speed_factors"]
    assert new["damping_ratios"] == old["mode_damping_ratios"]
    from flexjoint.design.gains_file import RENAMED_DESIGN_KEYS

    assert list(new) == [RENAMED_DESIGN_KEYS.get(k, k) for k in old]  # in the file's order
    assert new["certified"] is True and new["limited_by"] == old["limited_by"]
    for name in ("K_P", "K_D", "K_T", "K_S"):
        np.testing.assert_array_equal(getattr(gains, name), np.array(raw[name]))
    assert gains.designed_for(testbed) is None and gains.modes[0].locked_hz == raw["modes"][0]["locked_hz"]


def test_a_record_with_both_names_keeps_the_new_one() -> None:
    from flexjoint.design.gains_file import current_design_record

    record = {"rule": "bandwidth", "damping": [0.7], "damping_ratio": [1.0], "mode_speed_factors": [2.0]}
    assert current_design_record(record) == {"rule": "bandwidth", "damping_ratio": [1.0], "speed_factors": [2.0]}
    data = {k: np.eye(1).tolist() for k in ("K_P", "K_D", "K_T", "K_S")} | {"lambda_J": 1e-3, "spec": record}
    assert fj.Gains.from_dict(data).design == {"rule": "bandwidth", "damping_ratio": [1.0], "speed_factors": [2.0]}


def _five_keys() -> dict[str, Any]:
    return {k: np.eye(2).tolist() for k in ("K_P", "K_D", "K_T", "K_S")} | {"lambda_J": 1e-4}


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        # numbers are numbers: no booleans, no text, finite
        (lambda d: d.update(lambda_J=True), r"lambda_J: expected a positive number \[s\^2\], got True$"),
        (lambda d: d.update(lambda_J=None), r"lambda_J: expected a positive number \[s\^2\], got None$"),
        (lambda d: d.update(lambda_J=float("inf")), r"lambda_J: expected a positive number \[s\^2\], got inf$"),
        (lambda d: d.update(lambda_J=1e13), r"lambda_J: expected a number up to 1e\+12 \[s\^2\], got 1(0){13}\.0$"),
        (lambda d: d["K_S"][1].__setitem__(1, True), r"K_S: expected an array of real numbers, got list \(booleans\)$"),
        (lambda d: d.update(method=None), r"method: expected a string \(mimo, siso, \.\.\.\), got None$"),
        (lambda d: d.update(joints=["a", 3]), r"joints: expected a list of joint names, got \['a', 3\]$"),
        (lambda d: d.update(joints="ab"), r"joints: expected a list of joint names, got 'ab'$"),
        (lambda d: d.update(model={"name": "x"}),
         r"model: expected \{'name': \.\.\., 'fingerprint': \.\.\.\}, got \{'name': 'x'\}$"),
        (lambda d: d.update(controller_model=[1]),
         r"controller_model: expected a mapping with the expected keys K, D, J, got \[1\]$"),
        (lambda d: d.update(controller_model={"K": [[1, 0], [0, 1]], "D": [[1, 0], [0, -1]], "J": [[1, 0], [0, 1]]}),
         r"controller_model\.D: expected a positive semidefinite matrix \(a damping \[N m s/rad\]; the controller "
         r"model is singular otherwise\), got smallest eigenvalue -1$"),
        (lambda d: d.update(configuration=[0.0, 2e4]),  # a home may be 1e4 rad (a joint without limits)
         r"configuration: expected joint angles \[rad\] of a configuration, up to 10000, got 2e\+04$"),
        (lambda d: d.update(configuration=[0.0, 1.0, 2.0]), r"configuration: expected shape \(2,\), got shape \(3,\)$"),
        (lambda d: d.update(design=3), r"design: expected a mapping \(the design's record\), got int$"),
        (lambda d: d.update(K_S=np.eye(3).tolist()), r"K_S: expected the size of K_P \(2x2\), got 3x3$"),
        # a broken design record is named by its section, the entry's key in the detail
        (lambda d: d.update(modes=[{"group": 0}]),
         r"modes: expected the entries written by Gains\.save \(KeyError: 'index'\), got modes\[0\] without it$"),
        (lambda d: d.update(groups=None),
         r"groups: expected the entries written by Gains\.save \(TypeError: groups: Input should be a valid list\), "
         r"got None$"),
    ],
)  # fmt: skip
def test_bad_entries_name_the_key_what_was_expected_and_what_came(edit: Any, message: str) -> None:
    data = _five_keys()
    edit(data)
    with pytest.raises(fj.ModelFileError, match=rf"^g\.json: {message}"):
        fj.Gains.from_dict(data, "g.json", joints=None if "joints" in data else ["j4", "j5"])


def test_a_broken_mode_names_the_entry_and_what_came(gains: fj.Gains) -> None:
    data = json.loads(json.dumps(gains.to_dict()))
    data["modes"][1]["poles"][2] = [1.0]
    short = r"modes\[1\]\.poles\[2\]: List should have at least 2 items after validation, not 1\), got \[1\.0\]$"
    written = r"modes: expected the entries written by Gains\.save \(ValueError: "
    with pytest.raises(fj.ModelFileError, match=written + short):
        fj.Gains.from_dict(data, "g.json")
    data["modes"][1]["poles"][2] = [1.0, float("nan")]
    with pytest.raises(fj.ModelFileError, match=r"\(ValueError: modes\[1\]\.poles\[2\]\[1\]: Input should be a finite"):
        fj.Gains.from_dict(data, "g.json")


def test_gains_with_a_record_of_the_old_names_save_as_they_load(gains: fj.Gains, tmp_path: Path) -> None:
    """Saving writes the names a file is read under: the saved gains and the loaded ones are the same gains (the
    exported C code's hash of its gains, checked before a SIL run, agrees)."""
    from dataclasses import replace

    from flexjoint.export import gains_hash

    old = replace(gains, design={"rule": "bandwidth", "bandwidth_hz": [100.0, 10.0], "damping": [0.7, 1.0]})
    assert old.to_dict()["design"] == {"rule": "bandwidth", "bandwidth_hz": [100.0, 10.0], "damping_ratio": [0.7, 1.0]}
    back = fj.load_gains(old.save(tmp_path / "g.json"), 2)
    assert back.to_dict() == old.to_dict() and gains_hash(back) == gains_hash(old)
