"""Run the seeded fuzz campaign of the command line and print its report (always exit code 0).

    python bench/fuzz_campaign.py --cases 10000 --seed 0 [--jobs 2] [--kinds gains,urdf] [--repro /tmp/fuzz-repro]

Each case is ``tests/fuzzing.py``'s ``make_case(seed, index)``: a mutated input (gains, measurement,
excitation and reference CSVs, model YAML, URDF, uncertainty YAML, exported controller, command-line
values, output paths) run through ``flexjoint.cli.main`` in a forked child of this warm process.
The report: counts per outcome, per input kind and per command, the time per case, and every group
of failures (traceback, hang, crash, non-finite output, partial output, odd exit code) with one
reproducing command line. With ``--repro DIR`` each group's inputs go to ``DIR/<group>/work`` with
a ``cmd.sh`` that runs them in a fresh copy and a ``README.txt`` with the traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # the cases run side by side in forked children
os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import fuzzing as fz


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=1000, help="number of cases")
    ap.add_argument("--seed", type=int, default=0, help="campaign seed")
    ap.add_argument("--start", type=int, default=0, help="first case index")
    ap.add_argument("--jobs", type=int, default=2, help="forked cases at a time")
    ap.add_argument("--timeout", type=float, default=fz.DEFAULT_TIMEOUT_S, help="seconds before a case is a hang")
    ap.add_argument("--kinds", default="", help=f"comma-separated subset of {','.join(fz.KINDS)}")
    ap.add_argument("--repro", default="", help="write every failure group's inputs here (e.g. /tmp/fuzz-repro)")
    ap.add_argument("--json", default="", help="write every result as JSON to this file")
    ap.add_argument("--quiet", action="store_true", help="no per-case progress")
    args = ap.parse_args(argv)

    kinds = [k for k in args.kinds.split(",") if k] or None
    root = Path(tempfile.mkdtemp(prefix="flexjoint-fuzz-"))
    os.environ["FLEXJOINT_CACHE"] = str(root / "cache")
    t0 = time.monotonic()
    try:
        bases = fz.make_bases(root)
        t_bases = time.monotonic() - t0
        print(f"base files and warm-up: {t_bases:.1f} s ({root})", file=sys.stderr, flush=True)
        done = [0]
        t1 = time.monotonic()

        def progress(r: fz.Result) -> None:
            done[0] += 1
            if args.quiet:
                return
            if r.failed or done[0] % 100 == 0:
                rate = done[0] / max(1e-9, time.monotonic() - t1)
                tag = f"{r.outcome} {r.exc_type} {r.message[:90]!r}" if r.failed else ""
                print(f"[{done[0]}/{args.cases} {rate:.1f}/s] case {r.index} {r.kind}/{r.command} {tag}",
                      file=sys.stderr, flush=True)  # fmt: skip

        results = fz.campaign(
            args.seed, args.cases, kinds, jobs=args.jobs, timeout_s=args.timeout, bases=bases, root=root,
            start=args.start, progress=progress,
        )  # fmt: skip
        wall = time.monotonic() - t1
        print(fz.format_summary(results, wall, args.jobs))
        if args.repro:
            dirs = fz.write_repros(fz.failure_groups(results), bases, args.repro)
            print(f"\nreproducers: {len(dirs)} folders in {args.repro}/ (run <folder>/cmd.sh)")
        if args.json:
            Path(args.json).write_text(
                json.dumps([dataclasses.asdict(r) for r in results], indent=1, default=str), encoding="utf-8"
            )
            print(f"results: {args.json}")
    finally:
        shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
