"""With every non-ideality off the simulator is Table I's plant, sampled exactly (ZOH)."""

from dataclasses import replace

import numpy as np
import pytest
import scipy.signal as ss

from lbrtrack.model import PAPER_A1, plant_polynomials
from lbrtrack.model.params import InternalTorqueGains
from lbrtrack.simulation import JointSimConfig, JointSimulator, NonIdealities
from lbrtrack.simulation.discrete import LinearJoint

DT = 1e-3


def _simulate(cfg: JointSimConfig, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    sim = JointSimulator(cfg)
    th, tq = np.empty(len(u)), np.empty(len(u))
    for k, v in enumerate(u.tolist()):
        sim.step(v)
        th[k] = sim.theta_m
        tq[k] = sim.tau_J
    return th, tq


def _zoh_table1(params, output: str, env: str) -> tuple[np.ndarray, np.ndarray]:
    num, den = plant_polynomials(params, output, env)
    nd, dd, _ = ss.cont2discrete((num, den), DT, "zoh")
    return np.ravel(nd), np.ravel(dd)


def _multisine(n_period: int, periods: int, max_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Periodic multisine on FFT bins up to ``max_hz`` (Schroeder phases), ``periods`` repeats."""
    bins = np.unique(np.round(np.geomspace(1, max_hz * n_period * DT, 40)).astype(int))
    k = np.arange(n_period)
    phases = -np.pi * bins * (bins - 1) / len(bins)
    one = sum(np.cos(2 * np.pi * b * k / n_period + p) for b, p in zip(bins, phases, strict=True))
    return np.tile(one / np.max(np.abs(one)), periods), bins


@pytest.mark.parametrize(
    ("env", "output"), [("fixed", "theta_m"), ("fixed", "tau_J"), ("free", "tau_J")]
)
def test_frequency_response_equals_zoh_table1(env: str, output: str) -> None:
    """Steady-state FRF from a periodic multisine: within 1 % and 1 degree up to 100 Hz."""
    n_period, periods = 2000, 4  # 2 s periods; first periods let transients die out
    u, bins = _multisine(n_period, periods, 100.0)
    cfg = JointSimConfig(params=PAPER_A1, nonideal=NonIdealities.off(), environment=env)
    th, tq = _simulate(cfg, u)
    y = th if output == "theta_m" else tq
    # the sample after step k is the response to u[0..k]: y[k] <-> u[k] one sample earlier
    ulast, ylast = u[-n_period:], y[-n_period - 1 : -1]
    frf = np.fft.fft(ylast)[bins] / np.fft.fft(ulast)[bins]
    nd, dd = _zoh_table1(PAPER_A1, output, env)
    _, ref = ss.freqz(nd, dd, worN=2 * np.pi * bins / n_period)
    ratio = frf / ref
    assert np.max(np.abs(np.abs(ratio) - 1.0)) < 0.01
    assert np.max(np.abs(np.degrees(np.angle(ratio)))) < 1.0
    assert bins.max() * 1.0 / (n_period * DT) >= 99.0


@pytest.mark.parametrize("env", ["free", "fixed"])
def test_time_response_equals_zoh_table1(env: str) -> None:
    """Same random input, zero initial state: sampled outputs equal the ZOH model (both outputs).

    This covers the free-space theta_m, whose pole at the origin keeps a multisine response from
    ever becoming periodic; equal outputs make the FFT ratio of the two responses exactly 1.
    """
    u = np.random.default_rng(3).standard_normal(3000)
    cfg = JointSimConfig(params=PAPER_A1, nonideal=NonIdealities.off(), environment=env)
    th, tq = _simulate(cfg, u)
    for output, y in (("theta_m", th), ("tau_J", tq)):
        nd, dd = _zoh_table1(PAPER_A1, output, env)
        ref = ss.lfilter(nd, dd, u)
        # y[k] is the output after u[k] was held for one sample: ref[k + 1]
        err = np.max(np.abs(y[:-1] - ref[1:])) / np.max(np.abs(ref))
        assert err < 1e-6, (output, err)
        spec = np.fft.rfft(y[:-1]) / np.fft.rfft(ref[1:])
        f = np.fft.rfftfreq(len(u) - 1, d=DT)
        sel = (f > 0) & (f <= 100.0)
        assert np.max(np.abs(np.abs(spec[sel]) - 1)) < 0.01


def test_added_inertia_matches_model() -> None:
    """The paper's 3.09 kg m^2 validation case: Table I with Jl + 3.09."""
    cfg = JointSimConfig(nonideal=NonIdealities.off(), added_inertia=3.09)
    u = np.random.default_rng(4).standard_normal(1500)
    _, tq = _simulate(cfg, u)
    nd, dd = _zoh_table1(PAPER_A1.with_added_inertia(3.09), "tau_J", "free")
    ref = ss.lfilter(nd, dd, u)
    assert np.max(np.abs(tq[:-1] - ref[1:])) < 1e-6 * np.max(np.abs(ref))


def test_internal_controller_reproduces_observable_parameters() -> None:
    """Eq. 7-8: the physical Jm, Kp, Kd give back Jc and bc; the internal zero stays at -K/bc."""
    for kp in (1.0, 4.0, 20.0):
        g = InternalTorqueGains.from_observable(PAPER_A1, kp)
        lin = LinearJoint.build(g, PAPER_A1.K, PAPER_A1.Jl, PAPER_A1.bl, 0.0)
        _num, den = plant_polynomials(PAPER_A1, "theta_m", "free")
        np.testing.assert_allclose(
            np.sort_complex(np.linalg.eigvals(lin.A)), np.sort_complex(np.roots(den)), atol=1e-6
        )
        assert g.controlled_inertia() == pytest.approx(PAPER_A1.Jc)
        assert g.controlled_damping(PAPER_A1.K) == pytest.approx(PAPER_A1.bc)


@pytest.mark.parametrize("env", ["free", "fixed"])
@pytest.mark.parametrize("rate", [2000.0, 8000.0])
def test_substepped_path_adds_no_phase(env: str, rate: float) -> None:
    """The sub-stepped (nonlinear) path with an inactive effect is still exactly Table I.

    A slew limit far above any command rate forces the sub-stepped, compiled step; the linear
    internal controller (P and D) is inside the exact discretisation, so there is nothing to lose.
    """
    off = NonIdealities.off()
    inactive = replace(off, slew=replace(off.slew, enabled=True, rate=1e12))
    cfg = JointSimConfig(nonideal=inactive, environment=env, substep_rate=rate)
    assert JointSimulator(cfg).substeps == round(rate * DT)
    u = np.random.default_rng(5).standard_normal(2000)
    th, tq = _simulate(cfg, u)
    for output, y in (("theta_m", th), ("tau_J", tq)):
        nd, dd = _zoh_table1(PAPER_A1, output, env)
        ref = ss.lfilter(nd, dd, u)
        assert np.max(np.abs(y[:-1] - ref[1:])) < 1e-6 * np.max(np.abs(ref)), output
