"""A robustness study stopped and resumed from its output folder: the finished samples kept, the summary that of
an uninterrupted run; another study's checkpoint refused naming what differs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import flexjoint as fj
from flexjoint._progress import ProgressEvent
from flexjoint.cli import main
from flexjoint.errors import ValidationError
from flexjoint.model.uncertainty import Uncertainty
from flexjoint.robustness import robustness
from flexjoint.robustness.checkpoint import CHECKPOINT_FOLDER

WIDE = {"stiffness": {"distribution": "uniform", "low": 0.5, "high": 40.0},
        "damping": {"distribution": "lognormal", "sigma": 1.0},
        "motor_inertia": {"distribution": "uniform", "low": 0.9, "high": 1.1}}  # fmt: skip


def test_a_study_interrupted_after_half_its_samples_resumes_to_the_same_summary(
    testbed: fj.FlexibleJointRobot, testbed_mimo: fj.Gains, tmp_path: Path
) -> None:
    u = Uncertainty.from_dict(WIDE)
    whole = robustness(testbed, testbed_mimo, u, 200, seed=3, workers=1)
    where = tmp_path / "unfinished"

    def stop_at_half(event: ProgressEvent) -> None:
        if event.done >= 100:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        robustness(testbed, testbed_mimo, u, 200, seed=3, workers=1, batch_size=25, checkpoint=where,
                   progress=stop_at_half)  # fmt: skip
    assert len(list(where.glob("batch-*.npz"))) == 4
    with pytest.raises(ValidationError, match=r"^checkpoint: expected a folder without an unfinished study .*got 4 "
                       r"finished batch file\(s\) in "):  # fmt: skip
        robustness(testbed, testbed_mimo, u, 200, seed=3, workers=1, checkpoint=where)
    with pytest.raises(ValidationError, match=r"^resume: expected a checkpoint of the same study in .*, got one "
                       r"whose 'seed' differs$"):  # fmt: skip
        robustness(testbed, testbed_mimo, u, 200, seed=4, workers=1, checkpoint=where, resume=True)
    seen: list[ProgressEvent] = []
    resumed = robustness(testbed, testbed_mimo, u, 200, seed=3, workers=1, batch_size=30, checkpoint=where,
                         resume=True, progress=seen.append)  # fmt: skip
    assert resumed.run["resumed_samples"] == 100 and seen[0].stage == "resumed: 100 samples kept"
    assert json.dumps(resumed.to_dict()) == json.dumps(whole.to_dict())
    assert json.dumps(resumed.rows) == json.dumps(whole.rows)
    resumed.checkpoint.remove()  # what save does once its files are written (the command-line test)
    assert not where.exists()
    with pytest.raises(ValidationError, match=r"^resume: expected a checkpoint folder to resume from, got none$"):
        robustness(testbed, testbed_mimo, u, 10, resume=True)


@pytest.mark.slow
def test_the_command_line_stopped_by_ctrl_c_resumes_with_resume(
    testbed_mimo: fj.Gains, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """SIGINT to ``flexjoint robustness -o DIR`` mid-study: exit 130 with where the samples are; the same command
    with ``--resume`` writes the summary of an uninterrupted run."""
    g, uf, out = tmp_path / "g.json", tmp_path / "u.yaml", tmp_path / "rob"
    testbed_mimo.save(g)
    Uncertainty.from_dict({k: WIDE[k] for k in ("stiffness", "damping")}).save(uf)
    argv = ["robustness", "testbed-45", "--gains", str(g), "--uncertainty", str(uf), "--samples", "800",
            "--workers", "1", "--batch-size", "20", "--seed", "1"]  # fmt: skip
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.Popen([sys.executable, "-m", "flexjoint.cli", *argv, "-o", str(out)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.monotonic() + 120
    while len(list((out / CHECKPOINT_FOLDER).glob("batch-*.npz"))) < 4 and proc.poll() is None:
        assert time.monotonic() < deadline, "no batch finished in 120 s"
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert f"flexjoint: interrupted; the finished samples are kept in {out / CHECKPOINT_FOLDER}/: the same command " \
        "with --resume continues it" in err  # fmt: skip
    kept = len(list((out / CHECKPOINT_FOLDER).glob("batch-*.npz")))
    assert 4 <= kept < 40
    capsys.readouterr()
    assert main([*argv, "-o", str(out)]) == 2
    assert "--resume on the command line, continues it" in capsys.readouterr().err
    assert main([*argv, "-o", str(out), "--resume"]) == 0
    assert not (out / CHECKPOINT_FOLDER).exists()
    assert main([*argv, "-o", str(tmp_path / "whole")]) == 0
    assert (out / "summary.json").read_text() == (tmp_path / "whole" / "summary.json").read_text()
    capsys.readouterr()
    assert main([*argv, "--resume"]) == 2
    assert capsys.readouterr().err.strip() == ("flexjoint: error: --resume: expected --output FOLDER: the folder of "
                                               "the study to continue, got no --output")  # fmt: skip
