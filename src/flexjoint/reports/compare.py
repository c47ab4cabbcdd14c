"""SISO versus MIMO on the same robot and scenario: the paper's experiment (Figs. 5-6).

Both controllers are designed to the *same specification*: every mode (MIMO) or
joint (SISO) of a joint group gets a double pole pair at the group's bandwidth with
one damping ratio, and the same ``lambda_J`` (the MIMO default rule). The default
bandwidth of a group is 1.5 times the lowest open-loop natural frequency of its
modes (motors held, at the design configuration), damping 1: faster than the
group's slowest mode on its own, so that its slow joint is actively controlled, and
well inside the range where that mode keeps a positive shaped stiffness
(``1 + k_T > 0`` for a fourfold critically damped pole needs
``0.41 < omega / omega_0 < 2.41``). The joints of a group then have the same
closed-loop speed, which is how a joint specification is usually written, and the
question is who delivers it on the coupled plant. (One bandwidth for the whole
robot would slow the stiff roll joints of the 7-DOF arm to a tenth of their
natural frequency and leave them soft; ``bandwidth_hz=`` sets one anyway.) The MIMO design meets it on the
coupled plant; the SISO design meets it only on the diagonal model it sees. Both
are certified, simulated on the same scenario with the same seed, and measured
(:mod:`.metrics`). A third controller, the fastest certified MIMO design, shows what
the Lyapunov proof allows on the same scenario.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..design.gains import Gains
from ..design.state_feedback import design_mimo, design_siso
from ..design.torque_shaping import default_lambda_J
from ..model.robot import FlexibleJointRobot
from ..simulation.result import SimulationResult
from ..simulation.scenario import make_scenario
from ..simulation.simulate import check_simulation_options, simulate
from ..stability.certificate import Certificate, certify
from ..stability.certified import certified_design
from .metrics import METRICS, metrics
from .text import jsonable

__all__ = ["BANDWIDTH_FACTOR", "CERTIFIED_LABEL", "Comparison", "compare", "default_bandwidth_hz"]


@dataclass(eq=False)
class Comparison:
    """Designs, certificates, simulations and metrics of SISO and MIMO on one scenario."""

    robot: FlexibleJointRobot
    spec: dict[str, Any]
    gains: dict[str, Gains]
    certificates: dict[str, Certificate]
    results: dict[str, SimulationResult]
    metrics: dict[str, list[dict[str, Any]]] = field(default_factory=dict)

    def rows(self) -> list[dict[str, Any]]:
        """Flat table: one row per controller and joint."""
        return [{"controller": c, **row} for c, rows in self.metrics.items() for row in rows]

    def table(self) -> str:
        """The metrics as an aligned text table with units."""
        heads = ["controller", "joint"] + [f"{k.rsplit('_', 1)[0]} [{u}]" for k, u in METRICS.items()]
        rows = [[str(r["controller"]), str(r["joint"])] + [_fmt(r[k]) for k in METRICS] for r in self.rows()]
        widths = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(heads)]
        lines = ["  ".join(h.rjust(w) for h, w in zip(heads, widths, strict=True))]
        lines += ["  ".join(v.rjust(w) for v, w in zip(row, widths, strict=True)) for row in rows]
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON content: spec, verdicts and metrics."""
        return jsonable(
            {
                "model": self.robot.name,
                "spec": self.spec,
                "certificates": {
                    k: {"verdict": c.verdict, "certified": c.certified} for k, c in self.certificates.items()
                },
                "metrics": self.rows(),
            }
        )

    def write_report(self, out_dir: str | Path) -> Path:
        """Write ``report.md``, the figures (PNG), ``metrics.csv``/``metrics.json`` and the gains; return the report."""
        import json

        from .plots import plot_errors, plot_torques

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        f1 = plot_torques(self.results, out / "torques.png")
        f2 = plot_errors(self.results, out / "errors.png")
        (out / "metrics.json").write_text(json.dumps(self.to_dict(), indent=2), encoding="utf-8")
        keys = ["controller", "joint", *METRICS]
        csv = [",".join(keys)] + [",".join("" if r[k] is None else str(r[k]) for k in keys) for r in self.rows()]
        (out / "metrics.csv").write_text("\n".join(csv) + "\n", encoding="utf-8")
        for label, g in self.gains.items():
            g.save(out / f"gains_{label.lower()}.json")
        sc = self.spec["scenario"]
        lines = [
            f"# SISO vs MIMO on {self.robot.name}",
            "",
            f"Specification: every mode/joint of a group at the group's bandwidth "
            f"({', '.join(f'{b:.4g}' for b in self.spec['group_bandwidth_hz'])} Hz), damping "
            f"{self.spec['damping']:.3g}, lambda_J = {self.spec['lambda_J']:.4g} s^2. "
            f"Scenario: {sc['name']} ({sc['duration']:.3g} s); friction {'on' if self.spec['friction'] else 'off'}, "
            f"compensation: {self.spec['compensation']}; controller at {self.spec['rate_hz']:.0f} Hz, seed "
            f"{self.spec['seed']}.",
            "",
            "## Certificates",
            "",
        ]
        for label, c in self.certificates.items():
            lim = c.limiting()
            lines.append(
                f"- {label}: **{c.verdict}** (decay rate {c.decay_rate:.4g} 1/s; smallest margin eq. {lim.equation}, "
                f"{lim.name}: {lim.margin:.3g})"
            )
        lines += ["", "## Metrics", "", "```", self.table(), "```", ""]
        lines += ["## Figures", "", f"![torques]({f1.name})", "", f"![errors]({f2.name})", ""]
        lines += ["Metrics are defined in `flexjoint.reports.metrics`; data in metrics.csv / metrics.json.", ""]
        report = out / "report.md"
        report.write_text("\n".join(lines), encoding="utf-8")
        return report


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    return f"{v:.4g}"


