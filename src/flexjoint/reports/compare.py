"""SISO versus MIMO on the same robot and scenario: the paper's experiment (Figs. 5-6).

Both controllers are designed to the *same specification*, with one damping ratio
and the same ``lambda_J`` (the MIMO default rule). Two specifications:

``"group"`` (default for a robot with one joint group: the paper's test-bed)
    Every mode (MIMO) or joint (SISO) of a group gets a fourfold pole at the group's
    bandwidth: ``factor`` (default 1.5) times the lowest open-loop natural frequency
    of its modes (motors held, at the design configuration). A repeated pole set is
    the same in every coordinate system, so this is one joint specification that
    both controllers can state: every joint of the group equally fast. The MIMO
    design meets it on the coupled plant; the SISO design meets it only on the
    diagonal model it sees.
``"natural"`` (default for several groups: the whole arm)
    Every mode (MIMO) or joint (SISO, its diagonal model) at ``factor`` (default 1)
    times its *own* open-loop natural frequency. On the 7-DOF arm the modes of a
    group are 6 to 20 times apart (heavy pitch, light roll), and a fourfold
    critically damped pole keeps the shaped stiffness positive (``1 + k_T > 0``)
    only for ``0.41 < omega / omega_0 < 2.41``: no common group bandwidth exists,
    and the group specification leaves both controllers unstable there (measured:
    both linearised closed loops unstable). With the natural specification both
    aim at nearly the same pole set (the diagonal frequencies of a group are close
    to its modal ones); the MIMO closed loop has exactly those poles, the SISO
    closed loop has them only on its diagonal model.

``bandwidth_hz=`` sets one bandwidth for every mode and joint instead. The three
designs are certified, simulated on the same scenario with the same seed, and
measured (:mod:`.metrics`). A third controller, the fastest certified MIMO design,
shows what the Lyapunov proof allows on the same scenario.

The default scenario is the paper's trajectory for a one-group robot and
rest-to-rest motions of all joints through the workspace
(:func:`~flexjoint.simulation.scenario.point_to_point`) for a whole robot.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._json import jsonable
from .._progress import ProgressCallback, report
from ..design.budget import DEFAULT_COMMAND_BUDGET
from ..design.budget_fitter import BudgetFitter, FitConfig
from ..design.gains import Gains
from ..design.state_feedback import design_mimo, design_siso
from ..design.torque_shaping import default_lambda_J
from ..errors import ValidationError
from ..model.robot import FlexibleJointRobot
from ..simulation.batch import simulate_batch
from ..simulation.result import SimulationResult
from ..simulation.scenario import Scenario
from ..simulation.scenario_arg import as_scenario
from ..simulation.settings import SimulationSettings, with_options
from ..stability.certificate import Certificate, certify
from ..stability.certified import certified_design
from .actuators import saturation_check
from .claims import Claim, check_claims
from .metrics import METRICS, MOTOR_METRICS, metrics, motor_metrics

__all__ = [
    "BANDWIDTH_FACTOR",
    "CERTIFIED_LABEL",
    "DEFAULT_FACTOR",
    "SPECS",
    "Comparison",
    "compare",
    "default_bandwidth_hz",
    "default_spec",
    "specification",
]


@dataclass(eq=False)
class Comparison:
    """Designs, certificates, simulations and metrics of SISO and MIMO on one scenario.

    ``settings`` records how the comparison was made: ``spec`` (the name of the common
    specification: ``"group"``, ``"natural"`` or ``"bandwidth"``), ``factor``, the
    bandwidths [Hz] per group, mode and joint, ``damping_ratio`` (``damping`` in a record of
    flexjoint 0.1: :attr:`damping_ratio` reads either), ``lambda_J`` [s^2], the simulation options and the
    scenario.

    Attributes
    ----------
    robot : FlexibleJointRobot
        The plant both controllers ran on.
    settings : dict
        How the comparison was made (above).
    gains, certificates, results : dict
        By label (``"SISO"``, ``"MIMO"``): each design's :class:`Gains`, :class:`Certificate` and run.
    metrics, motors : dict of str to list of dict
        By label: per joint the run's metrics (errors [rad], torques [N m], times [s]; :func:`metrics`), per
        motor the command's [N m] (:func:`motor_metrics`).
    claims : list of Claim
        The paper's claims checked on the metrics (:mod:`flexjoint.reports.claims`).
    """

    robot: FlexibleJointRobot
    settings: dict[str, Any]
    gains: dict[str, Gains]
    certificates: dict[str, Certificate]
    results: dict[str, SimulationResult]
    metrics: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    motors: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    claims: list[Claim] = field(default_factory=list)

    @property
    def damping_ratio(self) -> float:
        """The common damping ratio [-] (the record's ``"damping_ratio"``, ``"damping"`` in flexjoint 0.1)."""
        sp = self.settings
        return float(sp["damping_ratio"] if "damping_ratio" in sp else sp["damping"])

    def describe_spec(self) -> str:
        """The specification in words, with its bandwidths [Hz]."""
        sp = self.settings

        def hz(values: list[float]) -> str:
            return ", ".join(f"{b:.4g}" for b in values) + " Hz"

        if sp["spec"] == "group":
            return (
                f"every mode/joint of a group at {sp['factor']:.3g} x the group's slowest mode "
                f"({hz(sp['group_bandwidth_hz'])})"
            )
        if sp["spec"] == "natural":
            return (
                f"every mode (MIMO: {hz(sp['mimo_bandwidth_hz'])}) and joint (SISO: {hz(sp['siso_bandwidth_hz'])}) "
                f"at {sp['factor']:.3g} x its own natural frequency"
            )
        return f"every mode and joint at {sp['bandwidth_hz']:.4g} Hz"

    def largest_rms_error(self, label: str) -> float:
        """The largest per-joint RMS position error [rad] of one controller's run.

        Parameters
        ----------
        label
            The controller: a key of :attr:`metrics` (``"SISO"``, ``"MIMO"``, ``"MIMO-certified"``, and with the
            feed-forward the same with ``"+ff"``).

        Returns
        -------
        float
            The largest ``rms_error_rad`` over its joints (:mod:`.metrics`) [rad], joints without one left out.

        Raises
        ------
        KeyError
            For a label the comparison did not run.
        ValueError
            When no joint has an RMS error.
        """
        return float(max(r["rms_error_rad"] for r in self.metrics[label] if r["rms_error_rad"] is not None))

    def rows(self) -> list[dict[str, Any]]:
        """Flat table: one row per controller and joint."""
        return [{"controller": c, **row} for c, rows in self.metrics.items() for row in rows]

    def motor_rows(self) -> list[dict[str, Any]]:
        """Flat table of the command metrics: one row per controller and motor."""
        return [{"controller": c, **row} for c, rows in self.motors.items() for row in rows]

    def table(self) -> str:
        """The joint metrics as an aligned text table with units."""
        return _table(self.rows(), "joint", METRICS)

    def motor_table(self) -> str:
        """The command metrics per controller and motor as an aligned text table with units."""
        return _table(self.motor_rows(), "motor", MOTOR_METRICS)

    def to_dict(self) -> dict[str, Any]:
        """JSON content: settings, verdicts, the joint and command metrics, the paper's claims."""
        return jsonable(
            {
                "model": self.robot.name,
                "settings": self.settings,
                "certificates": {
                    k: {"verdict": c.verdict, "certified": c.certified} for k, c in self.certificates.items()
                },
                "metrics": self.rows(),
                "motors": self.motor_rows(),
                "claims": [c.to_dict() for c in self.claims],
            }
        )

    def write_report(self, out_dir: str | Path) -> Path:
        """Write ``report.md``, the figures (PNG), ``metrics.csv``/``metrics.json`` and the gains; return the report.

        Parameters
        ----------
        out_dir
            The folder to write into (made if missing; files of the same name replaced, others left alone). The
            files are written to a temporary folder beside it first: they appear together, or not at all.

        Returns
        -------
        pathlib.Path
            ``out_dir / "report.md"``.

        Raises
        ------
        ValidationError
            For a path that cannot take a folder (naming ``out_dir``), or a metric or gain that is not finite.
        """
        from .._output import output_folder

        with output_folder(out_dir, "out_dir") as tmp:  # the report appears whole, or not at all
            self._write_report(tmp)
        return Path(out_dir) / "report.md"

    def _write_report(self, out: Path) -> None:
        from .._output import json_text
        from .plots import plot_commands, plot_errors, plot_torques

        f1 = plot_torques(self.results, out / "torques.png")
        f2 = plot_errors(self.results, out / "errors.png")
        f3 = plot_commands(self.results, out / "commands.png")
        (out / "metrics.json").write_text(json_text(self.to_dict(), "metrics"), encoding="utf-8")
        keys = ["controller", "joint", *METRICS]
        csv = [",".join(keys)] + [",".join("" if r[k] is None else str(r[k]) for k in keys) for r in self.rows()]
        (out / "metrics.csv").write_text("\n".join(csv) + "\n", encoding="utf-8")
        for label, g in self.gains.items():
            g.save(out / f"gains_{label.lower()}.json")
        sc, st = self.settings["scenario"], self.settings
        if self.robot.motors.friction is None:
            friction = "the model has no motor friction"
        elif st["friction"]:
            friction = f"motor friction on, compensation: {st['compensation']}"
        else:
            friction = "motor friction off (the model has it)"
        lines = [
            f"# SISO vs MIMO on {self.robot.name}",
            "",
            f"Specification: {self.describe_spec()}, damping "
            f"{self.damping_ratio:.3g}, lambda_J = {st['lambda_J']:.4g} s^2. "
            f"Scenario: {sc['name']} ({sc['duration']:.3g} s); {friction}; controller at {st['rate_hz']:.0f} Hz, seed "
            f"{st['seed']}.",
            "",
        ]
        if st.get("command_budget") is not None:
            lines.append(
                f"Both designs fitted to the command budget of {100 * st['command_budget']:.0f} % of the torque "
                "limits (predicted sensor noise per motor):"
            )
            for label, ls in st["budget_changes"].items():
                lines += [f"- {label}: {line}" for line in ls] or [f"- {label}: within the budget as specified"]
            lines.append("")
        lines += [f"**Note:** {note}." for note in st.get("notes", [])] + ([""] if st.get("notes") else [])
        lines += [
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
        lines += ["## Motor commands", "", "```", self.motor_table(), "```", ""]
        if st.get("feedforward"):
            lines += ["## Tracking with and without the feed-forward", ""]
            lines += [
                "| controller | largest RMS error, regulator [rad] | with feed-forward [rad] | ratio |",
                "|---|---|---|---|",
            ]
            for label in [k for k in self.results if not k.endswith(FF_SUFFIX)]:
                a_, b_ = self.largest_rms_error(label), self.largest_rms_error(label + FF_SUFFIX)
                lines.append(f"| {label} | {a_:.4g} | {b_:.4g} | {a_ / b_:.3g} |")
            lines.append("")
        lines += ["## The paper's claims (MIMO against SISO, Figs. 5-6)", ""]
        lines += [f"- {c.sentence()}" for c in self.claims] or ["- no coupled pair: nothing to check"]
        lines += [""]
        lines += ["## Figures", "", f"![torques]({f1.name})", "", f"![commands]({f3.name})", ""]
        lines += [f"![errors]({f2.name})", ""]
        lines += ["Metrics are defined in `flexjoint.reports.metrics`; data in metrics.csv / metrics.json.", ""]
        (out / "report.md").write_text("\n".join(lines), encoding="utf-8")


def _table(records: list[dict[str, Any]], key: str, names: dict[str, str]) -> str:
    """Rows of ``controller``, ``key`` and the metrics ``names`` (with units) as aligned text."""
    heads = ["controller", key] + [f"{k.rsplit('_', 1)[0]} [{u}]" for k, u in names.items()]
    rows = [[str(r["controller"]), str(r[key])] + [_fmt(r[k]) for k in names] for r in records]
    widths = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(heads)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(heads, widths, strict=True))]
    lines += ["  ".join(v.rjust(w) for v, w in zip(row, widths, strict=True)) for row in rows]
    return "\n".join(lines)


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    return f"{v:.4g}"


