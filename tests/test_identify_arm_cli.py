"""A whole arm identified as a new user would, through the command line: a hidden truth (joint and motor
parameters up to 30 % off the nominal model) held by a soft controller and excited around its holding pose,
identified with the nominal model file; the identified file keeps the URDF and home and designs certified."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

import flexjoint as fj
from flexjoint.cli import main
from flexjoint.model.friction import Friction
from flexjoint.model.io import model_to_dict
from flexjoint.model.robot import FlexibleJointRobot, JointGroup, Motors

DATA = Path(__file__).parent / "data"


def _truth(robot: FlexibleJointRobot, seed: int = 1, share: float = 0.3) -> FlexibleJointRobot:
    """Joint and motor parameters differing from ``robot``'s by up to ``share`` (seeded)."""
    rng = np.random.default_rng(seed)
    n = robot.n

    def f(size: int | None = None) -> Any:
        return 1.0 + rng.uniform(-share, share, size)

    groups = tuple(JointGroup(g.joints, g.indices, g.coupling, g.stiffness * f(), g.damping * f(), g.coupling_kind)
                   for g in robot.groups)  # fmt: skip
    m = robot.motors
    assert m.friction is not None and m.torque_constant is not None
    fr = Friction.create(m.friction.coulomb * f(n), m.friction.viscous * f(n), m.friction.load,
                         m.friction.stick_velocity, n=n)  # fmt: skip
    motors = Motors.create(m.inertia * f(n), m.torque_constant * f(n), m.torque_limit, fr)
    return dataclasses.replace(robot, groups=groups, motors=motors, name=f"{robot.name}-truth")


def _ur5() -> FlexibleJointRobot:
    """The UR5 of tests/data with torque constants and friction (its file has neither)."""
    r = fj.load_model(DATA / "ur5" / "ur5.yaml")
    fr = Friction.create([4.0, 4, 3, 0.8, 0.8, 0.8], [3.0, 3, 2, 0.5, 0.5, 0.5], np.zeros(6), r.friction.stick_velocity,
                         n=6)  # fmt: skip
    return dataclasses.replace(r, motors=Motors.create(r.motors.inertia, [10.0, 10, 10, 2.5, 2.5, 2.5],
                                                       r.motors.torque_limit, fr))  # fmt: skip


def _panda() -> FlexibleJointRobot:
    """The Panda of tests/data (another maker's 7 joints, coupled by its default design) with torque constants and
    friction (its file has neither): 10 N m/A on the 87 N m joints, 2.5 on the 12 N m wrist; Coulomb friction 4 %
    and viscous 3 % of each limit."""
    r = fj.load_model(DATA / "panda" / "panda.yaml")
    lim = r.motors.torque_limit
    fr = Friction.create(0.04 * lim, 0.03 * lim, np.zeros(r.n), r.friction.stick_velocity, n=r.n)
    return dataclasses.replace(r, motors=Motors.create(r.motors.inertia, np.where(lim > 50, 10.0, 2.5), lim, fr))


def _with_payload(robot: FlexibleJointRobot, folder: Path, mass: float) -> FlexibleJointRobot:
    """``robot`` (a built-in URDF model) with ``mass`` [kg] more on its last link, at that link's centre of mass."""
    import importlib.resources
    import re

    text = importlib.resources.files("flexjoint.model.library").joinpath("medical-7dof.urdf").read_text()
    last = text.rindex("<mass value=")
    value = float(re.match(r'<mass value="([0-9.eE+-]+)"', text[last:]).group(1))  # type: ignore[union-attr]
    text = text[:last] + re.sub(r'value="[0-9.eE+-]+"', f'value="{value + mass}"', text[last:], count=1)
    (folder / "heavier.urdf").write_text(text, encoding="utf-8")
    spec = model_to_dict(robot, folder)
    spec["rigid_body"]["path"] = "heavier.urdf"
    (folder / "heavier.yaml").write_text(yaml.safe_dump(spec), encoding="utf-8")
    return fj.load_model(folder / "heavier.yaml")


#: arm -> (nominal model, the experiment's options, a payload on the last link [kg]): medical-7dof held bent
#: (upright, its joint 1 link is too light for the torque sensor to scale the motor) carrying 0.5 kg more than its
#: URDF says, the UR5 at home for 15 s (its wrist's link is light: held at a third of its free resonance, its k_t
#: is 0.4 % uncertain; held at the default 16 Hz it was 2-30 %), the Panda at home for 20 s (its default design
#: is coupled: held by the default, its wrist's k_t was 17 % off)
ARMS = {
    "medical-7dof": (lambda: fj.load_model("medical-7dof"), ["--duration", "10", "--q-start", "0,1.2,0,1.2,0,1,0"],
                     0.5),
    "ur5": (_ur5, ["--duration", "15"], 0.0),
    "panda": (_panda, ["--duration", "20"], 0.0),
}


