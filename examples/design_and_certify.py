"""
Design and certify the MIMO controller and the SISO baseline
============================================================

Design the MIMO controller and the SISO baseline for the coupled test-bed (``testbed-45``) with the
paper's rule, certify both, and compare the poles they place on the coupled plant with the ones each
design asked for; then the fastest certified design (``fj.certified_design``).

Run: ``python examples/design_and_certify.py``
"""

from __future__ import annotations

import numpy as np

import flexjoint as fj


def main() -> dict[str, object]:
    robot = fj.load_model("testbed-45")
    out: dict[str, object] = {}
    for name, design in (("MIMO", fj.design_mimo), ("SISO", fj.design_siso)):
        gains = design(robot)
        cert = fj.certify(robot, gains)
        requested = np.sort_complex(np.concatenate([m.requested for m in gains.modes]))
        placed = fj.closed_loop_eigenvalues(robot, gains, gravity=False)
        worst = max(np.min(np.abs(placed - p)) / abs(p) for p in requested)
        print(f"{name}: {cert.verdict}; worst relative pole error on the coupled plant {100 * worst:.1f} %")
        print(f"  smallest margin: eq. {cert.limiting().equation} ({cert.limiting().margin:.3g})")
        out[name] = {"verdict": cert.verdict, "pole_error": worst}
    best = fj.certified_design(robot)  # the gains and their certificate together
    cert = best.certificate
    print(f"certified design: decay rate {cert.decay_rate:.1f} 1/s, limited by {best.limited_by}")
    out["certified_decay_rate"] = cert.decay_rate
    return out


if __name__ == "__main__":
    main()