def same_controller(a: Gains, b: Gains, rtol: float = 1e-9) -> bool:
    """Whether two designs give the same control law: equal gains, ``lambda_J`` and controller model."""

    def close(x: Any, y: Any) -> bool:
        if x is None or y is None:
            return x is None and y is None
        scale = max(float(np.max(np.abs(x))), float(np.max(np.abs(y))), 1e-300)
        return bool(np.max(np.abs(np.asarray(x) - np.asarray(y))) <= rtol * scale)

    mats = ("K_P", "K_D", "K_T", "K_S", "K_c", "D_c", "J_c")
    return abs(a.lambda_J - b.lambda_J) <= rtol * a.lambda_J and all(close(getattr(a, m), getattr(b, m)) for m in mats)


#: Suffix of a controller's label when it tracks with the feed-forward.
FF_SUFFIX = "+ff"

#: Label of the certified MIMO design in a comparison.
CERTIFIED_LABEL = "MIMO-certified"

#: The comparison's specifications (module doc).
SPECS = ("group", "natural")

#: Default ``factor`` of each specification.
DEFAULT_FACTOR = {"group": 1.5, "natural": 1.0}

#: Default bandwidth of the group specification, relative to the group's slowest mode.
BANDWIDTH_FACTOR = DEFAULT_FACTOR["group"]


