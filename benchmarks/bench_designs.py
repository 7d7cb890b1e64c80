"""Every named FSF design (``lbrtrack.control.design.DesignMethod``) with its row of figures.

For each design: its gains on A1, the sampled loop's margins at the torque command (1 kHz, one
sample of delay, the 50 Hz filters), the predicted max error (the ``fsf`` law on the linear
sampled joint with the identified link friction, Sec. V reference) and what ``lbrtrack
experiment tracking`` measures with its defaults (simulator, every non-ideality): max link error
of ``fsf``, ``fsf-aggressive`` and ``model-based``, the ``fsf`` band velocity, and the ratio to
the position mode measured in the same run (goals: fsf <= 0.33, fsf-aggressive <= 0.25,
model-based <= 0.2). Run: ``python benchmarks/bench_designs.py`` (about 10 s).
"""

from __future__ import annotations

import sys
import time

from lbrtrack.control.design import DesignMethod
from lbrtrack.control.fsf import fsf_design
from lbrtrack.control.runtime import ControllerSettings
from lbrtrack.control.runtime.factory import make_controller
from lbrtrack.control.zdesign import sampled_loop_report
from lbrtrack.experiments.prediction import predicted_tracking, sec5_reference
from lbrtrack.experiments.runner import friction_from_simulation, run_controller
from lbrtrack.model.params import PAPER_A1
from lbrtrack.simulation import NonIdealities
from lbrtrack.simulation.config import JointSimConfig


def main() -> int:
    cfg = JointSimConfig(params=PAPER_A1, nonideal=NonIdealities.paper())
    p = cfg.observable_params()
    fr = friction_from_simulation(cfg)
    traj = sec5_reference()
    t0 = time.perf_counter()
    pm = run_controller("position-mode", traj, cfg).metrics.max_error
    print(f"position mode: {1e3 * pm:.3f} mrad (baseline of the ratios)")
    head = (
        f"{'design':17s} {'Cp':>8s} {'Cd':>7s} {'Ct':>7s} {'Cu':>8s} {'GM dB':>6s}"
        f" {'PM':>5s} {'DM':>5s} {'pred':>6s} {'fsf':>6s} {'agg':>6s} {'mb':>6s}"
        f" {'band':>6s} {'fsf/pm':>6s} {'agg/pm':>6s} {'mb/pm':>6s} {'meas/pred':>9s}"
    )
    print(head)
    print(
        f"{'goal':17s} {'':>8s} {'':>7s} {'':>7s} {'':>8s} {'>=6':>6s} {'>=35':>5s} {'>=2':>5s}"
        f" {'':>6s} {'':>6s} {'':>6s} {'':>6s} {'':>6s} {'<=.33':>6s} {'<=.25':>6s}"
        f" {'<=.2':>6s} {'0.85-1.15':>9s}"
    )
    for method in DesignMethod:
        opts = {"design_method": method.value, "friction": fr, "measurement_delay": 1}
        fsf = make_controller("fsf", p, ControllerSettings(**opts))
        err = {
            n: run_controller(make_controller(n, p, ControllerSettings(**opts)), traj, cfg).metrics
            for n in ("fsf", "fsf-aggressive", "model-based")
        }
        g = fsf_design(p, method=method).gains
        r = sampled_loop_report(p, g)
        pred = predicted_tracking(fsf, traj, friction=fr).max_error
        e = {k: v.max_error for k, v in err.items()}
        print(
            f"{method.value:17s} {g.Cp:8.1f} {g.Cd:7.2f} {g.Ct:7.3f} {g.Cu:8.5f}"
            f" {r.gain_margin_db:6.2f} {r.phase_margin_deg:5.1f} {r.delay_margin_samples:5.2f}"
            f" {1e3 * pred:6.3f} {1e3 * e['fsf']:6.3f} {1e3 * e['fsf-aggressive']:6.3f}"
            f" {1e3 * e['model-based']:6.3f} {1e3 * err['fsf'].velocity_oscillation:6.3f}"
            f" {e['fsf'] / pm:6.3f} {e['fsf-aggressive'] / pm:6.3f} {e['model-based'] / pm:6.3f}"
            f" {e['fsf'] / pred:9.3f}"
        )
    print(
        "units: gains SI; margins dB, deg, samples; errors mrad; band mrad/s;"
        f" {time.perf_counter() - t0:.1f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
