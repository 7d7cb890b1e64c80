"""Recovery maps: each torque-mode law pushed holding still, literal and rate-saturation-aware.

Draws the maps of ``docs/controllers.md`` ("Saturation and recovery") with
:func:`lbrtrack.experiments.recovery.recovery_map` on the designs the laws run by default
(``lbrtrack.control.fsf``: the sampled default for ``fsf`` and ``model-based``, its aggressive
design for ``fsf-aggressive``): A1 on the simulator with every non-ideality, holding at 0 rad,
one push on the link (60-400 N m for 50-1000 ms), the controller's slew set to the drive's
2 N m/ms, torque limit 320 N m. A cell is the time after the push's end until the link is
back within 5 mrad *and* the command below 60 N m for good, ``cycle`` (a sustained full-torque
cycle at the end of the 2 s after the push) or ``--`` (not recovered within them). Holding
still ``pd-stiffness`` is ``pd`` and ``model-based`` is ``fsf`` (the same gains, no
feedforward at rest), so three laws are drawn.

Prints each map as Markdown and a table: figure, goal, the rate-saturation-aware law against
the literal one (the baseline of the same run). Exit 0 when every law recovers from every
push up to 300 N m (what the 320 N m limit can reject) within the 2 s after it.
Run: ``python benchmarks/recovery_maps.py [--native]`` (about a minute).
"""

from __future__ import annotations

import argparse
import sys
import time

from lbrtrack.experiments.recovery import recovery_map, recovery_table

LAWS = ("pd", "fsf", "fsf-aggressive")
TORQUES = (60.0, 100.0, 150.0, 200.0, 300.0, 400.0)
DURATIONS = (0.05, 0.1, 0.15, 0.2, 0.5, 1.0)
REJECTABLE_N_M = 300.0


def _figures(grid) -> tuple[int, int, float]:
    """(pushes recovered, of those up to 300 N m how many, the slowest of those, s)."""
    cells = [p for row in grid for p in row]
    small = [p for p in cells if p.torque <= REJECTABLE_N_M]
    times = [p.recovered_s for p in small if p.recovered_s is not None]
    slowest = max(times) if len(times) == len(small) else float("inf")
    return sum(p.recovered_s is not None for p in cells), len(times), slowest


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--native", action="store_true", help="the native core's step")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    maps = {}
    for recovery in (False, True):
        maps[recovery] = recovery_map(
            LAWS, TORQUES, DURATIONS, recovery=recovery, native=args.native
        )
    for law in LAWS:
        for recovery in (False, True):
            kind = "rate-saturation-aware" if recovery else "literal"
            print(f"\n`{law}`, {kind}:\n")
            print(recovery_table(maps[recovery][law]))
    n = len(TORQUES) * len(DURATIONS)
    n_small = sum(t <= REJECTABLE_N_M for t in TORQUES) * len(DURATIONS)
    print(f"\n{'figure':46s} {'goal':>10s} {'aware':>8s} {'literal':>8s} {'ratio':>6s}")
    ok = True
    for law in LAWS:
        lit = _figures(maps[False][law])
        got = _figures(maps[True][law])
        ok = ok and got[1] == n_small
        print(
            f"{law + ': pushes recovered':46s} {f'of {n}':>10s} {got[0]:8d} {lit[0]:8d}"
            f" {got[0] / max(lit[0], 1):6.2f}"
        )
        print(
            f"{law + ': pushes <= 300 N m recovered':46s} {f'{n_small}':>10s} {got[1]:8d}"
            f" {lit[1]:8d} {got[1] / max(lit[1], 1):6.2f}"
        )
        slow_lit = "never" if lit[2] == float("inf") else f"{lit[2]:.2f}"
        print(
            f"{law + ': slowest of those [s]':46s} {'< 2':>10s} {got[2]:8.2f} {slow_lit:>8s}"
            f" {'-':>6s}"
        )
    print(f"{time.perf_counter() - t0:.1f} s")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