def default_bandwidth_hz(robot: FlexibleJointRobot, lambda_J: float | None = None) -> list[float]:
    """Per group, ``1.5`` times the lowest open-loop (motors held) natural frequency of its modes [Hz].

    The modes are those of the MIMO design (at its design configuration).
    """
    return specification(robot, "group", lambda_J)["group"]


def default_spec(robot: FlexibleJointRobot) -> str:
    """``"group"`` for a robot with one joint group, ``"natural"`` for several (module doc)."""
    return "group" if len(robot.groups) == 1 else "natural"


def specification(
    robot: FlexibleJointRobot,
    spec: str,
    lambda_J: float | None = None,
    *,
    factor: float | None = None,
    bandwidth_hz: float | None = None,
) -> dict[str, list[float]]:
    """The common specification as bandwidths [Hz]: ``{"mimo": per mode, "siso": per joint, "group": per group}``.

    ``"group"`` lists each group's bandwidth; ``"natural"`` lists each group's slowest
    target. ``bandwidth_hz`` overrides: one bandwidth for every mode and joint.
    ``lambda_J`` [s^2] default: the MIMO default rule.
    """
    if spec not in SPECS:
        raise ValidationError("spec", f"one of {list(SPECS)}", repr(spec))
    f = DEFAULT_FACTOR[spec] if factor is None else float(factor)
    if not (np.isfinite(f) and f > 0.0):
        raise ValidationError("factor", "a positive factor on the natural frequencies", repr(factor))
    modes = design_mimo(robot, lambda_J=lambda_J).modes
    groups = range(len(robot.groups))
    if bandwidth_hz is not None:
        bw = float(bandwidth_hz)
        return {"mimo": [bw] * len(modes), "siso": [bw] * robot.n, "group": [bw] * len(robot.groups)}
    if spec == "group":
        group = [f * min(m.locked_hz for m in modes if m.group == gi) for gi in groups]
        return {
            "mimo": [group[m.group] for m in modes],
            "siso": [group[robot.group_of(j)] for j in range(robot.n)],
            "group": group,
        }
    mimo = [f * m.locked_hz for m in modes]
    siso = [f * m.locked_hz for m in design_siso(robot, lambda_J=lambda_J).modes]
    slowest = [min(b for b, m in zip(mimo, modes, strict=True) if m.group == gi) for gi in groups]
    return {"mimo": mimo, "siso": siso, "group": slowest}


