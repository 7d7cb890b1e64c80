"""The demo's tip-error budget: latency left, prediction error, loop error, total.

The quick demo's hand runs (lockstep emulator through FRI, the emulated joint's Table I
parameters instead of the identification, the default FSF design) on several synthetic-hand
seeds, each twice in the same run:

- ``baseline``: the demo before its conditioning was tuned (only the latency the stream's
  timestamps show is predicted away, Kalman bandwidth 2 Hz, the conditioner's default 5e-4 rad
  sample noise, no tremor resonator, the hold after the tracker's last frame scored);
- ``demo``: the demo's defaults (:class:`lbrtrack.demo.runs.DemoConfig`: the tracker's known
  network transit given to the conditioner, the tremor resonator, Kalman bandwidth 4 Hz on
  the tracker's own noise seen from the nearest hand, 1.7e-4 rad, the tip error scored while
  the tracker sees the hand);
- ``3 Hz, 5e-4``: the demo's conditioning with the conditioner's default sample noise at
  3 Hz (the demo's settings before it took the tracker's own noise), for comparison.

Terms, tip radius 0.8 m, against the *true* hand (the external measurement the paper judges
by), never against the delayed or predicted one:

- ``lag``: the best time shift of the conditioned target behind the hand (ms; negative leads);
- ``prediction``: conditioned target vs the hand (mm);
- ``tremor``: the hand vs its voluntary motion (same seed, tremor off): what a target that
  ignored tremor would leave (mm), for scale;
- ``loop``: the true link vs the conditioned target (mm);
- ``tip``: the true link vs the hand (mm), the demo's figure; goal: max <= 5 mm, RMS <= 2 mm
  (fsf's: 7 / 2.5 mm).

A baseline run the watchdog stops before the scored window (seed 2 with fsf-aggressive: the
old conditioning's start swing saturates it) is left out of the baseline column.

Run: ``python benchmarks/bench_demo_error.py [--seeds 0 1 2 3] [--controller fsf-aggressive]``
(about 15 s per seed and configuration).
"""

from __future__ import annotations

import argparse
import math
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from lbrtrack.control.fsf import fsf_design
from lbrtrack.demo.metrics import endpoint_error, response_latency
from lbrtrack.demo.pipeline import follow_hand, hand_target, scored
from lbrtrack.demo.runs import DemoConfig
from lbrtrack.errors import ParameterError
from lbrtrack.model.params import PAPER_A1
from lbrtrack.targets import A1PointingMapping
from lbrtrack.targets.sources.synthetic import SyntheticHand, SyntheticHandConfig

RADIUS = 0.8
#: the best torque-mode law's goal, and fsf's own
GOALS = {"tip max": 5.0, "tip rms": 2.0}
FSF_GOALS = {"tip max": 7.0, "tip rms": 2.5}


def baseline_config(config: DemoConfig) -> DemoConfig:
    """main's demo conditioning and scoring (module doc)."""
    return replace(
        config,
        compensate_transit=False,
        filter_bandwidth_hz=2.0,
        measurement_noise=5e-4,
        tremor_hz=None,
        score_tail=True,
    )


def default_noise_config(config: DemoConfig) -> DemoConfig:
    """The demo's conditioning with the conditioner's default sample noise (5e-4 rad) at
    3 Hz: what the demo ran before it took the tracker's own noise (module doc)."""
    return replace(config, filter_bandwidth_hz=3.0, measurement_noise=5e-4)


def voluntary_angle(seed: int, duration: float, u: np.ndarray, offset: float) -> np.ndarray:
    """The hand's A1 angle without tremor (rad) at times ``u``, shifted like the run's hand."""
    hand = SyntheticHand(SyntheticHandConfig(seed=seed, duration=duration, tremor_rms=0.0))
    mapping = A1PointingMapping(tip_radius=RADIUS)
    previous = float(hand.cylindrical(np.array([0.0]))[0, 0])
    out = np.empty(u.size)
    for i, p in enumerate(hand.positions(u)):
        previous = mapping.angle(p, previous)
        out[i] = previous
    return out + offset


