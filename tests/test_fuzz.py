"""The command line under a seeded fuzz campaign (tests/fuzzing.py): no traceback, hang, NaN output or leftover.

Every CI run takes a small seeded share of the campaign, the same cases each time, per input kind;
``python -m pytest tests/test_fuzz.py --fuzz-cases 2000`` runs a longer one (the same seed, a superset
of the CI cases). A failure prints each failure group with the argv that reproduces it; the inputs of
case ``i`` are ``fuzzing.make_case(0, i, bases)`` (``python bench/fuzz_campaign.py`` writes them out).

The harness's own tests come first: known-good inputs classify as ``ok``, known-bad ones as
``refused``, and stand-in entry points that raise, hang, crash, leave output or write NaN classify as
such, so that a red campaign means the CLI, not the harness.
"""

from __future__ import annotations

import json
import math
import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import fuzzing as fz

SEED = 0
#: Cases per input kind on every CI run (88 cases: the whole file takes about 30 s on two idle cores).
CI_CASES_PER_KIND = 8
JOBS = max(2, min(4, os.cpu_count() or 1))


@pytest.fixture(scope="module")
def fuzz_root(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    root = tmp_path_factory.mktemp("fuzz")
    old = os.environ.get("FLEXJOINT_CACHE")
    os.environ["FLEXJOINT_CACHE"] = str(root / "cache")  # mutated URDFs compile here, not in ~/.cache
    yield root
    if old is None:
        os.environ.pop("FLEXJOINT_CACHE", None)
    else:
        os.environ["FLEXJOINT_CACHE"] = old


@pytest.fixture(scope="module")
def bases(fuzz_root: Path) -> fz.Bases:
    return fz.make_bases(fuzz_root)


def _run(bases: fz.Bases, root: Path, argv: list[str], files: tuple[str, ...] = ()) -> fz.Result:
    return fz.run(fz.known_case(argv, bases, files), root)


# ---------------------------------------------------------------- the harness
@pytest.mark.parametrize(
    ("argv", "files"),
    [
        (["design", "testbed-45", "-o", "g.json"], ()),
        (["certify", "testbed-45", "--gains", "g.json"], ("g.json",)),
        (["simulate", "testbed-45", "--gains", "g.json", "--duration", "0.05", "-o", "run"], ("g.json",)),
        (["simulate", "testbed-45", "--gains", "g.json", "--reference", "plan.csv", "--duration", "0.1"],
         ("g.json", "plan.csv")),
        (["identify", "m.csv", "--model", "testbed-45", "-o", "idn"], ("m.csv",)),
        (["robustness", "testbed-45", "--gains", "g.json", "--uncertainty", "u.yaml", "--samples", "8",
          "--workers", "1", "-o", "rob"], ("g.json", "u.yaml")),
        (["simulate", "testbed-45", "--controller", "rt", "--duration", "0.05"],
         ("rt/fj_controller.json", "rt/fj_controller.c", "rt/fj_controller.h")),
        (["show", "tb.yaml"], ("tb.yaml",)),
        (["show", "arm.yaml", "--json"], ("arm.yaml", "medical-7dof.urdf")),
    ],
)  # fmt: skip
def test_known_good_inputs_classify_as_ok(bases: fz.Bases, tmp_path: Path, argv: list[str], files: tuple) -> None:
    r = _run(bases, tmp_path, argv, files)
    assert r.outcome == "ok", fz.format_failure(r) + "\n" + r.stderr + r.traceback


@pytest.mark.parametrize(
    "argv",
    [
        ["design", "testbed-45", "--damping", "-1"],
        ["design", "testbed-45", "--method", "nope"],
        ["certify", "testbed-45"],  # a required option missing: click's usage error
        ["show", "no-such-model"],
        ["simulate", "testbed-45", "--gains", "g.json", "--seed", "abc"],
    ],
)
def test_known_bad_inputs_classify_as_refused(bases: fz.Bases, tmp_path: Path, argv: list[str]) -> None:
    r = _run(bases, tmp_path, argv, ("g.json",))
    assert r.outcome == "refused", fz.format_failure(r) + "\n" + r.stderr
    assert r.message.startswith("flexjoint: error: ")


def _raises(argv: list[str]) -> int:
    raise ValueError("boom")


def _sleeps(argv: list[str]) -> int:
    time.sleep(30)
    return 0


def _stuck_in_native(argv: list[str]) -> int:
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})  # as in compiled code: the alarm is not handled
    time.sleep(30)
    return 0


def _nan_json(argv: list[str]) -> int:
    Path(argv[-1]).write_text(json.dumps({"K_P": [[1.0, math.nan]]}), encoding="utf-8")
    return 0


def _nan_csv(argv: list[str]) -> int:
    Path(argv[-1]).write_text("t,x\n0,1\n0.1,inf\n", encoding="utf-8")
    return 0


def _nan_npz(argv: list[str]) -> int:
    Path(argv[-1]).mkdir()
    np.savez(Path(argv[-1]) / "result.npz", t=np.array([0.0, np.nan]))
    return 0


def _finite_outputs(argv: list[str]) -> int:
    out = Path(argv[-1])
    out.mkdir()
    (out / "a.json").write_text(json.dumps({"x": [1.0, 2e300], "s": "nan is a word here"}), encoding="utf-8")
    (out / "b.csv").write_text("t,q_j4\n0,1e-300\n", encoding="utf-8")
    np.savez(out / "c.npz", t=np.arange(3.0))
    return 0


def _leaves_output(argv: list[str]) -> int:
    Path(argv[-1]).write_text("half", encoding="utf-8")
    print("flexjoint: error: refused after writing", file=__import__("sys").stderr)
    return 2


