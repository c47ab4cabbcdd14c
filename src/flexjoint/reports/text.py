"""Plain-text and JSON rendering of models and results (what the CLI prints)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._checks import FloatArray
from .._json import jsonable
from ..model.limits import torque_limit_origin
from ..model.robot import FlexibleJointRobot
from ..simulation.moves import VELOCITY_SHARE

if TYPE_CHECKING:
    from .compare import Comparison

__all__ = ["certificate_text", "comparison_lines", "design_text", "format_matrix", "model_summary", "model_text"]


def format_matrix(A: FloatArray, indent: str = "    ", fmt: str = "{:>11.5g}") -> str:
    """A matrix or vector as aligned rows of numbers."""
    A = np.atleast_2d(np.asarray(A, dtype=float))
    return "\n".join(indent + " ".join(fmt.format(v) for v in row) for row in A)


def model_summary(robot: FlexibleJointRobot, q: FloatArray | None = None) -> dict[str, Any]:
    """The model in link and motor coordinates, and its open-loop modes, as a dict.

    Units: stiffness [N m/rad], damping [N m s/rad], inertia [kg m^2], torque [N m],
    frequency [Hz], modal inertia [s^2].
    """
    qv = robot.operating_point if q is None else q
    tr = robot.transmission
    mo = robot.motors
    fr = mo.friction
    modes = []
    for gm in robot.modal_analysis(qv):
        modes.append(
            {
                "group": gm.group,
                "joints": list(gm.joints),
                "Q": gm.Q,
                "M_Q_s2": gm.M_Q,
                "locked_hz": gm.locked_hz,
                "free_hz": gm.free_hz,
            }
        )
    rb = robot.rigid_body
    held = rb.constant_dynamics()  # (M, a) of g_i = a_i sin(q_i), when the model has that form
    source, why = torque_limit_origin(robot)
    speed = np.asarray(rb.velocity_limits(), dtype=float)
    return jsonable(
        {
            "name": robot.name,
            "description": robot.description,
            "joints": list(robot.joints),
            "groups": [{"joints": list(g.joints), "coupling": g.coupling_kind, "T": g.coupling} for g in robot.groups],
            "configuration_rad": qv,
            "home_rad": robot.home,
            "rigid_body": rb.describe(),
            "link": {
                "K_Nm_per_rad": robot.K,
                "D_Nms_per_rad": robot.D,
                "J_kgm2": robot.J,
                "M_kgm2": robot.mass_matrix(qv),
                "gravity_Nm": rb.gravity(qv),
                "gravity_amplitude_Nm": None if held is None else held[1],
                # JSON has no infinity: null for a joint without a velocity limit
                "velocity_limit_rad_per_s": None if np.all(np.isinf(speed)) else [
                    float(v) if np.isfinite(v) else None for v in speed
                ],
            },
            "motor": {
                "T": robot.T,
                "J_m_kgm2": np.diag(robot.J_m),
                "K_m_Nm_per_rad": tr.T.T @ robot.K @ tr.T,
                "D_m_Nms_per_rad": tr.T.T @ robot.D @ tr.T,
                "torque_constant_Nm_per_A": mo.torque_constant,
                "torque_limit_Nm": mo.torque_limit,
                "torque_limit_source": source,  # "urdf effort", "model" or None (flexjoint.model.limits)
                "torque_limit_note": why,
                "friction": None
                if fr is None
                else {
                    "coulomb_Nm": fr.coulomb,
                    "viscous_Nms_per_rad": fr.viscous,
                    "load": fr.load,
                    "stick_velocity_rad_per_s": fr.stick_velocity,
                },
            },
            "modes": modes,
        }
    )


def model_text(robot: FlexibleJointRobot, q: FloatArray | None = None) -> str:
    """A readable page about a model: link and motor coordinates and the open-loop modes."""
    s = model_summary(robot, q)
    L, Mo = s["link"], s["motor"]
    out = [f"{robot.name}: {robot.description}" if robot.description else robot.name]
    out.append(f"joints (link order): {', '.join(robot.joints)}")
    for g in s["groups"]:
        out.append(f"group [{', '.join(g['joints'])}]: coupling {g['coupling']}")
    rbd = s["rigid_body"]
    if rbd.get("kind") == "urdf":
        out.append(f"rigid body: URDF {rbd['path']} ({rbd['total_mass_kg']:.4g} kg)")
        for name, v in (rbd.get("locked") or {}).items():
            out.append(f"  locked URDF joint {name} at {v:g} (not a joint of the model; its links ride along)")
    if L["velocity_limit_rad_per_s"] is not None:
        speeds = ", ".join("-" if v is None else f"{v:.4g}" for v in L["velocity_limit_rad_per_s"])
        share = f"{100 * VELOCITY_SHARE:.0f} %"
        out.append(f"velocity limits [rad/s]: {speeds} (the scenarios' default moves keep within {share} of them)")
    if robot.home is not None:
        out.append(f"home (operating point): {np.round(robot.home, 4).tolist()} rad")
    out.append(f"\nLink coordinates, at q = {np.round(s['configuration_rad'], 4).tolist()} rad")
    for key, label in (
        ("K_Nm_per_rad", "K  stiffness [N m/rad]"),
        ("D_Nms_per_rad", "D  damping [N m s/rad]"),
        ("J_kgm2", "J = T^-T J_m T^-1  motor inertia [kg m^2] (eq. 20)"),
        ("M_kgm2", "M(q)  link inertia [kg m^2]"),
    ):
        out.append(f"  {label}")
        out.append(format_matrix(np.array(L[key])))
    out.append("  g(q)  gravity torque [N m]")
    out.append(format_matrix(np.array(L["gravity_Nm"])))
    if L["gravity_amplitude_Nm"] is not None:
        out.append("  a  gravity amplitude, g_i = a_i sin(q_i) [N m]")
        out.append(format_matrix(np.array(L["gravity_amplitude_Nm"])))
    out.append("\nMotor coordinates")
    out.append("  T  coupling, theta = T theta_m (eq. 1)")
    out.append(format_matrix(np.array(Mo["T"])))
    out.append("  J_m  motor inertia [kg m^2]")
    out.append(format_matrix(np.array(Mo["J_m_kgm2"])))
    out.append("  T^T K T  stiffness seen by the motors [N m/rad]")
    out.append(format_matrix(np.array(Mo["K_m_Nm_per_rad"])))
    if Mo["torque_constant_Nm_per_A"] is not None:
        out.append("  torque constant [N m/A]")
        out.append(format_matrix(np.array(Mo["torque_constant_Nm_per_A"])))
    if Mo["torque_limit_Nm"] is not None:
        origin = " (the URDF's <limit effort>)" if Mo["torque_limit_source"] == "urdf effort" else ""
        out.append(f"  torque limit [N m]{origin}")
        out.append(format_matrix(np.array(Mo["torque_limit_Nm"])))
    elif rbd.get("kind") == "urdf":
        out.append(f"  no torque limit: the model file gives none and {Mo['torque_limit_note']}")
    fr = Mo["friction"]
    if fr is not None:
        out.append(
            "  friction (eq. 14): f_c [N m], f_v [N m s/rad], mu [-]; stick band "
            f"{fr['stick_velocity_rad_per_s']:.3g} rad/s"
        )
        out.append(format_matrix(np.array([fr["coulomb_Nm"], fr["viscous_Nms_per_rad"], fr["load"]])))
    out.append("\nOpen-loop modes (K_i = Q Q^T, M_i = Q M_Q Q^T; ascending M_Q)")
    out.append(f"  {'group':<14} {'mode':>4} {'M_Q [s^2]':>12} {'locked [Hz]':>12}")
    for m in s["modes"]:
        name = "[" + ", ".join(m["joints"]) + "]"
        for j, (mq, lk) in enumerate(zip(m["M_Q_s2"], m["locked_hz"], strict=True)):
            out.append(f"  {name:<14} {j + 1:>4} {mq:>12.4g} {lk:>12.4g}")
    out.append("  locked: natural frequency with the motors held")
    out.append("Resonances with the motors free (rotor inertia J included) [Hz]")
    for m in s["modes"]:
        name = "[" + ", ".join(m["joints"]) + "]"
        out.append(f"  {name:<14} " + ", ".join(f"{f:.4g}" for f in m["free_hz"]))
    return "\n".join(out)


def design_text(robot: FlexibleJointRobot, gains: Any) -> str:
    """A readable page about a design: per mode the modal data and poles, then the gains."""
    d = gains.design
    rule = f"{d.get('rule', '?')} rule"
    if d.get("certified") and d.get("chosen_by") == "default":
        rule = f"bandwidth rule fitted to the command budget, certified; structure: {d.get('structure', 'groups')}"
    elif d.get("certified"):
        rule = (f"certified search, speed factor {d['speed_factor']:.3g} x the fit's slowest mode; structure: "
                f"{d.get('structure', 'groups')}")  # fmt: skip
    out = [f"{gains.method.upper()} design for {robot.name} ({rule})"]
    if d.get("certified") and d.get("chosen_by") != "default":
        out.append(f"limited by {d['limited_by']}")
    out.append(f"lambda_J = {gains.lambda_J:.6g} s^2 (shaped motor inertia lambda_J K, eq. 22)")
    worst = {} if gains.configuration is not None or robot.rigid_body.constant_inertia else {
        robot.groups[wc.group].joints: wc.q for wc in robot.worst_case
    }  # fmt: skip
    for g in gains.groups:
        out.append(
            f"group [{', '.join(g.joints)}]: lambda_D = {g.lambda_D:.4g} s, "
            f"D deviates from lambda_D K by {100 * g.damping_deviation:.1f} % "
            f"({100 * g.modal_damping_coupling:.1f} % not modal)"
        )
        if tuple(g.joints) in worst:
            out.append(f"  M taken at the group's worst case q = {np.round(worst[tuple(g.joints)], 4).tolist()} rad")
    if gains.configuration is not None:
        out.append(f"M taken at q = {np.round(gains.configuration, 4).tolist()} rad")
    out.append("\nModes (by group, then ascending M_Q)")
    labels = ["[" + ",".join(m.joints) + "]" for m in gains.modes]
    width = max([12, *map(len, labels)])  # long joint names (a URDF's) keep the columns aligned
    out.append(
        f"  {'mode':>4} {'joints':<{width}} {'M_Q [s^2]':>10} {'open [Hz]':>9} {'poles [Hz]':>22} {'zeta':>11}"
        f" {'k_P':>9} {'k_D [s]':>9} {'k_T':>9} {'k_S [s]':>10}"
    )
    for i, (m, label) in enumerate(zip(gains.modes, labels, strict=True)):
        # the requested poles when there are any: np.roots smears an exact fourfold pole by rounding
        p = m.poles if m.requested is None else m.requested
        hz = np.sort(np.abs(p) / (2.0 * np.pi))
        z = np.sort(-p.real / np.abs(p))
        out.append(
            f"  {i + 1:>4} {label:<{width}} {m.M_Q:>10.4g} {m.locked_hz:>9.4g} "
            f"{hz[0]:>10.4g}..{hz[-1]:<10.4g} {z[0]:>5.2f}..{z[-1]:<4.2f} "
            f"{m.k_P:>9.4g} {m.k_D:>9.4g} {m.k_T:>9.4g} {m.k_S:>10.4g}"
        )
    for name, unit in (("K_P", "N m/rad"), ("K_D", "N m s/rad"), ("K_T", "N m/rad"), ("K_S", "N m s/rad")):
        out.append(f"\n{name} [{unit}] (link coordinates, eq. 29/33)")
        out.append(format_matrix(getattr(gains, name)))
    return "\n".join(out)


def certificate_text(robot: FlexibleJointRobot, cert: Any) -> str:
    """A readable page about a stability certificate."""
    lip = cert.alpha
    head = {
        "certified": "CERTIFIED: the paper's Lyapunov proof applies and every condition holds",
        "locally stable only": "NOT CERTIFIED, locally stable: the linearisation at q_d is stable",
        "unstable": "UNSTABLE: the linearisation at q_d has an eigenvalue with Re >= 0",
    }[cert.verdict]
    out = [f"{robot.name}: {head}"]
    where = "" if lip.q is None else f" at q = {np.round(lip.q, 4).tolist()} rad"
    out.append(f"alpha = {lip.alpha:.6g} N m/rad ({lip.method}{where})")
    if not cert.certified and cert.extended_certified:
        out.append("extended analysis (effective gains): the Lyapunov conditions hold on the effective loop")
    if cert.equilibrium is not None and np.any(cert.offset):
        off = ", ".join(f"{j} {1e3 * v:+.3g}" for j, v in zip(robot.joints, cert.offset, strict=True))
        state = "converges there" if cert.converges else "does not converge there provably"
        out.append(f"rest position: the plant {state}, q - q_d [mrad] {off} (tolerance "
                   f"{1e3 * cert.offset_tolerance:g} mrad)")  # fmt: skip
        if cert.extended_failure is not None:
            out.append(f"extended certificate: NO, {cert.extended_failure}")
    out.append(f"\n  {'eq.':<7} {'holds':<6} {'margin':>9}  condition [group]")
    for c in cert.conditions:
        out.append(
            f"  {c.equation:<7} {'yes' if c.holds else 'NO':<6} {c.margin:>9.4g}  {c.name} [{', '.join(c.group)}]"
        )
    out.append("\nmargins:")
    out.extend(f"  {m}" for m in sorted({c.meaning for c in cert.conditions}))
    lim = cert.limiting()
    out.append(f"smallest margin: eq. {lim.equation}, {lim.name} ({lim.margin:.4g})")
    out.append(f"\nLinearised closed loop at q_d = {np.round(cert.q_d, 4).tolist()} rad (gravity included)")
    out.append(f"  {'Re [1/s]':>12} {'Im [rad/s]':>12} {'f [Hz]':>9} {'zeta':>6}  mostly moves")
    moves = cert.mode_joints or [()] * len(cert.eigenvalues)
    for z, f, d, joints in zip(cert.eigenvalues, cert.natural_frequencies_hz(), cert.damping_ratios(), moves,
                               strict=True):  # fmt: skip
        out.append(f"  {z.real:>12.5g} {z.imag:>12.5g} {f:>9.4g} {d:>6.3f}  {', '.join(joints)}".rstrip())
    out.append(f"  decay rate min(-Re) = {cert.decay_rate:.4g} 1/s")
    for note in cert.notes:
        out.append(f"note: {note}")
    return "\n".join(out)


def impedance_certificate_text(robot: FlexibleJointRobot, imp: Any, cert: Any, span: Any | None) -> str:
    """A readable page about an impedance law's certificate
    (:class:`~flexjoint.stability.impedance_certificate.ImpedanceCertificate`) and its certifiable range
    (:class:`~flexjoint.stability.impedance_certificate.CertifiableRange`, ``None`` when not certified)."""
    kind = "Cartesian impedance at " + imp.frame if hasattr(imp, "frame") else "joint impedance"
    head = {
        "certified": f"CERTIFIED ({cert.region}): the {kind} is passive and its set point asymptotically stable",
        "locally stable only": f"NOT CERTIFIED, locally stable: the {kind}'s sampled loop is stable at the set point",
        "unstable": f"UNSTABLE: the {kind}'s loop sampled at {cert.rate_hz:g} Hz is unstable at the set point",
    }[cert.verdict]
    out = [f"{robot.name}: {head}", f"alpha = {cert.alpha.alpha:.6g} N m/rad ({cert.alpha.method})",
           f"\n  {'holds':<6} {'margin':>9}  condition"]  # fmt: skip
    out += [f"  {'yes' if c.holds else 'NO':<6} {c.margin:>9.4g}  {c.name}" for c in cert.conditions]
    out.append("\nmargins:")
    out.extend(f"  {m}" for m in sorted({c.meaning for c in cert.conditions}))
    f, zeta = cert.least_damped()
    out += [f"\nsampled loop at {cert.rate_hz:g} Hz: spectral radius {cert.spectral_radius:.6f}; least-damped mode "
            f"{f:.4g} Hz, damping ratio {zeta:.3f}",
            f"continuous loop: decay rate {cert.decay_rate:.4g} 1/s"]  # fmt: skip
    if span is not None:
        unit = "N/m, N m/rad" if hasattr(imp, "frame") else "N m/rad"
        top = ", ".join(f"{v:.4g}" for v in span.stiffness)
        out += [f"certifiable at this rate: stiffness {span.stiffness_scale[0]:.3g} to {span.stiffness_scale[1]:.3g} "
                f"times the design's (up to {top} {unit}; above it {span.stiffness_limit})",
                f"  damping ratio {span.damping_ratio[0]:.3g} to {span.damping_ratio[1]:.3g} (above it "
                f"{span.damping_limit})"]  # fmt: skip
    out.extend(f"note: {note}" for note in cert.notes)
    return "\n".join(out)


def comparison_lines(cmp: Comparison, report: str | Path | None = None) -> list[str]:
    """A comparison in words: the specification, each design's verdict, the joint and command metrics, the
    feed-forward's gain in tracking (when it ran), the paper's claims and where the ``report`` is."""
    from .compare import FF_SUFFIX

    used = cmp.settings
    zeta = cmp.damping_ratio
    out = [
        f"{cmp.robot.name}: SISO vs MIMO, {cmp.describe_spec()}, damping {zeta:.3g}; "
        f"scenario {used['scenario']['name']} ({used['scenario']['duration']:.3g} s)"
    ]
    out += [f"  {label}: {c.verdict}" for label, c in cmp.certificates.items()]
    out += [f"note: {note}" for note in used.get("notes", [])]
    out += [*cmp.table().split("\n"), "", *cmp.motor_table().split("\n")]
    if used.get("feedforward"):
        out += ["", "tracking, largest RMS position error [rad]: regulator -> with feed-forward"]
        for label in [k for k in cmp.results if not k.endswith(FF_SUFFIX)]:
            a, b = cmp.largest_rms_error(label), cmp.largest_rms_error(label + FF_SUFFIX)
            out.append(f"  {label}: {a:.4g} -> {b:.4g} ({a / b:.3g} times lower)")
    out += ["", "the paper's claims (MIMO against SISO):", *(f"  {claim.sentence()}" for claim in cmp.claims)]
    if report is not None:
        out += ["", f"report: {report}"]
    return out
