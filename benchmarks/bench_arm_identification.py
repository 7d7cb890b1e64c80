"""A2-A7 identified on the coupled emulated arm, each at its chosen pose: the parameter table.

For every joint (lockstep emulator, every non-ideality, the identification tool on the flange)
the chirp at its pose (:data:`lbrtrack.identification.arm.ARM_IDENTIFICATION_POSES`) through
FRI, the fit (:func:`lbrtrack.demo.arm_identification.identify_joint`), and one row per
parameter: joint, parameter, true, identified, error, goal (10 %), and the link friction's
Coulomb and viscous terms from the steady-state velocity sweep against the emulated link's and
against the chirp's time-domain refinement (what ``bl`` was taken from before). Baselines,
measured in the same run: A4 identified the old way at the tracking start pose
(frequency-domain fit, no tool), its ``Jl`` against ``M_44`` there; per joint, the refinement's
``bl`` error against the sweep's.

Usage: ``python benchmarks/bench_arm_identification.py [JOINTS]`` (1-based, comma separated,
default ``2,3,4,5,6,7``). Exits 1 when a parameter misses its goal or a chirp did not complete.
"""

from __future__ import annotations

import sys
import time

from lbrtrack.demo.arm import identify_at_pose
from lbrtrack.demo.arm_identification import identify_joint


def main(argv: list[str]) -> int:
    joints = [int(x) - 1 for x in (argv[0] if argv else "2,3,4,5,6,7").split(",")]
    t0 = time.perf_counter()
    base = identify_at_pose(3, "start")
    base_ratio = base.jl_identified / base.m_ii
    print(
        f"baseline: A4 at the start pose, Jl {base.jl_identified:.4g} / M_44 {base.m_ii:.4g}"
        f" = {base_ratio:.2f} ({time.perf_counter() - t0:.0f} s)"
    )
    head = f"{'joint':<6}{'param':<7}{'true':>11}{'identified':>12}{'error':>9}{'goal':>7}"
    print(head + "  from")
    missed = 0
    for j in joints:
        row = identify_joint(j)
        choice = row.choice or {}
        for r in row.rows:
            missed += not r.ok
            fit = choice.get("bl" if r.name == "bl" else "drive", "-")
            cells = f"A{j + 1:<5}{r.name:<7}{r.true:>11.4g}{r.identified:>12.4g}"
            print(f"{cells}{100 * r.error:>+8.1f}%{100 * r.goal:>6.0f}%  {fit}")
        missed += not row.completed
        friction = row.friction or {}
        refined = choice.get("refined_link")
        if "coulomb" in friction and refined:
            true = friction["true"]
            for name, key in (("Coulomb", "coulomb"), ("viscous", "viscous")):
                ref = refined["bl" if key == "viscous" else key]
                print(
                    f"A{j + 1} link {name}: true {true[key]:.4g}, steady velocities"
                    f" {friction[key]:.4g} ({100 * (friction[key] / true[key] - 1):+.1f} %),"
                    f" chirp refinement {ref:.4g} ({100 * (ref / true[key] - 1):+.1f} %)"
                )
            e_sweep = abs(friction["viscous"] / true["viscous"] - 1.0)
            e_ref = abs(refined["bl"] / true["viscous"] - 1.0)
            print(
                f"A{j + 1}: bl error {e_sweep / e_ref:.3f}x the refinement's"
                f" (speeds {friction['speeds']} rad/s)"
            )
        ratio = next(r.identified / r.true for r in row.rows if r.name == "Jl")
        vs_base = abs(ratio - 1.0) / abs(base_ratio - 1.0)
        print(
            f"A{j + 1}: pose decoupling {row.decoupling:.4f}, Jl / M_jj {ratio:.3f}"
            f" ({vs_base:.2f}x the baseline's error), {row.seconds:.0f} s"
        )
    print(f"{missed} parameter(s) outside the goal, {time.perf_counter() - t0:.0f} s in all")
    return 1 if missed else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
