"""The command line for the certificate: ``flexjoint certify`` and ``flexjoint design --certified``."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from cli_runner import Cli


def one_error_line(out: str, err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("flexjoint: error: ")
    assert "Traceback" not in out + err
    return lines[0]


@pytest.fixture
def mimo_file(tmp_path: Path, cli: Cli) -> Path:
    path = tmp_path / "g.json"
    code, _, err = cli("design", "testbed-45", "-o", str(path))
    assert code == 0, err
    return path


@pytest.fixture
def siso_file(tmp_path: Path, cli: Cli) -> Path:
    path = tmp_path / "siso.json"
    code, _, err = cli("design", "testbed-45", "--method", "siso", "-o", str(path))
    assert code == 0, err
    return path


def test_certify_a_mimo_design(cli: Cli, mimo_file: Path) -> None:
    code, out, err = cli("certify", "testbed-45", "--gains", str(mimo_file))
    assert code == 0
    assert err == ""
    assert out.startswith("testbed-45: CERTIFIED")
    for text in ("alpha = 18.076 N m/rad (exact", "60-64", "smallest margin", "decay rate"):
        assert text in out
    code, out, _ = cli("certify", "testbed-45", "--gains", str(mimo_file), "--strict")
    assert code == 0


def test_certify_json(cli: Cli, mimo_file: Path) -> None:
    code, out, err = cli("certify", "testbed-45", "--gains", str(mimo_file), "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    assert data["certified"] is True
    assert data["locally_stable"] is True
    assert isinstance(data["alpha"], float) and data["alpha"] == pytest.approx(18.076)
    assert isinstance(data["conditions"], list) and data["conditions"]
    for c in data["conditions"]:
        assert {"name", "equation", "margin", "holds"} <= set(c)
        assert isinstance(c["name"], str) and isinstance(c["equation"], str)
        assert isinstance(c["margin"], float) and isinstance(c["holds"], bool)
        assert c["holds"] == (c["margin"] > 0)
    assert {c["equation"] for c in data["conditions"]} >= {"22, 36", "52", "60-64"}


def test_certify_siso_gains_strict_and_not(cli: Cli, siso_file: Path) -> None:
    code, out, err = cli("certify", "testbed-45", "--gains", str(siso_file))
    assert code == 0 and err == ""
    assert "NOT CERTIFIED" in out
    assert "paper's proof does not apply" in out
    code, out, err = cli("certify", "testbed-45", "--gains", str(siso_file), "--strict")
    assert code == 3
    assert "NOT CERTIFIED" in out
    code, out, _ = cli("certify", "testbed-45", "--gains", str(siso_file), "--json", "--strict")
    assert code == 3
    data = json.loads(out)
    assert data["certified"] is False and data["paper_proof_applies"] is False


def test_certify_alpha_option(cli: Cli, mimo_file: Path) -> None:
    code, out, _ = cli("certify", "testbed-45", "--gains", str(mimo_file), "--alpha", "5", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["alpha"] == 5.0
    assert data["alpha_method"] == "user"
    code, out, _ = cli("certify", "testbed-45", "--gains", str(mimo_file), "--alpha", "5")
    assert "alpha = 5 N m/rad (user)" in out
    code, out, err = cli("certify", "testbed-45", "--gains", str(mimo_file), "--alpha", "-1")
    assert code == 2
    assert "alpha" in one_error_line(out, err)


def write_variant(tmp_path: Path, base: Path, name: str, change: Any) -> Path:
    data = json.loads(base.read_text())
    change(data)
    path = tmp_path / name
    path.write_text(json.dumps(data))  # Python's json writes NaN as a bare NaN, which it also reads
    return path


def _set(key: str, value: Any) -> Any:
    def change(d: dict[str, Any]) -> None:
        d[key] = value

    return change


def _nan_in(key: str) -> Any:
    def change(d: dict[str, Any]) -> None:
        d[key][0][1] = float("nan")

    return change


def _drop(key: str) -> Any:
    def change(d: dict[str, Any]) -> None:
        del d[key]

    return change


@pytest.mark.parametrize(
    ("change", "key", "what"),
    [
        (_set("K_P", [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]), "K_P", "shape (2, 2)"),
        (_set("K_D", [[1.0, 2.0]]), "K_D", "shape (2, 2)"),
        (_nan_in("K_T"), "K_T", "finite"),
        (_set("lambda_J", float("nan")), "lambda_J", "positive number"),
        (_drop("K_S"), "K_S", "missing"),
        (_drop("lambda_J"), "lambda_J", "missing"),
    ],
)
def test_certify_rejects_bad_gains_files(
    cli: Cli, tmp_path: Path, mimo_file: Path, change: Any, key: str, what: str
) -> None:
    path = write_variant(tmp_path, mimo_file, "bad.json", change)
    code, out, err = cli("certify", "testbed-45", "--gains", str(path))
    assert code == 2
    line = one_error_line(out, err)
    assert str(path) in line
    assert f": {key}: " in line
    assert what in line


def test_certify_nan_file_is_written_with_a_bare_nan(tmp_path: Path, mimo_file: Path) -> None:
    path = write_variant(tmp_path, mimo_file, "nan.json", _nan_in("K_T"))
    assert "NaN" in path.read_text()


def test_certify_rejects_unreadable_files(cli: Cli, tmp_path: Path) -> None:
    code, out, err = cli("certify", "testbed-45", "--gains", str(tmp_path / "none.json"))
    assert code == 2
    assert "no such gains file" in one_error_line(out, err)
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    code, out, err = cli("certify", "testbed-45", "--gains", str(bad))
    assert code == 2
    assert "not a readable JSON file" in one_error_line(out, err)
    code, out, err = cli("certify", "testbed-45")
    assert code == 2
    assert "--gains" in one_error_line(out, err)


def test_design_certified(cli: Cli, tmp_path: Path) -> None:
    path = tmp_path / "cert.json"
    code, out, err = cli("design", "testbed-45", "--certified", "-o", str(path))
    assert code == 0, err
    assert path.exists()
    spec = json.loads(path.read_text())["design"]
    assert spec["certified"] is True and spec["margin"] == 0.05
    assert re.search(r"eq\. \d+|the command budget|the loop as it runs|the torque limit", spec["limited_by"])
    code, out, _ = cli("certify", "testbed-45", "--gains", str(path), "--json", "--strict")
    assert code == 0
    data = json.loads(out)
    assert data["certified"] is True
    assert min(c["margin"] for c in data["conditions"]) >= 0.05
    code, out, err = cli("design", "testbed-45", "--certified", "--bandwidth-hz", "5")
    assert code == 2
    assert "--certified" in one_error_line(out, err)
    code, out, err = cli("design", "testbed-45", "--certified", "--method", "siso")
    assert code == 2
    assert "certified design" in one_error_line(out, err)


def test_certify_help(cli: Cli) -> None:
    code, out, _ = cli("certify", "--help")
    assert code == 0
    assert "Example" in out
    assert "--gains" in out and "--alpha" in out and "--strict" in out