def compare(
    robot: FlexibleJointRobot,
    settings: SimulationSettings | None = None,
    *,
    scenario: str | Scenario | None = None,
    spec: str | None = None,
    factor: float | None = None,
    bandwidth_hz: float | None = None,
    damping_ratio: float = 1.0,
    lambda_J: float | None = None,
    duration: float | None = None,
    certified: bool = True,
    command_budget: float | None = DEFAULT_COMMAND_BUDGET,
    q_start: object | None = None,
    feedforward: bool = False,
    reference: Any = None,
    progress: ProgressCallback | None = None,
    **options: Any,
) -> Comparison:
    """Design, certify and simulate SISO and MIMO to one specification (module doc).

    Parameters
    ----------
    robot
        The plant.
    settings
        How every run is simulated (:class:`~flexjoint.simulation.settings.SimulationSettings`; default
        its defaults); its ``rate_hz`` is also the rate the designs are fitted and certified for.
    scenario
        ``"step"``, ``"trajectory"``, ``"disturbance"`` or ``"point_to_point"``; default
        ``"trajectory"`` for a one-group robot, ``"point_to_point"`` otherwise; or a
        :class:`~flexjoint.simulation.scenario.Scenario` as it is (``point_to_point(robot, amplitude=...,
        move_time=...)``; smooth with ``feedforward``; no ``duration`` or ``q_start`` then).
    spec
        ``"group"`` or ``"natural"`` (module doc); default :func:`default_spec`.
    factor
        The specification's factor on the natural frequencies (default 1.5 for
        ``"group"``, 1 for ``"natural"``).
    bandwidth_hz
        One bandwidth [Hz] for every mode and joint instead of ``spec``.
    damping_ratio
        The common damping ratio ``zeta`` [-] (``damping=``, its former name, still works, with a
        :class:`DeprecationWarning`).
    lambda_J
        Shaped inertia [s^2]; default the MIMO default rule, used for both.
    duration
        Scenario duration [s] (default the scenario's).
    certified
        Also run the fastest *certified* MIMO design
        (:func:`flexjoint.stability.certified.certified_design`), labelled ``MIMO-certified``:
        what a provably stable design achieves on the same scenario.
    command_budget
        Both SISO and MIMO start from the specification and are fitted to the same command
        budget (:class:`~flexjoint.design.budget_fitter.BudgetFitter`: where a motor's predicted
        noise exceeds this share of its torque limit, the damping, then the bandwidth, of the
        modes driving it are lowered; a mode the loop sampled at ``rate_hz`` cannot take is
        slowed; ``settings["budget_changes"]`` says which); ``None`` for the specification
        as it is (still slowed where the sampled loop would be unstable).
    q_start
        Start position [rad] of the scenario (default the robot's operating point: ``home``, else zeros).
    feedforward
        Also run every controller tracking with the feed-forward (labels ``"<label>+ff"``) on the same
        smooth reference: the built-in trajectory or point_to_point made smooth, or ``reference``.
    reference
        A :class:`~flexjoint.simulation.reference.Reference` to follow instead of ``scenario``.
    progress
        Called with a :class:`~flexjoint._progress.ProgressEvent` at the start of each step (unit
        ``"steps"``: one per design, then the simulations), its ``stage`` saying what is done
        (``"designing and certifying MIMO"``).
    **options
        Fields of the settings (``rate_hz=``, ``seed=``, ``friction=``, ``compensation=``, ...), replacing
        those of ``settings``.

    Examples
    --------
    >>> import flexjoint as fj
    >>> robot = fj.load_model("testbed-45")
    >>> comparison = fj.compare(robot, certified=False, duration=0.5)  # SISO and MIMO to one specification
    >>> sorted(comparison.results)
    ['MIMO', 'SISO']
    >>> for label in ("SISO", "MIMO"):  # the worst joint's RMS position error [mrad]
    ...     print(label, round(comparison.largest_rms_error(label) * 1e3, 1))
    SISO 12.4
    MIMO 10.2
    >>> [claim.holds for claim in comparison.claims]  # the paper's claims for MIMO over SISO
    [True, True, True]
    """
    if "damping" in options:
        warnings.warn("compare(damping=...) is now damping_ratio=", DeprecationWarning, stacklevel=2)
        damping_ratio = options.pop("damping")
    sim = with_options(settings, options, "compare")
    lam = _shaped_inertia(robot, lambda_J)
    spec_name = default_spec(robot) if spec is None else spec
    bw = specification(robot, spec_name, lam, factor=factor, bandwidth_hz=bandwidth_hz)
    sc = _scenario(robot, scenario, duration, q_start, feedforward, reference)
    record = _record(spec_name, factor, bandwidth_hz, bw, damping_ratio, lam, sim, sc)
    budget = command_budget if robot.motors.torque_limit is not None else None
    labels = ["SISO", "MIMO", *([CERTIFIED_LABEL] if certified else [])]
    steps = len(labels) + 1
    gains, certs, changes = _designs(robot, labels, bw, damping_ratio, lam, budget, sc, sim, progress)
    # every run in one batch, side by side on the cores
    runs: list[tuple[str, dict[str, Any]]] = [(label, {"gains": gains[label]}) for label in labels]
    if feedforward:
        for label in labels:
            gains[label + FF_SUFFIX], certs[label + FF_SUFFIX] = gains[label], certs[label]
        runs += [(label + FF_SUFFIX, {"gains": gains[label], "feedforward": True}) for label in labels]
    stage = (
        f"simulating {', '.join(label for label, _ in runs)}: {sc.name}, {sc.duration:.3g} s at {sim.rate_hz:.0f} Hz"
    )
    report(progress, len(labels), steps, "steps", stage)
    batch = simulate_batch(robot, gains["MIMO"], sc, [run for _, run in runs], sim)
    results = {label: res for (label, _), res in zip(runs, batch, strict=True)}
    record.update(feedforward=bool(feedforward), command_budget=budget, budget_changes=changes)
    record["notes"] = _notes(gains)
    cmp = Comparison(robot, record, gains, certs, results)
    cmp.metrics = {label: metrics(res) for label, res in results.items()}
    cmp.motors = {label: motor_metrics(res) for label, res in results.items()}
    cmp.claims = check_claims(robot, cmp.metrics["SISO"], cmp.metrics["MIMO"])
    return cmp


