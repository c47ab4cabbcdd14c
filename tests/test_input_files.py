"""Input files read through pydantic (``flexjoint._input``): the key path of a problem, which problem is
reported first, and identify's advice read back for ``flexjoint excite --advice``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pytest
from pydantic import BaseModel, ConfigDict, Field

from flexjoint.cli import main
from flexjoint.errors import DesignError, ModelFileError
from flexjoint.identification.advice import ExperimentAdvice, load_advice_settings
from flexjoint.identification.excitation import multisine

Capsys = pytest.CaptureFixture[str]


# ------------------------------------------------------------------ the reader
class _Strict(BaseModel):
    model_config = ConfigDict(strict=True, allow_inf_nan=False, extra="forbid")


class _A(_Strict):
    kind: Literal["a"]
    x: float


class _B(_Strict):
    kind: Literal["b"]
    y: list[int]


class _File(_Strict):
    entry: _A | _B = Field(discriminator="kind")
    rows: list[_A] = []


@pytest.mark.parametrize(
    ("data", "key", "message"),
    [
        ({"entry": {"kind": "a"}}, "entry.x", "required key is missing"),  # the tag 'a' is no key of the file
        ({"entry": {"kind": "b", "y": [1, "2"]}}, "entry.y[1]", "expected a valid integer, got '2'"),
        ({"entry": {"kind": "a", "x": 1, "z": 2}}, "entry.z", "unknown key"),
        ({"entry": {"kind": "a", "x": 1}, "rows": [{"kind": "a", "x": True}]}, "rows[0].x",
         "expected a valid number, got True"),
        ({"entry": {"kind": "a", "x": float("nan")}}, "entry.x", "expected a finite number, got nan"),
        # unknown keys first, then missing ones, then values; the shallowest first
        ({"entry": {"kind": "a", "x": "1"}, "extra": 1}, "extra", "unknown key"),
        ({"entry": {"kind": "a", "x": "1"}, "rows": [{"kind": "a"}]}, "rows[0].x", "required key is missing"),
        ({"rows": [{"kind": "a"}]}, "entry", "required key is missing"),
        ({1: 2, "entry": {"kind": "a", "x": 1}}, "1", "unknown key"),  # a key YAML read as a number
    ],
)  # fmt: skip
def test_the_first_problem_is_named_by_its_key_path(data: Any, key: str, message: str) -> None:
    from flexjoint._input import parse_input

    with pytest.raises(ModelFileError) as info:
        parse_input(_File, data, "f.yaml")
    assert (info.value.path, info.value.key, info.value.message) == ("f.yaml", key, message)


def test_a_validator_names_its_key_from_its_model() -> None:
    from pydantic import field_validator

    from flexjoint._input import parse_input
    from flexjoint.errors import ValidationError

    class Positive(_Strict):
        kind: Literal["a"]
        x: float

        @field_validator("x")
        @classmethod
        def _positive(cls, x: float) -> float:
            if x <= 0:
                raise ValidationError("x", "a positive number", f"{x:g}")
            return x

    class Outer(_Strict):
        inner: list[Positive]

    with pytest.raises(ModelFileError, match=r"^f\.yaml: inner\[1\]\.x: expected a positive number, got -1$"):
        parse_input(Outer, {"inner": [{"kind": "a", "x": 1}, {"kind": "a", "x": -1}]}, "f.yaml")


# ------------------------------------------------------------------ identify's advice, read back
GOOD = ExperimentAdvice(["D[j4-j5]: ..."], (0.5, 4.0), 2.5, 2.0, 1000.0).to_dict("testbed-45")  # a short one


def _identification(tmp_path: Path, advice: Any, name: str = "identification.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps({"parameters": [], "advice": advice}), encoding="utf-8")
    return path


def test_the_advised_settings_are_multisines_arguments(tmp_path: Path) -> None:
    settings = load_advice_settings(_identification(tmp_path, GOOD))
    assert settings == {"band_hz": (0.5, 4.0), "peak_current": [2.5], "duration": 2.0, "rate_hz": 1000.0}
    assert isinstance(settings["band_hz"], tuple)


@pytest.mark.parametrize(
    ("content", "got"),
    [
        # every parameter was well excited: nothing to advise
        ({"advice": None}, None),
        ({"parameters": []}, "entry"),
        ([1, 2], "entry"),
        ({"advice": [0.5, 40.0]}, "entry"),
        ({"advice": {**GOOD, "rate_hz": "1000"}}, " (advice.rate_hz: '1000')"),
        ({"advice": {**GOOD, "peak_current": True}}, " (advice.peak_current: True)"),
        ({"advice": {**GOOD, "band_hz": [0.5]}}, " (advice.band_hz: [0.5])"),
        ({"advice": {**GOOD, "band_hz": [0.5, 40.0, 80.0]}}, " (advice.band_hz: [0.5, 40.0, 80.0])"),
        ({"advice": {**GOOD, "band_hz": [0.5, float("nan")]}}, " (advice.band_hz[1]: nan)"),
        ({"advice": {k: v for k, v in GOOD.items() if k != "duration_s"}}, " (advice.duration_s: missing)"),
    ],
)
def test_bad_advice_is_named(tmp_path: Path, content: Any, got: str | None) -> None:
    path = tmp_path / "i.json"
    path.write_text(json.dumps(content), encoding="utf-8")
    with pytest.raises(DesignError) as info:
        load_advice_settings(path, "--advice")
    if got is None:
        want = ("--advice: expected an identification whose advice is not empty (every parameter was well excited: "
                f"nothing to advise), got {path}: advice null")  # fmt: skip
    elif got == "entry":
        want = f"--advice: expected the identification.json of flexjoint identify, with an 'advice' entry, got {path}"
    else:
        want = ("--advice: expected advice with band_hz [f_low, f_high], peak_current, duration_s and rate_hz "
                f"numbers, got {path}{got}")  # fmt: skip
    assert str(info.value) == want


def test_an_unreadable_advice_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(ModelFileError, match=r"nope\.json: no such --advice$"):
        load_advice_settings(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{", encoding="utf-8")
    with pytest.raises(ModelFileError, match=r"bad\.json: not a readable JSON file"):
        load_advice_settings(bad, "advice")


def test_excite_makes_the_advised_excitation(tmp_path: Path, capsys: Capsys) -> None:
    from flexjoint import load_model
    from flexjoint.identification import load_excitation

    path = _identification(tmp_path, GOOD)
    out = tmp_path / "x.csv"
    assert main(["excite", "testbed-45", "--advice", str(path), "-o", str(out)]) == 0, capsys.readouterr().err
    capsys.readouterr()
    _, current = load_excitation(out, 2)
    _, want = multisine(load_model("testbed-45"), **load_advice_settings(path))
    np.testing.assert_allclose(current, want, rtol=1e-10, atol=1e-12)


def test_excite_refuses_empty_advice_in_one_line(tmp_path: Path, capsys: Capsys) -> None:
    path = _identification(tmp_path, None)
    assert main(["excite", "testbed-45", "--advice", str(path), "-o", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    with pytest.raises(DesignError) as info:
        load_advice_settings(path)
    assert err == f"flexjoint: error: {info.value}\n"
    assert not (tmp_path / "x.csv").exists()
