"""Sweep of sampled-loop FSF pole sets on the simulator (every non-ideality, +-20 % plant error).

Each candidate is four poles placed in z on the loop that runs (1 kHz, one sample of delay, the
50 Hz velocity and torque-rate filters; :func:`lbrtrack.control.zdesign.place_sampled`): a
dominant pair ``WD@ZD`` and a fast pair ``WF@ZF`` (Hz, damping). For each the script

1. computes the sampled loop's margins at the torque command (gain, phase, delay);
2. runs ``fsf`` and ``model-based`` with those gains on the Sec. V reference (accel-square
   1.2 rad/s^2, 0.5 s half-period, lockstep simulator with every non-ideality) on the nominal
   joint, and ``fsf`` with each of ``Jc, bc, Jl, bl, K`` of the *simulated* joint 0.8x and
   1.2x (the gains stay those of the nominal design);
3. runs the large-signal checks of the loop that runs on the robot, in the lockstep emulator
   (FRI, the guard's 176 N m and 2000 N m/s of :mod:`lbrtrack.fri.guard`, the native core, the
   rate-saturation-aware law and the saturation watchdog): **stop**, a move (minimum jerk,
   0.5 rad in 1.5 s) whose reference turns invalid at 0.8 s (0.57 rad/s) or 0.95 s
   (0.62 rad/s), so the controller latches its fault and holds (the watchdog set not to end
   commanding on the fault, so that the hold is what is checked; a saturation trip fails): the
   link must come to rest (below 5 mrad/s over the last 0.3 s); **re-entry**, the emulator
   restarts while A1 moves at 0.94 rad/s, its hold brakes the arm and leaves the spring ringing,
   and after re-entering commanding the link error must be below 5 mrad 1.2-1.5 s later (a
   watchdog trip fails);
4. runs ``fsf`` under ``experiment tracking``'s defaults (model-following, the gearing ripple
   identified from a simulated ramp and cancelled) and, for the agreement of prediction and
   measurement, ``fsf`` through FRI on the emulator (Sec. V reference, true link error) against
   :func:`lbrtrack.experiments.prediction.predicted_tracking` (link friction, the guard's
   2000 N m/s);
5. keeps it if it meets GM >= 6 dB, PM >= 35 deg, delay margin >= 2 samples, both large-signal
   checks, no perturbed run faults or diverges (worst max error below 5 mrad), the emulator's
   max error within 15 % of the prediction, the band velocity under the defaults at most
   today's (the previous default design, 5@0.65 120@0.6, under the previous defaults:
   model-following at 7.5 Hz, no ripple feedforward; measured in the same run) and the nominal
   15-32 Hz band velocity of each law at most its cap (that of the previous, filter-aware
   design of each law, measured in the same run);
6. ranks: the default design (``fsf`` and ``model-based``) by the worst max link error over the
   nominal and the ten perturbed runs; the aggressive variant (``fsf-aggressive``) by the same,
   under its own band cap (the filter-aware aggressive design's band velocity) and tracking no
   worse than the default design (5@0.65 120@0.6) under the defaults.

Prints a table (figure, goal, ratio against the baseline of the same run) and, with ``--json
FILE``, writes every row; exit 0 when both rules have a winner. Run: ``python
benchmarks/sweep_design.py [--wd 5,6 --zd 0.5 --wf 110,120 --zf 0.6,0.7]`` (the grid: each
list, Hz or damping; about 10 s per candidate that meets the margins).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time

import numpy as np

from lbrtrack.cli.feedforwardargs import RIPPLE_COMPENSATED_FOLLOWING_POLES_HZ
from lbrtrack.control.design import pole_pair_hz
from lbrtrack.control.fsf import fsf_design
from lbrtrack.control.runtime import ControllerSettings
from lbrtrack.control.runtime.factory import make_controller
from lbrtrack.control.runtime.feedforward import Feedforward
from lbrtrack.control.runtime.laws import FullStateFeedback, ModelBased
from lbrtrack.control.runtime.watchdog import WatchdogConfig
from lbrtrack.control.zdesign import place_sampled, sampled_loop_report
from lbrtrack.core.reference import Reference
from lbrtrack.errors import DesignError
from lbrtrack.experiments.prediction import predicted_tracking, sec5_reference
from lbrtrack.experiments.ripple_compensation import identify_simulated_ripple
from lbrtrack.experiments.runner import friction_from_simulation, run_controller
from lbrtrack.model.params import PAPER_A1
from lbrtrack.simulation import NonIdealities
from lbrtrack.simulation.config import JointSimConfig
from lbrtrack.trajectories import AccelSquareWave, MinimumJerk, Trajectory

GM_DB, PM_DEG, DM_SAMPLES = 6.0, 35.0, 2.0
#: The FRI guard's torque-rate limit (N m/s) and how far the emulator's measured max error may
#: be from the design's prediction (fraction).
GUARD_RATE, AGREEMENT = 2000.0, 0.15
PERTURBED = [(p, f) for p in ("Jc", "bc", "Jl", "bl", "K") for f in (0.8, 1.2)]


def _defaults_run(gains, cfg, traj, fr, ripple) -> tuple[float, float, int]:
    """``fsf`` with ``gains`` under the feedforward ``experiment tracking`` runs by default:
    model-following, and with ``ripple`` (a ripple model) the position-indexed ripple
    feedforward with the internal poles the CLI then uses; (max error rad, band rad/s, faults).
    Every FSF law commands the same torque under it (docs/controllers.md)."""
    p = cfg.observable_params()
    opts: dict[str, object] = {"feedforward": Feedforward.MODEL_FOLLOWING}
    if ripple is not None:
        opts.update(
            ripple=ripple,
            ripple_compensation="feedforward",
            following_poles_hz=RIPPLE_COMPENSATED_FOLLOWING_POLES_HZ,
        )
    ctrl = FullStateFeedback(params=p, gains=gains, friction=fr, measurement_delay=1, **opts)
    m = run_controller(ctrl, traj, cfg).metrics
    return m.max_error, m.velocity_oscillation, m.faults


def evaluate(gains, cfg, traj, fr, *, perturb: bool, ripple=None) -> dict[str, float]:
    p = cfg.observable_params()
    fsf = run_controller(FullStateFeedback(params=p, gains=gains), traj, cfg).metrics
    mb = run_controller(
        ModelBased(params=p, gains=gains, friction=fr, measurement_delay=1), traj, cfg
    ).metrics
    shipped = _defaults_run(gains, cfg, traj, fr, ripple)
    out = {
        "fsf_max": fsf.max_error,
        "fsf_band": fsf.velocity_oscillation,
        "mb_max": mb.max_error,
        "mb_band": mb.velocity_oscillation,
        "defaults_max": shipped[0],
        "defaults_band": shipped[1],
        "faults": fsf.faults + mb.faults + shipped[2],
    }
    worst = fsf.max_error
    if perturb:
        for name, factor in PERTURBED:
            pc = JointSimConfig(params=cfg.params.scaled(**{name: factor}), nonideal=cfg.nonideal)
            m = run_controller(FullStateFeedback(params=p, gains=gains), traj, pc).metrics
            worst = max(worst, m.max_error if not m.faults else math.inf)
    out["fsf_worst"] = worst
    return out


class _BreaksAt(Trajectory):
    """A minimum-jerk move (0.5 rad in 1.5 s) whose reference turns NaN at ``t_bad`` s."""

    def __init__(self, t_bad: float) -> None:
        self.inner = MinimumJerk(0.0, 0.5, 1.5, start=0.2)
        self.t_bad = t_bad
        self.duration = self.inner.duration

    def sample(self, t: float, ref: Reference) -> Reference:
        self.inner.sample(t, ref)
        if t >= self.t_bad:
            ref.pos = math.nan
        return ref

    def describe(self) -> dict[str, object]:
        return {"kind": "breaks", "t_bad": self.t_bad}


def stop_check(params, poles) -> float:
    """Largest A1 link speed (rad/s) over the last 0.3 s of the emulated run after a fault hold
    from 0.57 rad/s (reference invalid at 0.8 s) and from 0.62 rad/s (0.95 s): the whole loop
    that runs (lockstep emulator, FRI, the guard's 176 N m and 2000 N m/s, the native core)."""
    from lbrtrack.harness import EMULATED
    from lbrtrack.live import LinkSettings, run_tracking_session

    design = fsf_design(params, poles)
    worst = 0.0
    for t_bad in (0.8, 0.95):
        # the controller's own fault hold is what is checked: a latched fault does not end
        # commanding here (the default watchdog would stop replying and the robot brake);
        # a saturation trip while holding fails the check
        result = run_tracking_session(
            "fsf",
            _BreaksAt(t_bad),
            link=LinkSettings(gap_timeout_s=30.0, harness=EMULATED),
            handle_sigint=False,
            design=design,
            watchdog=WatchdogConfig(trip_on_fault=False),
        )
        if result.outcome.reason == "watchdog":
            return math.inf
        w = result.log.column("omega_l_true")[result.active]
        worst = max(worst, float(np.max(np.abs(w[-300:]))))
    return worst


def reentry_check(params, poles) -> float:
    """Largest A1 link error (rad) over 1.2-1.5 s after re-entering commanding when the emulator
    restarts at 1.8 s while A1 moves at 0.94 rad/s (a 0.3 rad, 0.5 Hz sinusoid; its hold brakes
    the arm and leaves the spring ringing at about 95 N m): the loop must recover."""
    from lbrtrack.emulator.faults import FaultConfig
    from lbrtrack.harness import EMULATED
    from lbrtrack.harness.emulated import default_emulator
    from lbrtrack.live import LinkSettings, run_tracking_session
    from lbrtrack.trajectories import Sinusoid

    emulator = default_emulator(
        faults=FaultConfig(restart_at_cycles=(1800,)), rearm=True, lockstep_timeout_s=0.2
    )
    result = run_tracking_session(
        "fsf",
        Sinusoid(0.3, 0.5, phase=math.pi / 2, start=0.2),
        link=LinkSettings(emulator=emulator, harness=EMULATED),
        duration=5.0,
        design=fsf_design(params, poles),
        handle_sigint=False,
    )
    rows = np.flatnonzero(result.active)
    gaps = np.flatnonzero(np.diff(rows) > 1)
    if gaps.size == 0:
        return math.inf
    reentry = rows[gaps[0] + 1]
    err = result.column("theta_l_des") - result.truth["theta_l_true"]
    window = err[reentry + 1200 : reentry + 1500]
    if window.size < 300 or result.outcome.reason == "watchdog":
        return math.inf  # the watchdog ended commanding: the loop did not recover
    return float(np.max(np.abs(window)))


def agreement_check(params, poles, fr) -> tuple[float, float]:
    """(measured, predicted) max link error (rad) of ``fsf`` (its own feedforward) on the Sec. V
    reference: measured on the loop that runs (lockstep emulator, FRI, the guard, the native
    core; the true link), predicted on the linear sampled joint with the link friction ``fr``
    behind the guard's 2000 N m/s (:func:`lbrtrack.experiments.prediction.predicted_tracking`)."""
    from lbrtrack.harness import EMULATED
    from lbrtrack.live import LinkSettings, run_tracking_session

    design = fsf_design(params, poles)
    result = run_tracking_session(
        "fsf",
        sec5_reference(),
        link=LinkSettings(harness=EMULATED),
        design=design,
        handle_sigint=False,
    )
    measured = float(result.summary.truth.tracking_error.max)
    law = make_controller("fsf", params, ControllerSettings(design=design))
    predicted = predicted_tracking(law, friction=fr, slew_rate=GUARD_RATE).max_error
    return measured, predicted


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",") if v.strip()]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write every row here")
    ap.add_argument("--quick", action="store_true", help="a 12-point grid")
    ap.add_argument("--wd", type=_floats, help="dominant pair's natural frequencies, Hz (a,b,..)")
    ap.add_argument("--zd", type=_floats, help="dominant pair's dampings")
    ap.add_argument("--wf", type=_floats, help="fast pair's natural frequencies, Hz")
    ap.add_argument("--zf", type=_floats, help="fast pair's dampings")
    args = ap.parse_args(argv)
    cfg = JointSimConfig(params=PAPER_A1, nonideal=NonIdealities.paper())
    traj = AccelSquareWave(1.2, 0.5, cycles=1, start=0.2)
    fr = friction_from_simulation(cfg)
    p = cfg.observable_params()
    ripple = identify_simulated_ripple(cfg, seed=0).model
    t0 = time.perf_counter()
    base = fsf_design(p, method="filter-aware").gains
    ref = evaluate(base, cfg, traj, fr, perturb=True, ripple=ripple)
    cap_fsf, cap_mb = ref["fsf_band"], ref["mb_band"]
    agg = fsf_design(p, method="filter-aware", aggressive=True).gains
    ref_agg = evaluate(agg, cfg, traj, fr, perturb=False, ripple=ripple)
    cap_agg = ref_agg["fsf_band"]
    # today's figure of the defaults: the previous default design (5@0.65 120@0.6) under
    # experiment tracking's previous defaults (model-following at 7.5 Hz, no ripple feedforward)
    prev = fsf_design(p, pole_pair_hz(5.0, 0.65) + pole_pair_hz(120.0, 0.6)).gains
    today_max, cap_today, _ = _defaults_run(prev, cfg, traj, fr, None)
    # the aggressive variant must track no worse than the default design under the defaults
    cap_defaults = _defaults_run(prev, cfg, traj, fr, ripple)[0]
    if args.quick:
        grid = list(itertools.product([6, 8], [0.6], [100, 120, 140], [0.5, 0.6]))
    else:
        grid = list(
            itertools.product(
                args.wd or [3, 4, 5, 6],
                args.zd or [0.5, 0.65, 0.8],
                args.wf or [110, 115, 120, 125],
                args.zf or [0.6, 0.7, 0.8],
            )
        )
    rows = []
    for wd, zd, wf, zf in grid:
        poles = pole_pair_hz(wd, zd) + pole_pair_hz(wf, zf)
        row: dict[str, object] = {"poles": f"{wd}@{zd} {wf}@{zf}"}
        try:
            gains, _ = place_sampled(p, poles)
        except DesignError as exc:
            row["refused"] = str(exc)
            rows.append(row)
            continue
        rep = sampled_loop_report(p, gains)
        row.update(gains.as_dict())
        row.update(gm_db=rep.gain_margin_db, pm_deg=rep.phase_margin_deg)
        row.update(dm=rep.delay_margin_samples, ms=rep.sensitivity_peak)
        margins = rep.meets(
            gain_margin_db=GM_DB, phase_margin_deg=PM_DEG, delay_margin_samples=DM_SAMPLES
        )
        row["margins_ok"] = margins
        if margins:
            row["stop_speed"] = stop_check(p, poles)
        if margins and row["stop_speed"] < 5e-3:
            row["reentry_error"] = reentry_check(p, poles)
        if margins and row["stop_speed"] < 5e-3 and row["reentry_error"] < 5e-3:
            row.update(evaluate(gains, cfg, traj, fr, perturb=True, ripple=ripple))
            robust = bool(
                not row["faults"] and math.isfinite(row["fsf_worst"]) and row["fsf_worst"] < 5e-3
            )
            today = row["defaults_band"] <= cap_today
            row["emu_max"], row["pred_max"] = agreement_check(p, poles, fr)
            agrees = abs(row["emu_max"] / row["pred_max"] - 1.0) <= AGREEMENT
            row["agrees"] = agrees
            row["ok"] = bool(
                robust
                and today
                and agrees
                and row["fsf_band"] <= cap_fsf
                and row["mb_band"] <= cap_mb
            )
            row["ok_aggressive"] = bool(
                robust
                and today
                and agrees
                and row["fsf_band"] <= cap_agg
                and row["defaults_max"] <= cap_defaults
            )
        rows.append(row)
        print(_line(row), flush=True)
    ok = sorted((r for r in rows if r.get("ok")), key=lambda r: r["fsf_worst"])
    ok_agg = sorted((r for r in rows if r.get("ok_aggressive")), key=lambda r: r["fsf_worst"])
    elapsed = time.perf_counter() - t0
    print(
        f"\nbaseline (filter-aware, paper poles): fsf max {1e3 * ref['fsf_max']:.3f} mrad"
        f" (worst +-20 % {1e3 * ref['fsf_worst']:.3f}), band {1e3 * cap_fsf:.3f} mrad/s;"
        f" model-based {1e3 * ref['mb_max']:.3f} mrad, band {1e3 * cap_mb:.3f} mrad/s"
    )
    print(
        f"{len(grid)} candidates, {sum(bool(r.get('margins_ok')) for r in rows)} meet the margins,"
        f" {sum(r.get('stop_speed', 1.0) < 5e-3 for r in rows)} also the stop check,"
        f" {sum(r.get('reentry_error', 1.0) < 5e-3 for r in rows)} also the re-entry check,"
        f" {len(ok)} every constraint; {elapsed:.1f} s"
    )
    print(
        f"today's defaults (5@0.65 120@0.6, model-following 7.5 Hz): fsf {1e3 * today_max:.3f}"
        f" mrad, band {1e3 * cap_today:.3f} mrad/s (the cap of every candidate's band under"
        f" the shipped defaults: ripple feedforward, model-following"
        f" {RIPPLE_COMPENSATED_FOLLOWING_POLES_HZ[0]:g} Hz)"
    )
    print(f"{'figure':38s} {'goal':>14s} {'measured':>10s} {'ratio':>7s}")
    if ok:
        w = ok[0]
        print(f"winner {w['poles']}")
        for label, goal, key, base_key in (
            ("fsf max error, worst +-20 % [mrad]", "min", "fsf_worst", "fsf_worst"),
            ("fsf max error, nominal [mrad]", "min", "fsf_max", "fsf_max"),
            ("model-based max error [mrad]", "min", "mb_max", "mb_max"),
            ("fsf band velocity [mrad/s]", f"<= {1e3 * cap_fsf:.3f}", "fsf_band", "fsf_band"),
            ("model-based band velocity [mrad/s]", f"<= {1e3 * cap_mb:.3f}", "mb_band", "mb_band"),
        ):
            print(f"{label:38s} {goal:>14s} {1e3 * w[key]:10.3f} {w[key] / ref[base_key]:7.3f}")
        print(f"{'gain margin [dB]':38s} {'>= 6':>14s} {w['gm_db']:10.2f}")
        print(f"{'phase margin [deg]':38s} {'>= 35':>14s} {w['pm_deg']:10.1f}")
        print(f"{'delay margin [samples]':38s} {'>= 2':>14s} {w['dm']:10.2f}")
        _print_agreement(w)
    if ok_agg:
        a = ok_agg[0]
        print(
            f"aggressive winner {a['poles']} (band cap {1e3 * cap_agg:.3f} mrad/s; under the"
            f" defaults at most the default design's {1e3 * cap_defaults:.3f} mrad)"
        )
        for label, key in (
            ("fsf-aggressive worst +-20 % [mrad]", "fsf_worst"),
            ("  nominal max error [mrad]", "fsf_max"),
            ("  band velocity [mrad/s]", "fsf_band"),
            ("  under the defaults [mrad]", "defaults_max"),
            ("  band under the defaults [mrad/s]", "defaults_band"),
        ):
            print(
                f"{label:38s} {'min':>14s} {1e3 * a[key]:10.3f}"
                f" {a[key] / ref_agg[key if key in _SAME_KEY else 'fsf_max']:7.3f}"
            )
        _print_agreement(a)
        print(
            f"{'  margins GM dB / PM deg / DM samples':38s} {'6/35/2':>14s}"
            f" {a['gm_db']:.2f}/{a['pm_deg']:.1f}/{a['dm']:.2f}"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(
                {
                    "baseline": ref,
                    "baseline_aggressive": ref_agg,
                    "today": {"defaults_max": today_max, "defaults_band": cap_today},
                    "rows": rows,
                },
                fh,
                indent=1,
            )
    return 0 if ok and ok_agg else 1


_SAME_KEY = ("fsf_band", "defaults_max", "defaults_band")


def _print_agreement(r: dict) -> None:
    """The emulator's measured max error against the prediction (ratio: measured / predicted)."""
    print(f"{'  emulator (FRI) max error [mrad]':38s} {'':>14s} {1e3 * r['emu_max']:10.3f}")
    print(
        f"{'  predicted max error [mrad]':38s} {'0.85-1.15':>14s} {1e3 * r['pred_max']:10.3f}"
        f" {r['emu_max'] / r['pred_max']:7.3f}"
    )


def _line(r: dict) -> str:
    if "refused" in r:
        return f"{r['poles']:18s} refused"
    text = (
        f"{r['poles']:18s} Cp {r['Cp']:8.1f} Cd {r['Cd']:6.1f} Ct {r['Ct']:6.3f}"
        f" gm {r['gm_db']:5.2f} pm {r['pm_deg']:5.1f} dm {r['dm']:4.2f}"
    )
    if "stop_speed" in r:
        text += f" stop {r['stop_speed']:.4f}"
    if "reentry_error" in r:
        text += f" re-entry {r['reentry_error']:.4f}"
    if "fsf_max" in r:
        text += (
            f" | fsf {1e3 * r['fsf_max']:.3f} worst {1e3 * r['fsf_worst']:.3f}"
            f" band {1e3 * r['fsf_band']:.3f} mb {1e3 * r['mb_max']:.3f}"
            f" band {1e3 * r['mb_band']:.3f} | defaults {1e3 * r['defaults_max']:.3f}"
            f" band {1e3 * r['defaults_band']:.3f} | emu {1e3 * r['emu_max']:.3f}"
            f" pred {1e3 * r['pred_max']:.3f} {'OK' if r['ok'] else '--'}"
            f"{' AGG' if r['ok_aggressive'] else ''}"
        )
    return text


if __name__ == "__main__":
    sys.exit(main())
