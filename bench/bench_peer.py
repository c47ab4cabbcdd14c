"""flexjoint's closed loop against the engine users would pick instead: MuJoCo's bare ``mj_step`` from C, one run.

Issue "Speed against the engine users would pick instead". Per arm (``medical-7dof`` and the public UR5 of
``tests/data``), at the control period (3 kHz):

* **MuJoCo, bare**: ``bench/mj_step_bare.c``, compiled against the ``mujoco`` wheel's header and library, steps
  the arm's exported MJCF (``to_mjcf``, what ``export-mjcf`` writes: links, motors, elastic tendons, the motors'
  friction) from its rest pose under gravity, ``mj_step`` only (no controller, no sensors, nothing recorded), with
  RK4 and with implicitfast: the best of the repeats' mean time per step [us] (3 runs of ``duration`` per turn);
* **flexjoint**: ``fj.simulate`` of the arm's default design on ``point_to_point`` with everything a run has by
  default (friction with the observer, noisy quantised sensors, torque limits, recording), ``fast`` and ``exact``
  integration: the best run's wall time over its control periods [us per period] (3 runs per turn), preparing
  the run (reference, offsets, noise, packing) and making its result included.

Measured in turns (MuJoCo's programs and flexjoint's runs alternate, so a slow spell of the machine hits both);
printed with the ratios the issue asks about: fast over implicitfast (target at most 1) and exact over RK4 (target
at most 0.5).

Run: python bench/bench_peer.py
"""

from __future__ import annotations

import re
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import flexjoint as fj
from flexjoint._ccode import compiler
from flexjoint.export.mujoco_loop import mujoco_paths
from flexjoint.model import to_mjcf

RATE_HZ = 3000.0
SOURCE = Path(__file__).with_name("mj_step_bare.c")
UR5 = Path(__file__).resolve().parents[1] / "tests" / "data" / "ur5" / "ur5.yaml"
INTEGRATORS = ("RK4", "implicitfast")
MODES = ("fast", "exact")


def build(directory: Path) -> Path:
    """Compile ``mj_step_bare.c`` against MuJoCo (``-O2``, as the wheel's library is built optimised)."""
    cc = compiler()
    if cc is None:
        raise SystemExit("bench_peer: no C compiler")
    include, lib = mujoco_paths()
    exe = directory / "mj_step_bare"
    subprocess.run([cc, "-std=c11", "-O2", f"-I{include}", str(SOURCE), "-o", str(exe), f"-L{lib.parent}",
                    f"-l:{lib.name}", f"-Wl,-rpath,{lib.parent}", "-lm"], check=True)  # fmt: skip
    return exe


def rest_qpos(robot: fj.FlexibleJointRobot, model: Path, q: np.ndarray) -> list[float]:
    """MuJoCo's ``qpos`` of the arm at rest at ``q``: the links at ``q``, the motors deflected to hold gravity
    (placed by the joints' names, :func:`~flexjoint.model.to_mjcf`)."""
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(model))
    theta = robot.transmission.T_inv @ (q + np.linalg.solve(robot.K, robot.rigid_body.gravity(q)))
    qpos = np.zeros(m.nq)
    for j, name in enumerate(robot.joints):
        qpos[m.jnt_qposadr[m.joint(name).id]] = q[j]
        qpos[m.jnt_qposadr[m.joint(f"motor_{name}").id]] = theta[j]
    return [float(x) for x in qpos]


def mujoco_step_us(exe: Path, model: Path, integrator: str, qpos: list[float], steps: int, repeats: int) -> float:
    """The bare program's best mean time per step [us]."""
    done = subprocess.run([str(exe), str(model), integrator, str(steps), str(repeats), *map(repr, qpos)],
                          capture_output=True, text=True, check=True)  # fmt: skip
    found = re.search(r"\S+ (\S+) (\S+) us per step", done.stdout)
    assert found is not None, done.stdout
    return float(found.group(1))


def main(duration: float = 1.0, repeats: int = 5, quiet: bool = False,
         arms: tuple[str, ...] = ("medical-7dof", "ur5")) -> dict[str, float]:  # fmt: skip
    """Measure and print; return the figures per arm (``<arm>_<what>_us`` and the ratios)."""
    say = (lambda *a: None) if quiet else print
    out: dict[str, float] = {}
    steps = round(duration * RATE_HZ)
    with tempfile.TemporaryDirectory() as tmp:
        exe = build(Path(tmp))
        for arm in arms:
            robot = fj.load_model(str(UR5) if arm == "ur5" else arm)
            gains = fj.design(robot).gains
            sc = fj.make_scenario("point_to_point", robot, duration=duration)
            model = Path(tmp) / f"{arm}.xml"
            model.write_text(to_mjcf(robot, timestep=1.0 / RATE_HZ), encoding="utf-8")
            qpos = rest_qpos(robot, model, np.asarray(sc.q_start, dtype=float))
            periods = int(np.floor(sc.duration * RATE_HZ + 1e-9))
            for mode in MODES:  # compile or load the arm's loop
                fj.simulate(robot, gains, fj.make_scenario("point_to_point", robot, duration=0.01), integration=mode)
            best = dict.fromkeys((*INTEGRATORS, *MODES), np.inf)
            for _ in range(repeats):
                for integ in INTEGRATORS:
                    best[integ] = min(best[integ], mujoco_step_us(exe, model, integ, qpos, steps, 3))
                for mode in MODES:
                    for _ in range(3):  # as MuJoCo's program: the best of 3 runs per turn
                        t0 = time.perf_counter()
                        fj.simulate(robot, gains, sc, integration=mode)
                        best[mode] = min(best[mode], (time.perf_counter() - t0) / periods * 1e6)
            for k, v in best.items():
                out[f"{arm}_{k}_us"] = v
            out[f"{arm}_fast_over_implicitfast"] = best["fast"] / best["implicitfast"]
            out[f"{arm}_exact_over_rk4"] = best["exact"] / best["RK4"]
            say(f"{robot.name} ({robot.n} joints, {2 * robot.n} degrees of freedom in MuJoCo), {duration:g} s at "
                f"{RATE_HZ:g} Hz, best of {repeats} (turns)")
            say(f"  MuJoCo bare mj_step from C: RK4 {best['RK4']:.2f} us, implicitfast {best['implicitfast']:.2f} us")
            say(f"  flexjoint closed loop (friction, observer, noisy sensors, recording): fast {best['fast']:.2f} us, "
                f"exact {best['exact']:.2f} us per period")
            say(f"  fast / implicitfast {out[f'{arm}_fast_over_implicitfast']:.2f} (target <= 1), exact / RK4 "
                f"{out[f'{arm}_exact_over_rk4']:.2f} (target <= 0.5)")
    return out


if __name__ == "__main__":
    main()
