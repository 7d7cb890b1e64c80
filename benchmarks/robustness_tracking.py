"""Robustness of the ranking: the tracking experiment with each plant parameter 20 % off.

The controllers are designed on the nominal joint (the default designs: ``lbrtrack.control.fsf``)
and run, gains fixed, on the simulator (every non-ideality, the Sec. V accel-square reference)
whose joint has one of ``Jc, bc, Jl, bl, K`` scaled by 0.8 or 1.2; the built-in position mode runs
on the same perturbed joint. Prints one row per case: each law's max link error (mrad), the
order of the laws, whether it is the nominal order, and each FSF law's error as a fraction of the
position mode's (the nominal goals: fsf <= 0.33, fsf-aggressive <= 0.25, model-based <= 0.2,
reported per case). Exit 0 when every case keeps the nominal ranking: the same order of the six
laws (ties kept) and the groups (the FSF laws better than the pd laws and the position mode;
``--defaults --shared``: position mode > pd laws > FSF laws).

``--defaults`` runs every law as ``lbrtrack experiment tracking`` does by default: the gearing
ripple cancelled (identified once from a simulated ramp on the nominal joint, position-indexed
feedforward) and the per-law defaults (:mod:`lbrtrack.experiments.lawdefaults`: pd and
pd-stiffness their own feedforward, fsf model-following at
:data:`lbrtrack.cli.feedforwardargs.RIPPLE_COMPENSATED_FOLLOWING_POLES_HZ`, fsf-aggressive and
model-based the model inverse, model-based on its robust design); ``--shared`` (with
``--defaults``) the previous defaults instead: model-following for every law. Without either
each law runs its own feedforward (the paper's laws ``inertial``, model-based ``model``).
``--joint N`` runs it on the simulated arm's joint N (sim-A2..A7, non-idealities scaled to the
drive). Run: ``python benchmarks/robustness_tracking.py [--defaults [--shared]] [--joint N]
[--json FILE]``
(about 10 s).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from lbrtrack.control.runtime import ControllerSettings
from lbrtrack.control.runtime.factory import make_controller
from lbrtrack.experiments import EXPERIMENT_CONTROLLERS
from lbrtrack.experiments.prediction import sec5_reference
from lbrtrack.experiments.runner import friction_from_simulation, run_controller
from lbrtrack.model.params import PAPER_A1
from lbrtrack.simulation import NonIdealities
from lbrtrack.simulation.config import JointSimConfig

GOALS = {"fsf": 0.33, "fsf-aggressive": 0.25, "model-based": 0.2}
CASES = [(None, 1.0)] + [(p, f) for p in ("Jc", "bc", "Jl", "bl", "K") for f in (0.8, 1.2)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the table here")
    ap.add_argument(
        "--defaults", action="store_true", help="every law with experiment tracking's defaults"
    )
    ap.add_argument(
        "--shared",
        action="store_true",
        help="with --defaults: model-following for every law (the previous defaults)",
    )
    ap.add_argument(
        "--joint",
        type=int,
        choices=range(1, 8),
        default=1,
        help="the simulated arm's joint (1: the paper's A1; 2-7: sim-A2..A7 with their"
        " drive-scaled non-idealities, as experiment tracking --joint)",
    )
    args = ap.parse_args(argv)
    if args.joint == 1:
        nominal = JointSimConfig(params=PAPER_A1, nonideal=NonIdealities.paper())
    else:
        from lbrtrack.simulation.arm import default_arm_configs

        nominal = default_arm_configs()[args.joint - 1]
    joint = nominal.params
    p = nominal.observable_params()
    fr = friction_from_simulation(nominal)
    options: dict[str, object] = {}
    if args.defaults:
        from lbrtrack.cli.feedforwardargs import RIPPLE_COMPENSATED_FOLLOWING_POLES_HZ
        from lbrtrack.experiments.ripple_compensation import identify_simulated_ripple

        options = {
            "feedforward": "model-following",
            "ripple": identify_simulated_ripple(nominal, seed=0).model,
            "ripple_compensation": "feedforward",
            "following_poles_hz": RIPPLE_COMPENSATED_FOLLOWING_POLES_HZ,
        }
    per_law: dict[str, dict[str, object]] = {}
    if args.defaults and not args.shared:
        from lbrtrack.experiments.lawdefaults import tracking_law_options

        per_law = tracking_law_options(p, following_poles_hz=RIPPLE_COMPENSATED_FOLLOWING_POLES_HZ)
    base = ControllerSettings(friction=fr, measurement_delay=1, **options)
    laws = {
        n: n if n == "position-mode" else make_controller(n, p, base.updated(per_law.get(n)))
        for n in EXPERIMENT_CONTROLLERS
    }
    traj = sec5_reference()
    t0 = time.perf_counter()
    rows = []
    for name, factor in CASES:
        params = joint if name is None else joint.scaled(**{name: factor})
        cfg = JointSimConfig(params=params, nonideal=nominal.nonideal)
        err = {}
        band = {}
        for law, ctrl in laws.items():
            m = run_controller(ctrl, traj, cfg).metrics
            err[law] = m.max_error if not m.faults else float("inf")
            band[law] = m.velocity_oscillation
        order = sorted(err, key=err.get)
        pm = err["position-mode"]
        ratios = {k: err[k] / pm for k in GOALS}
        pd_laws = (err["pd"], err["pd-stiffness"])
        if args.defaults and args.shared:
            groups = max(err[k] for k in GOALS) < min(pd_laws) and max(pd_laws) < pm
        else:
            # the FSF laws beat the pd laws and the position mode (pd against the position
            # mode is joint-dependent: above it on A1, A2, below it on the lighter joints)
            groups = max(err[k] for k in GOALS) < min(pm, *pd_laws)
        rows.append(
            {
                "case": "nominal" if name is None else f"{name} x{factor:g}",
                "max_error": err,
                "band_velocity": band,
                "order": order,
                "ratios": ratios,
                "goals_met": all(ratios[k] <= g for k, g in GOALS.items()),
                "groups_hold": groups,
            }
        )
    order0 = rows[0]["order"]
    short = {"pd": "pd", "pd-stiffness": "pds", "fsf": "fsf", "fsf-aggressive": "agg",
             "model-based": "mb", "position-mode": "pos"}  # fmt: skip
    head = "".join(f"{short[k]:>8s}" for k in EXPERIMENT_CONTROLLERS)
    print(f"{'case':10s}{head}   fsf/pos  agg/pos   mb/pos  same order  goals  groups")
    ok = True
    for r in rows:
        same = r["order"] == order0
        r["same_order"] = same
        ok = ok and same and r["groups_hold"]
        vals = "".join(f"{1e3 * r['max_error'][k]:8.3f}" for k in EXPERIMENT_CONTROLLERS)
        rat = "".join(f"{r['ratios'][k]:9.3f}" for k in GOALS)
        print(
            f"{r['case']:10s}{vals}{rat}  {'yes' if same else 'no':>10s}"
            f"  {'yes' if r['goals_met'] else 'NO':>5s}  {'yes' if r['groups_hold'] else 'NO':>6s}"
        )
    print("nominal order (best first): " + " < ".join(short[k] for k in order0))
    print(
        f"figure: worst fsf/pos {max(r['ratios']['fsf'] for r in rows):.3f} (goal 0.33), worst"
        f" agg/pos {max(r['ratios']['fsf-aggressive'] for r in rows):.3f} (0.25), worst mb/pos"
        f" {max(r['ratios']['model-based'] for r in rows):.3f} (0.2);"
        f" {time.perf_counter() - t0:.1f} s"
    )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