def _designs(
    robot: FlexibleJointRobot, labels: list[str], bw: dict[str, list[float]], damping_ratio: float, lam: float,
    budget: float | None, sc: Scenario, sim: SimulationSettings, progress: ProgressCallback | None,
) -> tuple[dict[str, Gains], dict[str, Certificate], dict[str, list[str]]]:  # fmt: skip
    """Each labelled design (the specification's SISO and MIMO, fitted to the budget, and the fastest certified
    one), its certificate and what the budget changed, reporting one step each."""
    gains: dict[str, Gains] = {}
    certs: dict[str, Certificate] = {}
    changes: dict[str, list[str]] = {}
    for i, label in enumerate(labels):
        report(progress, i, len(labels) + 1, "steps", f"designing and certifying {label}")
        if label == CERTIFIED_LABEL:
            gains[label], certs[label] = _fastest_certified(robot, sc, sim)
        else:
            method = label.lower()
            gains[label], changes[label] = _within_budget(robot, method, bw[method], damping_ratio, lam, budget,
                                                          sim.rate_hz)  # fmt: skip
            certs[label] = certify(robot, gains[label])
    return gains, certs, changes


def _record(
    spec: str, factor: float | None, bandwidth_hz: float | None, bw: dict[str, list[float]], damping_ratio: float,
    lam: float, sim: SimulationSettings, sc: Scenario,
) -> dict[str, Any]:  # fmt: skip
    """The start of a comparison's ``settings`` record: the specification, the design's parameters, the runs."""
    return {
        "spec": "bandwidth" if bandwidth_hz is not None else spec,
        "factor": None if bandwidth_hz is not None else (DEFAULT_FACTOR[spec] if factor is None else factor),
        "bandwidth_hz": min(bw["group"]), "group_bandwidth_hz": bw["group"],
        "mimo_bandwidth_hz": bw["mimo"], "siso_bandwidth_hz": bw["siso"], "damping_ratio": damping_ratio,
        "lambda_J": lam, "friction": sim.friction, "compensation": str(sim.compensation), "rate_hz": sim.rate_hz,
        "seed": sim.seed, "scenario": {"name": sc.name, "duration": sc.duration, "q_start": sc.q_start, **sc.events},
    }  # fmt: skip