#: Label of the certified MIMO design in a comparison.
CERTIFIED_LABEL = "MIMO-certified"

#: Default bandwidth of the comparison, relative to the robot's slowest mode.
BANDWIDTH_FACTOR = 1.5


def default_bandwidth_hz(robot: FlexibleJointRobot, lambda_J: float | None = None) -> list[float]:
    """Per group, ``1.5`` times the lowest open-loop (motors held) natural frequency of its modes [Hz].

    The modes are those of the MIMO design (at its design configuration).
    """
    probe = design_mimo(robot, lambda_J=lambda_J)
    return [
        BANDWIDTH_FACTOR * min(m.open_loop_hz for m in probe.modes if m.group == gi) for gi in range(len(robot.groups))
    ]


def compare(
    robot: FlexibleJointRobot,
    *,
    scenario: str = "trajectory",
    bandwidth_hz: float | None = None,
    damping: float = 1.0,
    lambda_J: float | None = None,
    duration: float | None = None,
    friction: bool = True,
    compensation: str = "observer",
    rate_hz: float = 3000.0,
    seed: int = 0,
    certified: bool = True,
    progress: Any = None,
) -> Comparison:
    """Design, certify and simulate SISO and MIMO to one specification (module doc).

    Parameters
    ----------
    robot
        The plant.
    scenario
        ``"step"``, ``"trajectory"`` or ``"disturbance"``.
    bandwidth_hz, damping
        The common specification; bandwidth default :func:`default_bandwidth_hz`.
    lambda_J
        Shaped inertia [s^2]; default the MIMO default rule, used for both.
    duration
        Scenario duration [s] (default the scenario's).
    friction, compensation, rate_hz, seed
        As in :func:`flexjoint.simulation.simulate`.
    certified
        Also run the fastest *certified* MIMO design
        (:func:`flexjoint.stability.certified.certified_design`), labelled ``MIMO-certified``:
        what a provably stable design achieves on the same scenario.
    progress
        Optional callable taking a message, called at each stage.
    """
    check_simulation_options(compensation=compensation, rate_hz=rate_hz)
    say = progress or (lambda msg: None)
    lam = (
        default_lambda_J([(robot.block(robot.J, gi), g.stiffness) for gi, g in enumerate(robot.groups)])
        if lambda_J is None
        else float(lambda_J)
    )
    group_bw = default_bandwidth_hz(robot, lam) if bandwidth_hz is None else [float(bandwidth_hz)] * len(robot.groups)
    probe_modes = design_mimo(robot, lambda_J=lam).modes
    bw_mimo = [group_bw[m.group] for m in probe_modes]
    bw_siso = [group_bw[robot.group_of(j)] for j in range(robot.n)]
    kwargs: dict[str, Any] = {} if duration is None else {"duration": duration}
    sc = make_scenario(scenario, robot, **kwargs)
    spec = {
        "bandwidth_hz": min(group_bw), "group_bandwidth_hz": group_bw, "damping": damping, "lambda_J": lam,
        "friction": friction, "compensation": compensation, "rate_hz": rate_hz, "seed": seed,
        "scenario": {"name": sc.name, "duration": sc.duration, **sc.events},
    }  # fmt: skip
    gains: dict[str, Gains] = {}
    certs: dict[str, Certificate] = {}
    results: dict[str, SimulationResult] = {}
    designs: list[tuple[str, Any]] = [
        ("SISO", lambda: design_siso(robot, bandwidth_hz=bw_siso, damping=damping, lambda_J=lam)),
        ("MIMO", lambda: design_mimo(robot, bandwidth_hz=bw_mimo, damping=damping, lambda_J=lam)),
    ]
    if certified:
        designs.append((CERTIFIED_LABEL, lambda: certified_design(robot).gains))
    for label, make in designs:
        say(f"designing and certifying {label}")
        g = make()
        gains[label] = g
        certs[label] = certify(robot, g)
        say(f"simulating {label}: {sc.name}, {sc.duration:.3g} s at {rate_hz:.0f} Hz")
        results[label] = simulate(
            robot, g, sc, rate_hz=rate_hz, friction=friction, compensation=compensation, seed=seed
        )
    cmp = Comparison(robot, spec, gains, certs, results)
    cmp.metrics = {label: metrics(res) for label, res in results.items()}
    return cmp