def _leaves_temp(argv: list[str]) -> int:
    Path(argv[-1]).write_text("{}", encoding="utf-8")
    Path(".out.json.tmp123").write_text("{}", encoding="utf-8")
    return 0


def _two_lines(argv: list[str]) -> int:
    import sys

    print("flexjoint: error: first line\nsecond line", file=sys.stderr)
    return 2


def _progress_then_error(argv: list[str]) -> int:
    import sys

    print("flexjoint: simulating step for 1 s at 3000 Hz ...", file=sys.stderr)
    print("warning: --gains: designed for another model; --strict refuses them", file=sys.stderr)
    print("flexjoint: error: duration: expected a positive duration [s], got nan", file=sys.stderr)
    return 2


def _segfault(argv: list[str]) -> int:
    os.kill(os.getpid(), signal.SIGSEGV)
    return 0


def _allocates(argv: list[str]) -> int:
    np.ones(2**40)  # 8 TiB: MemoryError under the child's RLIMIT_AS
    return 0


def _exit_one(argv: list[str]) -> int:
    return 1


@pytest.mark.parametrize(
    ("entry", "argv", "outcome", "exc_type"),
    [
        (_raises, ["design", "x"], "traceback", "ValueError"),
        (_sleeps, ["simulate", "x"], "hang", "Timeout"),
        (_stuck_in_native, ["simulate", "x"], "hang", "Timeout"),
        (_nan_json, ["design", "x", "-o", "g.json"], "nonfinite", "NonFinite"),
        (_nan_csv, ["excite", "x", "-o", "e.csv"], "nonfinite", "NonFinite"),
        (_nan_npz, ["simulate", "x", "-o", "run"], "nonfinite", "NonFinite"),
        (_finite_outputs, ["simulate", "x", "-o", "run"], "ok", ""),
        (_leaves_output, ["design", "x", "-o", "g.json"], "partial", "LeftBehind"),
        (_leaves_temp, ["design", "x", "-o", "out.json"], "partial", "Stray"),
        (_two_lines, ["design", "x"], "traceback", "IllFormedStderr"),
        (_progress_then_error, ["simulate", "x"], "refused", ""),
        (_segfault, ["design", "x"], "crash", "SIGSEGV"),
        (_allocates, ["design", "x"], "traceback", "MemoryError"),
        (_exit_one, ["design", "x"], "failed", "Exit1"),
    ],
)
def test_the_classifier_on_stand_in_entry_points(
    tmp_path: Path, entry: fz.Entry, argv: list[str], outcome: str, exc_type: str
) -> None:
    work = tmp_path / "work"
    work.mkdir()
    r = fz.run_case(argv, work, timeout_s=1.0, entry=entry, grace_s=1.0)
    assert (r.outcome, r.exc_type) == (outcome, exc_type), (r.message, r.stderr, r.traceback)
    if outcome == "hang" and entry is _sleeps:
        assert "_sleeps" in r.location  # where it hung


def test_cases_are_a_function_of_seed_and_index(bases: fz.Bases) -> None:
    first = [fz.make_case(SEED, i, bases) for i in range(3 * len(fz.SCHEDULE))]
    again = [fz.make_case(SEED, i, bases) for i in range(3 * len(fz.SCHEDULE))]
    assert first == again
    assert {c.kind for c in first} == set(fz.KINDS)
    assert {c.command for c in first} >= set(fz.COMMANDS) - {"models"}
    assert [c.argv for c in first] != [c.argv for c in (fz.make_case(SEED + 1, i, bases) for i in range(len(first)))]


def test_a_campaign_filtered_by_kind_runs_the_same_cases(bases: fz.Bases, fuzz_root: Path) -> None:
    seen: list[fz.Case] = []
    real = fz.make_case

    def spy(seed: int, index: int, b: fz.Bases, timeout_s: float = fz.DEFAULT_TIMEOUT_S) -> fz.Case:
        case = real(seed, index, b, timeout_s)
        seen.append(case)
        return case

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(fz, "make_case", spy)
        results = fz.campaign(SEED, 2, kinds=["uncertainty"], bases=bases, root=fuzz_root / "filtered")
    assert [r.index for r in results] == [c.index for c in seen]
    assert all(fz.kind_of(r.index) == "uncertainty" for r in results)
    assert [r.argv for r in results] == [list(real(SEED, r.index, bases).argv) for r in results]


# ---------------------------------------------------------------- the campaign
def _cases_per_kind(config: pytest.Config) -> int:
    n = config.getoption("--fuzz-cases")
    return CI_CASES_PER_KIND if n is None else max(1, -(-int(n) // len(fz.KINDS)))


@pytest.mark.parametrize("kind", fz.KINDS)
def test_fuzz_campaign(request: pytest.FixtureRequest, bases: fz.Bases, fuzz_root: Path, kind: str) -> None:
    """No traceback, hang, crash, non-finite output, partial output or odd exit code on the seeded cases."""
    results = fz.campaign(
        SEED, _cases_per_kind(request.config), kinds=[kind], jobs=JOBS, timeout_s=20.0, bases=bases,
        root=fuzz_root / f"campaign-{kind}",
    )  # fmt: skip
    groups = fz.failure_groups(results)
    if groups:
        report = [f"{sum(len(g.results) for g in groups)} of {len(results)} {kind} cases break the contract:"]
        for g in groups:
            report.append(f"\n[{len(g.results)}x] " + fz.format_failure(g.first))
        pytest.fail("\n".join(report), pytrace=False)