def _shaped_inertia(robot: FlexibleJointRobot, lambda_J: float | None) -> float:
    """``lambda_J`` [s^2] of both designs: as given, or the MIMO default rule."""
    if lambda_J is not None:
        return float(lambda_J)
    return default_lambda_J([(robot.block(robot.J, gi), g.stiffness) for gi, g in enumerate(robot.groups)])


def _scenario(
    robot: FlexibleJointRobot, scenario: str | Scenario | None, duration: float | None, q_start: object | None,
    feedforward: bool, reference: Any,
) -> Scenario:  # fmt: skip
    """The comparison's scenario: ``reference`` followed, or ``scenario`` (a built-in one, made smooth with
    ``feedforward``, or a Scenario as it is: :func:`~flexjoint.simulation.scenario_arg.as_scenario`)."""
    start = None if q_start is None else robot.configuration(q_start, "q_start")
    if reference is not None:
        return Scenario.from_reference(robot, reference, duration=duration, q_start=q_start)
    return as_scenario(robot, scenario, smooth=feedforward, duration=duration, q_start=start)


def _within_budget(
    robot: FlexibleJointRobot, method: str, bws: list[float], damping_ratio: float, lam: float,
    budget: float | None, rate_hz: float,
) -> tuple[Gains, list[str]]:  # fmt: skip
    """The specification's design (``method``), fitted to the command budget like the other controller's;
    and the lines saying what the fit changed."""
    fn = design_mimo if method == "mimo" else design_siso
    start = fn(robot, bandwidth_hz=bws, damping_ratio=damping_ratio, lambda_J=lam)

    def design_at(speed_factors: Any, damping_ratios: Any) -> Gains:
        return fn(
            robot, bandwidth_hz=[v * b for v, b in zip(speed_factors, bws, strict=True)],
            damping_ratio=list(damping_ratios), lambda_J=lam,
        )  # fmt: skip

    groups = [robot.group_of(robot.joints.index(m.joints[0])) for m in start.modes]
    fitter = BudgetFitter(robot, design_at, bws, groups, FitConfig(budget, rate_hz=rate_hz, structural=False))
    fit = fitter.with_sources(fitter.fit([1.0] * len(bws), [damping_ratio] * len(bws)))
    changes = fit.changes(robot)
    if not fit.met and fit.noise is not None and fit.noise.stable and budget is not None:
        changes.append(f"NOT within the command budget of {100 * budget:.0f} %")
    return (start if fit.gains is None else fit.gains), changes


def _fastest_certified(robot: FlexibleJointRobot, sc: Scenario, sim: SimulationSettings) -> tuple[Gains, Certificate]:
    """The fastest certified MIMO design whose motors are not clipped on the scenario; its certificate is
    certify's (at rest at q = 0, the default alpha)."""
    check = saturation_check(robot, sc, settings=sim)  # the comparison's own scenario (a reference's too)
    best = certified_design(robot, rate_hz=sim.rate_hz, accept=check)
    return best.gains, best.certificate


def _notes(gains: dict[str, Gains]) -> list[str]:
    """What a reader of the comparison must know about its designs."""
    if not same_controller(gains["SISO"], gains["MIMO"]):
        return []
    return [
        "SISO and MIMO are the same controller on this robot: no joint group couples its joints (every group "
        "has one joint, or K, D, J and M are diagonal in it), so the modal design is the per-joint one and "
        "their curves coincide (drawn solid and dashed)"
    ]
