"""Gains files: every design record round-trips, and files written by flexjoint 0.1 still load."""

from __future__ import annotations

import json
from dataclasses import fields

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