@pytest.mark.slow
@pytest.mark.parametrize("arm", list(ARMS))
def test_a_hidden_truth_is_identified_through_the_command_line(arm: str, tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    make, options, payload = ARMS[arm]
    nominal = make()
    nominal_file = fj.save_model(nominal, tmp_path / "nominal.yaml")
    truth = _truth(_with_payload(nominal, tmp_path, payload) if payload else nominal)
    truth_file = fj.save_model(truth, tmp_path / "truth.yaml")
    start = options[options.index("--q-start") :][:2] if "--q-start" in options else []
    hold, exc, meas = tmp_path / "hold.json", tmp_path / "exc.csv", tmp_path / "meas.csv"

    def run(*argv: str) -> str:
        code = main([str(a) for a in argv])
        out, err = capsys.readouterr()
        assert code == 0, err
        return out

    run("design", nominal_file, "--bandwidth-hz", "hold", "-o", hold, *start)
    run("excite", nominal_file, "--gains", hold, "--rate-hz", "3000", "-o", exc, *options)
    run("simulate-experiment", truth_file, "--gains", hold, "--excitation", exc, "-o", meas, *start)
    rigid = ["--rigid-body"] if payload else []
    result = json.loads(run("identify", meas, "--model", nominal_file, "--gains", hold, "-o", tmp_path / "id",
                            "--json", *rigid))  # fmt: skip
    identified = fj.load_model(result["model_file"])
    # the URDF, its home and the sensors kept
    assert identified.rigid_body.constant_dynamics() is None
    assert identified.joints == nominal.joints and identified.sensors == nominal.sensors
    if nominal.home is not None:
        np.testing.assert_array_equal(identified.home, nominal.home)
    # the joint and motor parameters, against the hidden truth
    for g, gt in zip(identified.groups, truth.groups, strict=True):
        np.testing.assert_allclose(np.diag(g.stiffness), np.diag(gt.stiffness), rtol=0.02)
    m, mt = identified.motors, truth.motors
    assert m.torque_constant is not None and mt.torque_constant is not None
    np.testing.assert_allclose(m.torque_constant, mt.torque_constant, rtol=0.02)
    np.testing.assert_allclose(m.inertia, mt.inertia, rtol=0.05)
    # friction within 10 %; one the record leaves poorly excited (flagged, standard error over 10 %) within three
    # standard errors: its estimate moves with any detail of the run (the stick-slip of a motor that barely moves)
    found = {p["name"]: p for p in result["parameters"]}
    for name, got, want in (("f_c", identified.friction.coulomb, truth.friction.coulomb),
                            ("f_v", identified.friction.viscous, truth.friction.viscous)):  # fmt: skip
        for i, (a, b) in enumerate(zip(got, want, strict=True)):
            p = found[f"{name}[{i + 1}]"]
            assert p["value"] == pytest.approx(a, rel=1e-6)
            bound = 0.10 * b if p["excited"] else max(0.10 * b, 3.0 * p["std_error"])
            assert abs(a - b) <= bound, (p, b)
    assert all(abs(d) < 5e-5 for d in result["delays_s"].values()), result["delays_s"]  # none simulated [s]
    # the model validates in its loop; a payload the identified file does not carry (it is reported) shows there
    assert result["trustworthy"] or payload, result["warnings"]
    if payload:  # the payload the URDF does not have, at the last link's centre of mass (0.16 m along its z)
        found = {p["name"]: p for p in result["parameters"] if p["name"].startswith("payload.")}
        assert found["payload.mass"]["value"] == pytest.approx(payload, rel=0.02) and found["payload.mass"]["excited"]
        assert found["payload.m*c_z"]["value"] == pytest.approx(payload * 0.16, rel=0.02)
    # and the identified file designs certified
    gains = tmp_path / "gains.json"
    designed = json.loads(run("design", result["model_file"], "-o", gains, "--json"))["design"]
    assert designed.get("certified") is True, designed
    certificate = json.loads(run("certify", result["model_file"], "--gains", gains, "--json"))
    assert certificate["verdict"] == "certified" and certificate["certified"] is True, certificate["notes"]
