"""A robustness study in words: the lines ``flexjoint robustness`` prints (:func:`summary_lines`)."""

from __future__ import annotations

from typing import Any

from .study import RobustnessResult

__all__ = ["summary_lines"]


def summary_lines(result: RobustnessResult, *, model: str | None = None, controller: str | None = None) -> list[str]:
    """The study's summary as text lines.

    How it ran (engine, workers x threads, samples per second), the share of the perturbed plants
    locally stable (with its standard error) and with the extended certificate, the decay rate's
    quantiles [1/s], the worst sample and its factors, each factor's Spearman rank correlation with
    the decay rate, and, with a scenario, each metric's quantiles in its unit.

    Parameters
    ----------
    result
        The study (:func:`~flexjoint.robustness.robustness`).
    model, controller
        The robot's name and the controller's method as they are printed; default the study's
        settings (``"model"``, ``"controller"``).
    """
    summary: dict[str, Any] = result.to_dict()
    settings = result.settings
    name = settings.get("model", "") if model is None else model
    method = str(settings.get("controller", "") if controller is None else controller)
    run = result.run
    out = [
        f"{name}, {method.upper()} gains, {summary['samples']} samples "
        f"({run['engine']}, {run['workers']} worker(s) x {run['threads']} thread(s), {run['samples_per_s']:.0f} "
        "samples/s)",
        f"  locally stable: {summary['fraction_locally_stable']:.1%} "
        f"(+- {summary['standard_error_locally_stable']:.1%});"
        f" extended certified: {summary['fraction_extended_certified']:.1%}",
        f"  converging to their own equilibrium: {summary['fraction_converging']:.1%}; its offset from q_d [mrad]: "
        f"max {1e3 * summary['offset_rad']['max']:.3g}, p95 {1e3 * summary['offset_rad']['p95']:.3g} (tolerance "
        f"{1e3 * summary['offset_tolerance_rad']:g}); not extended certified by the conditions: "
        f"{summary['extended_failed_by']['conditions']}, by the offset: {summary['extended_failed_by']['offset']}",
    ]
    if summary["extended_failed_by"]["conditions"]:
        alone = [f"{k.replace('_', ' ')} {v}" for k, v in summary["conditions_ruled_out_by"].items() if v]
        out.append("  the conditions ruled out, by one parameter alone (holding with it nominal): "
                   + (", ".join(alone) if alone else "none")
                   + f"; by several together: {summary['conditions_ruled_out_jointly']}")
    dr = summary["decay_rate"]
    out.append(f"  decay rate [1/s]: p01 {dr['p01']:.3g}, p05 {dr['p05']:.3g}, p50 {dr['p50']:.3g}")
    w = summary["worst"]
    out.append(f"  worst: sample {w['sample']}, decay rate {w['decay_rate']:.3g} 1/s, factors "
               + ", ".join(f"{k} {v:.3g}" for k, v in w["factors"].items()))  # fmt: skip
    out.append("  sensitivity (Spearman rank correlation with the decay rate, bootstrap 95 % interval):")
    out += _ranking(summary["sensitivity"], "spearman_decay_rate")
    if summary["sensitivity_left_out"]:
        out.append("    left out: " + "; ".join(f"{k} ({why})" for k, why in summary["sensitivity_left_out"].items()))
    for metric, q in summary.get("metrics", {}).items():
        if q["p50"] is None:
            out.append(f"  {metric} [{q['unit']}]: not defined by any sample's run")
            continue
        out.append(f"  {metric} [{q['unit']}]: p50 {q['p50']:.3g}, p95 {q['p95']:.3g}, p99 {q['p99']:.3g} (over "
                   f"{q['samples']} of {summary['samples']} samples: locally stable, the run finite)")  # fmt: skip
    if summary.get("sensitivity_rms_error_rad"):
        out.append("  sensitivity of the RMS error (Spearman, bootstrap 95 % interval):")
        out += _ranking(summary["sensitivity_rms_error_rad"], "spearman_rms_error_rad")
    if summary["redrawn"]:
        out.append(f"  {summary['redrawn']} normal draws were non-positive and redrawn")
    return out


def _ranking(rows: list[dict[str, Any]], key: str) -> list[str]:
    """A ranking's lines: factor, rank correlation, its interval."""
    return [f"    {r['factor']:<28} {r[key]:+.2f}  [{r['interval_95'][0]:+.2f}, {r['interval_95'][1]:+.2f}]"
            for r in rows]  # fmt: skip
