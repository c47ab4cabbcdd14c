"""A long record through ``flexjoint identify``: time and peak memory of this code against another tree's, in turns.

Issue "Measurements as labs record them": a 600 s record at 3 kHz (247 MB of CSV) took 56 s and 3.16 GB,
most of it in ``numpy.genfromtxt``; the goal is at most a third of both, against the previous commit, in
the same run.

The record: the test-bed under the default multisine (of 60 s, repeated) for ``--duration`` s at ``--rate-hz``,
simulated by flexjoint and written as the format's CSV (once, into a temporary folder). Each turn runs the whole
command ``flexjoint identify FILE --model testbed-45 -o DIR`` (reading, checks, fit, validation, report and
figures) in a process of its own, first with ``--old``'s source tree on ``PYTHONPATH``, then with this one's,
BLAS on one thread, after a run of each on a 2 s record (numba compiles a tree's kernels into its cache on
first use: minutes, and gigabytes of compiler); each process reports its wall time and its peak resident memory
(``resource.getrusage``). Printed: per turn both, and the ratios new / old; then the best of the turns and
the largest identified stiffness difference between the two (the same estimates, read two ways).

Measured (docs/identification.md, "Long records"): against the commit before the issue's work, three turns, the
code before 34.5-37.9 s at 3.52 GB, this code 11.0-11.8 s at 1.10 GB: 0.31-0.33 of the time, 0.31 of the memory.

Run: python bench/bench_measurements.py --old /path/to/previous/checkout [--duration 600 --rate-hz 3000]
[--record /tmp/record.csv] (kept there for the next run)
(``git worktree add --detach /tmp/old <commit>`` makes such a checkout).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]

#: What each process runs: the command in-process, then its wall time [s] and peak RSS [bytes] as JSON.
RUNNER = """
import json, resource, sys, time
t0 = time.perf_counter()
from flexjoint.cli import main
code = main(sys.argv[1:])
wall = time.perf_counter() - t0
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print("BENCH " + json.dumps({"code": code, "wall_s": wall, "rss_bytes": rss}))
"""


def make_record(path: Path, duration: float, rate_hz: float) -> Path:
    """The test-bed's record as the format's CSV, written to ``path``."""
    from flexjoint.identification import multisine, simulate_experiment
    from flexjoint.model import load_model

    robot = load_model("testbed-45")
    period = min(duration, 60.0)  # multisine sums at most 2e10 sine samples: a 60 s one, repeated (it is periodic)
    _, one = multisine(robot, duration=period, rate_hz=rate_hz)
    N = round(duration * rate_hz)
    current = np.tile(one, (-(-N // one.shape[0]), 1))[:N]
    return simulate_experiment(robot, np.arange(N) / rate_hz, current).save_csv(path)


def run(tree: Path, record: Path, out: Path) -> dict[str, float]:
    """One ``flexjoint identify`` in a process of its own with ``tree``'s sources: its exit code, wall time, RSS."""
    env = {**os.environ, "PYTHONPATH": str(tree / "src"), "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    argv = ["identify", str(record), "--model", "testbed-45", "-o", str(out)]
    done = subprocess.run([sys.executable, "-c", RUNNER, *argv], env=env, capture_output=True, text=True, check=False)
    line = [ln for ln in done.stdout.splitlines() if ln.startswith("BENCH ")]
    if not line:
        raise RuntimeError(f"{tree}: {done.stderr.strip()[-500:]}")
    return dict(json.loads(line[-1][6:]))


def stiffness(out: Path) -> np.ndarray:
    """The identified ``K`` blocks of a run's identification.json."""
    data = json.loads((out / "identification.json").read_text(encoding="utf-8"))
    return np.concatenate([np.ravel(b) for b in data["stiffness"]])


def main(argv: list[str] | None = None) -> dict[str, list[dict[str, float]]]:
    """Measure and print (module doc); per tree, each turn's run."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--old", required=True, type=Path, help="the previous commit's checkout (its src/ is used)")
    ap.add_argument("--duration", type=float, default=600.0, help="record length [s]")
    ap.add_argument("--rate-hz", type=float, default=3000.0, help="sample rate [Hz]")
    ap.add_argument("--turns", type=int, default=2, help="runs of each tree, in turns")
    ap.add_argument("--record", type=Path, help="a record to use (made there first when missing)")
    args = ap.parse_args(argv)
    runs: dict[str, list[dict[str, float]]] = {"old": [], "new": []}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        record = args.record if args.record is not None else folder / "record.csv"
        if not record.is_file():
            make_record(record, args.duration, args.rate_hz)
        print(f"record: {args.duration:g} s at {args.rate_hz:g} Hz, {record.stat().st_size / 1e6:.0f} MB of CSV")
        warm = make_record(folder / "warm.csv", 2.0, args.rate_hz)
        for label, tree in (("old", args.old), ("new", HERE)):  # numba compiles a tree's kernels on first use
            run(tree.resolve(), warm, folder / f"warm-{label}")
        print(f"{'turn':>4} {'old [s]':>8} {'old [GB]':>9} {'new [s]':>8} {'new [GB]':>9} {'time':>6} {'memory':>7}")
        for turn in range(args.turns):
            for label, tree in (("old", args.old), ("new", HERE)):
                runs[label].append(run(tree.resolve(), record, folder / f"{label}{turn}"))
            o, n = runs["old"][-1], runs["new"][-1]
            print(f"{turn + 1:>4} {o['wall_s']:>8.1f} {o['rss_bytes'] / 1e9:>9.2f} {n['wall_s']:>8.1f} "
                  f"{n['rss_bytes'] / 1e9:>9.2f} {n['wall_s'] / o['wall_s']:>6.2f} "
                  f"{n['rss_bytes'] / o['rss_bytes']:>7.2f}")  # fmt: skip
        best = {k: (min(r["wall_s"] for r in v), min(r["rss_bytes"] for r in v)) for k, v in runs.items()}
        print(f"best: old {best['old'][0]:.1f} s, {best['old'][1] / 1e9:.2f} GB; new {best['new'][0]:.1f} s, "
              f"{best['new'][1] / 1e9:.2f} GB: time x{best['new'][0] / best['old'][0]:.2f}, memory "
              f"x{best['new'][1] / best['old'][1]:.2f} (the goal: at most 1/3 of both)")  # fmt: skip
        k_old, k_new = stiffness(folder / "old0"), stiffness(folder / "new0")
        print(f"largest stiffness difference between the two: {np.max(np.abs(k_new - k_old)):.3g} N m/rad "
              f"(codes {runs['old'][0]['code']:g} and {runs['new'][0]['code']:g})")
    return runs


if __name__ == "__main__":
    main()
