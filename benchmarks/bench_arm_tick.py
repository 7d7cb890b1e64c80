"""What the arm target's 4 ms tick costs each law of ``demo --arm --quick`` (lockstep).

Per law, one session of ``demo --arm --quick`` (6 s of the synthetic 3D hand, the emulator's
parameters, the loop the build has: native, or the Python path with LBRTRACK_PYTHON_PATH=1):

- slew-limited cycles per joint A1-A7: commanding cycles whose law output changed by the
  guard's 2 N m/ms (within 0.1 %) from the cycle before;
- peak ``|tau_d|`` per joint (N m) and the RMS of ``tau_d`` in the 15-32 Hz band (N m, the
  joint targets' tick and its folding lie there, the 22 Hz joint resonance too);
- the flange's RMS / max distance from the hand's offset point (mm, emulator ground truth),
  against the position mode measured in the same run (goal: the torque-mode laws below it).

Usage: ``python benchmarks/bench_arm_tick.py [SEED ...]`` (default seed 0).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

import lbrtrack.live.arm_session as arm_session
from lbrtrack.demo.arm import ArmDemoConfig, _session

LAWS = ("pd", "pd-stiffness", "fsf", "model-based", "position-mode")
SLEW = 2.0  # N m per 1 ms cycle, the FRI guard's
BAND = (15.0, 32.0)  # Hz


def _law(seed: int, law: str, out: Path) -> dict[str, object]:
    captured: dict[str, object] = {}
    run_session = arm_session.run_arm_session

    def keep(settings, arm=None, **kw):  # the session's log, which the demo's run drops
        result = run_session(settings, arm, **kw)
        captured["log"] = result.log
        return result

    arm_session.run_arm_session = keep
    try:
        run = _session(ArmDemoConfig(out_dir=out, seed=seed, hand_s=6.0, report=False), law, 0.0)
    finally:
        arm_session.run_arm_session = run_session
    log = captured["log"]
    active = log.column("active") > 0.5
    figures = run.figures()
    row: dict[str, object] = {
        "done": bool(run.summary.done),
        "rms_mm": 1e3 * figures["rms_flange_m"],
        "max_mm": 1e3 * figures["max_flange_m"],
    }
    if law == "position-mode":
        return row
    slew, peak, band = [], [], []
    for name in ["tau_d"] + [f"tau_d_A{i}" for i in range(2, 8)]:
        x = log.column(name)[active]
        slew.append(int(np.sum(np.abs(np.diff(x)) >= SLEW * 0.999)))
        peak.append(float(np.max(np.abs(x))))
        spectrum = np.fft.rfft(x - x.mean())
        f = np.fft.rfftfreq(len(x), 1e-3)
        m = (f >= BAND[0]) & (f <= BAND[1])
        band.append(float(np.sqrt(2.0 * np.sum(np.abs(spectrum[m]) ** 2)) / len(x)))
    row.update(slew=slew, peak=peak, band=band)
    return row


def main(argv: list[str]) -> int:
    seeds = [int(s) for s in argv] or [0]
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            rows = {law: _law(seed, law, Path(tmp)) for law in LAWS}
            base = rows["position-mode"]
            print(f"seed {seed}: figure | goal | measured | ratio to position mode")
            for law in LAWS[:-1]:
                r = rows[law]
                print(
                    f"  {law:13s} slew-limited A1-A7 {r['slew']}, peak "
                    f"{[round(v, 1) for v in r['peak']]} N m, 15-32 Hz "
                    f"{[round(v, 2) for v in r['band']]} N m"
                )
                print(
                    f"  {law:13s} flange RMS/max | < position mode | {r['rms_mm']:.2f} / "
                    f"{r['max_mm']:.2f} mm | {r['rms_mm'] / base['rms_mm']:.2f}x / "
                    f"{r['max_mm'] / base['max_mm']:.2f}x{'' if r['done'] else ' (stopped)'}"
                )
            print(f"  position mode flange RMS/max {base['rms_mm']:.2f} / {base['max_mm']:.2f} mm")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