def budget(config: DemoConfig, controller: str) -> dict[str, float]:
    """One hand run's terms (module doc): mm, and the lag in ms."""
    fsf = fsf_design(
        PAPER_A1,
        config.poles_hz,
        model=config.design_model,
        derivative_cutoff_hz=config.design_cutoff_hz,
        method=config.design_method,
    )
    target, true_angle = hand_target(config)
    run = follow_hand(controller, config, PAPER_A1, target, true_angle, design=fsf)
    keep = scored(run.t, config)
    offset = run.theta_hand[0] - true_angle(run.t[:1])[0]
    calm = voluntary_angle(config.seed, config.hand_seconds, run.t, offset)
    out: dict[str, float] = {
        "lag": 1e3 * response_latency(run.theta_hand[keep], run.theta_des[keep], 1e-3)
    }
    for name, a, b in (
        ("prediction", run.theta_hand, run.theta_des),
        ("tremor", calm, run.theta_hand),
        ("loop", run.theta_des, run.theta_link),
        ("tip", run.theta_hand, run.theta_link),
    ):
        _, e = endpoint_error(a[keep], b[keep], RADIUS)
        out[f"{name} max"] = 1e3 * e.max
        out[f"{name} rms"] = 1e3 * e.rms
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    parser.add_argument("--controller", default="fsf-aggressive")
    args = parser.parse_args()
    rows: dict[str, list[tuple[float, float, float]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            demo = DemoConfig(out_dir=Path(tmp), quick=True, seed=seed)
            new = budget(demo, args.controller)
            mid = budget(default_noise_config(demo), args.controller)
            note = ""
            try:
                old = budget(baseline_config(demo), args.controller)
            except ParameterError:
                # the baseline's target swings at the start on some seeds (no tremor states,
                # no jerk clamp then): the law saturates and the watchdog stops the session
                # before the scored window; the seed counts for the demo, not the baseline
                old = dict.fromkeys(new, math.nan)
                note = "; baseline: the session stopped before the scored window (watchdog)"
            print(
                f"seed {seed}: tip {new['tip max']:.2f} / {new['tip rms']:.2f} mm (max / RMS){note}"
            )
            for key in new:
                rows.setdefault(key, []).append((new[key], mid[key], old[key]))
    print()
    print(f"{args.controller}, quick demo, seeds {args.seeds}: worst seed (RMS: mean over seeds)")
    print(f"{'term':<19}{'measured':>9}{'goal':>6}{'3 Hz, 5e-4':>11}{'baseline':>9}{'ratio':>7}")
    failed = False
    for key, triples in rows.items():
        new_v, mid_v, old_v = (np.array([p[i] for p in triples]) for i in range(3))
        if key == "lag" or key.endswith("max"):
            m = float(new_v[int(np.argmax(np.abs(new_v)))])
            d = float(mid_v[int(np.argmax(np.abs(mid_v)))])
            b = float(old_v[np.nanargmax(np.abs(old_v))]) if np.isfinite(old_v).any() else math.nan
        else:
            m, d, b = float(new_v.mean()), float(mid_v.mean()), float(np.nanmean(old_v))
        goal = (FSF_GOALS if args.controller == "fsf" else GOALS).get(key)
        if goal is not None and m > goal:
            failed = True
        unit = "ms" if key == "lag" else "mm"
        goal_s = f"{goal:.1f}" if goal is not None else "-"
        ratio = m / b if b else float("nan")
        print(f"{key + ' ' + unit:<19}{m:>9.2f}{goal_s:>6}{d:>11.2f}{b:>9.2f}{ratio:>7.2f}")
    print("goal met" if not failed else "goal NOT met (see the tip rows)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
