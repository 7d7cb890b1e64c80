"""The PD laws' arm targets with the hand prediction smoothed at 5 Hz (lockstep, seed 0).

``demo --arm --quick``'s pd session with and without ``RATE_SMOOTHING_HZ``: the joint
targets' rate steps at the 4 ms tick reach the command as ``Cd dv``; smoothed, the guard's
slew limits fewer cycles on the joints it limited most (A2, A4), the 15-32 Hz command is
lower and the flange follows the hand closer (``docs/arm.md``, the reference between target
ticks).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("pinocchio")

import lbrtrack.live.arm_session as arm_session
from lbrtrack.demo.arm import ArmDemoConfig, _session


def _pd(tmp_path, monkeypatch, smoothing: float | None):
    logs = []
    run_session = arm_session.run_arm_session
    make = arm_session.arm_conditioning

    def keep(settings, arm=None, **kw):
        result = run_session(settings, arm, **kw)
        logs.append(result.log)
        return result

    def conditioning(controller, mode="auto", **fields):
        cfg = make(controller, mode, **fields)
        return cfg if smoothing is None else replace(cfg, smoothing_hz=smoothing)

    monkeypatch.setattr(arm_session, "run_arm_session", keep)
    monkeypatch.setattr(arm_session, "arm_conditioning", conditioning)
    run = _session(ArmDemoConfig(out_dir=tmp_path, seed=0, hand_s=6.0, report=False), "pd", 0.0)
    log = logs[-1]
    active = log.column("active") > 0.5
    slew, band = [], []
    for name in ("tau_d_A2", "tau_d_A4"):
        x = log.column(name)[active]
        slew.append(int(np.sum(np.abs(np.diff(x)) >= 2.0 * 0.999)))  # the guard's 2 N m/ms
        spectrum = np.fft.rfft(x - x.mean())
        f = np.fft.rfftfreq(len(x), 1e-3)
        m = (f >= 15.0) & (f <= 32.0)
        band.append(float(np.sqrt(2.0 * np.sum(np.abs(spectrum[m]) ** 2)) / len(x)))
    return run, np.array(slew), np.array(band)


def test_smoothed_pd_targets_cost_less_torque_and_track_closer(tmp_path, monkeypatch) -> None:
    assert arm_session.arm_conditioning("pd").smoothing_hz == arm_session.RATE_SMOOTHING_HZ
    smooth, slew_s, band_s = _pd(tmp_path, monkeypatch, None)  # the shipped 5 Hz
    raw, slew_r, band_r = _pd(tmp_path, monkeypatch, 0.0)
    assert smooth.summary.done and raw.summary.done
    assert np.all(slew_r > 1000)  # A2, A4 limited in more than a sixth of the cycles before
    assert np.all(slew_s <= 0.6 * slew_r)  # measured 0.48x and 0.51x
    assert np.all(band_s <= 0.7 * band_r)  # measured 0.54x and 0.53x
    fs, fr = smooth.figures(), raw.figures()
    assert fs["rms_flange_m"] < fr["rms_flange_m"] - 1e-4  # 3.45 against 3.75 mm
    assert fs["max_flange_m"] < 0.015  # the arm demo's goal
