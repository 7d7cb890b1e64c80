"""Configuration validation, TOML loading, bad inputs, determinism, the seven-joint arm."""

import math

import numpy as np
import pytest

from lbrtrack.errors import LbrtrackError, ParameterError
from lbrtrack.model import PAPER_A1, JointParams
from lbrtrack.simulation import (
    ArmSimulator,
    JointSimConfig,
    JointSimulator,
    NonIdealities,
    Ripple,
    SimulationInputError,
    default_arm_configs,
    load_sim_config,
)
from lbrtrack.simulation.arm import ARM_PARAMS

TOML = """
[joint]
Jc = 1.03
bc = 56.5
Jl = 5.6
bl = 20.0
K = 18500.0
Jl_fixed = 1.4
Ke = 70000.0

[simulation]
environment = "fixed"
substep_rate = 8000.0
Kp = 3.0
preset = "paper"

[simulation.ripple]
amplitude = 2.5

[simulation.sensors]
enabled = false
"""


def test_toml_config(tmp_path) -> None:
    path = tmp_path / "sim.toml"
    path.write_text(TOML)
    cfg = load_sim_config(path)
    assert cfg.environment == "fixed"
    assert cfg.substeps == 8
    assert cfg.Kp == 3.0
    assert cfg.nonideal.ripple.amplitude == 2.5
    assert cfg.nonideal.ripple.enabled
    assert not cfg.nonideal.sensors.enabled
    assert cfg.link_inertia == 1.4


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        ("substep_rate = 8000.0", "substep_rate = 500.0"),
        ("amplitude = 2.5", "amplitude = -1.0"),
        ("Jl = 5.6", "Jl = -5.6"),
        ("K = 18500.0", "K = 0.0"),
        ("Kp = 3.0", "Kp = -2.0"),
        ("amplitude = 2.5", "wobble = 1.0"),
        ('environment = "fixed"', 'environment = "moon"'),
    ],
)
def test_bad_toml_names_file_and_key(tmp_path, edit: str, key: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(TOML.replace(edit, key))
    with pytest.raises(ParameterError) as exc:
        load_sim_config(path)
    name = key.split(" = ")[0]
    assert name in str(exc.value)
    assert "bad.toml" in str(exc.value)


def test_bad_configs_in_code() -> None:
    with pytest.raises(ParameterError, match="substep_rate"):
        JointSimConfig(substep_rate=999.0)
    with pytest.raises(ParameterError, match="'Jc'"):
        JointParams(Jc=-1.0, bc=56.5, Jl=5.6, bl=20.0, K=18500.0)
    with pytest.raises(ParameterError, match="'K'"):
        JointParams(Jc=1.0, bc=56.5, Jl=5.6, bl=20.0, K=0.0)
    with pytest.raises(ParameterError, match="period"):
        Ripple(period=0.0)
    with pytest.raises(ParameterError, match="added_inertia"):
        JointSimConfig(environment="fixed", added_inertia=3.09)
    with pytest.raises(ParameterError, match="unknown effect"):
        NonIdealities.paper().only("gremlins")


def _state(sim: JointSimulator) -> tuple:
    return (sim.true_theta_m, sim.true_omega_m, sim.true_theta_l, sim.true_omega_l, sim.t,
            sim.theta_m, sim.tau_J, sim.tau_d_applied)  # fmt: skip


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_command_rejected_state_untouched(bad: float) -> None:
    sim = JointSimulator(JointSimConfig(), seed=5)
    twin = JointSimulator(JointSimConfig(), seed=5)
    for _k in range(50):
        sim.step(3.0)
        twin.step(3.0)
    before = _state(sim)
    with pytest.raises(SimulationInputError) as exc:
        sim.step(bad)
    assert isinstance(exc.value, LbrtrackError)
    assert repr(bad) in str(exc.value)
    with pytest.raises(SimulationInputError):
        sim.step(1.0, tau_ext=bad)
    with pytest.raises(SimulationInputError):
        sim.step_position(bad)
    assert _state(sim) == before
    for _ in range(20):  # and it carries on exactly as if nothing had happened
        sim.step(3.0)
        twin.step(3.0)
    assert _state(sim) == _state(twin)


def test_deterministic_for_seed_and_config() -> None:
    def run(seed: int) -> list[float]:
        sim = JointSimulator(JointSimConfig(), seed=seed)
        out = []
        for k in range(400):
            sim.step(8.0 * math.sin(k * 0.01))
            out.append(sim.tau_J)
        return out

    assert run(1) == run(1)
    assert run(1) != run(2)  # the noise is seeded
    sim = JointSimulator(JointSimConfig(), seed=1)
    for k in range(400):
        sim.step(8.0 * math.sin(k * 0.01))
    first = sim.tau_J
    sim.reset()
    for k in range(400):
        sim.step(8.0 * math.sin(k * 0.01))
    assert sim.tau_J == first  # reset reseeds


def test_arm_steps_seven_independent_joints() -> None:
    configs = default_arm_configs()
    assert next(c.params for c in configs) is PAPER_A1
    assert len(ARM_PARAMS) == 7
    assert all(p.Jl < PAPER_A1.Jl for p in ARM_PARAMS[1:])
    arm = ArmSimulator(configs, seed=3)
    solo = [JointSimulator(c, seed=3 + 1000 * i) for i, c in enumerate(configs)]
    th_list = arm.theta_m
    for k in range(100):
        cmd = [2.0 * math.sin(0.02 * k + i) for i in range(7)]
        arm.step(cmd)
        for i, s in enumerate(solo):
            s.step(cmd[i])
    assert arm.theta_m is th_list  # preallocated, updated in place
    assert arm.theta_m == [s.theta_m for s in solo]
    assert arm.tau_J == [s.tau_J for s in solo]
    before = list(arm.theta_m), [j.true_theta_m for j in arm.joints]
    with pytest.raises(SimulationInputError, match="joint A4"):
        arm.step([0.0, 0.0, 0.0, math.nan, 0.0, 0.0, 0.0])
    assert (list(arm.theta_m), [j.true_theta_m for j in arm.joints]) == before
    with pytest.raises(SimulationInputError):
        arm.step([0.0] * 6)


def test_arm_joints_are_stable_and_plausible() -> None:
    """A2..A7: the torque loop resonance stays a lightly damped pole pair, zero at -K/bc."""
    from lbrtrack.model import plant_tf

    for p, cfg in zip(ARM_PARAMS, default_arm_configs(), strict=True):
        assert cfg.nonideal.link_friction.viscous < p.bl
        poles = plant_tf(p, "tau_J").poles()
        assert np.all(poles.real <= 1e-9)
        assert p.K / p.bc == pytest.approx(PAPER_A1.K / PAPER_A1.bc, rel=0.01)
