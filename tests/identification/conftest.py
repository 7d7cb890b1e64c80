"""Shared simulator logs (module-scoped: each 40 s log takes ~0.2 s to simulate) and the one
identification of the paper's A1 that several test modules read (its refinement is the cost)."""

from __future__ import annotations

import warnings

import pytest

from lbrtrack.identification.excitation import (
    ChirpSpec,
    SimulatorConnection,
    WeakPositionLoop,
    run_experiment,
)
from lbrtrack.model import PAPER_A1
from lbrtrack.recording import make_log

#: A joint 10-30 % away from the paper's in every parameter (and clamped case).
OFF_JOINT = PAPER_A1.scaled(Jc=1.2, bc=0.8, Jl=1.25, bl=0.75, K=1.15, Jl_fixed=1.2, Ke=0.85)


def simulate(
    params, nonideal="sensors", env="free", added=0.0, seed=0, chirp=None, loop=True, loop_kp=10.0
):
    """A periodic-chirp log of the real simulator (``nonideal``: sensors | paper | off)."""
    from lbrtrack.simulation import JointSimConfig, JointSimulator, NonIdealities

    ni = {
        "sensors": NonIdealities.paper().only("sensors"),
        "paper": NonIdealities.paper(),
        "off": NonIdealities.off(),
    }[nonideal]
    cfg = JointSimConfig(params=params, nonideal=ni, environment=env, added_inertia=added)
    sim = JointSimulator(cfg, seed=seed)
    sim.reset()
    chirp = chirp or ChirpSpec(repeats=5)
    use_loop = WeakPositionLoop(Kp=loop_kp) if (loop and env == "free") else None
    result = run_experiment(SimulatorConnection(sim), chirp.signal(cfg.dt), loop=use_loop)
    assert result.completed, result.reason
    meta = {"environment": env, "excitation_period": f"{chirp.duration:g}"}
    return make_log(result.columns, metadata=meta, source=f"{env}-{nonideal}.csv")


@pytest.fixture(scope="session")
def off_free_log():
    return simulate(OFF_JOINT)


@pytest.fixture(scope="session")
def off_fixed_log():
    return simulate(OFF_JOINT, env="fixed")


@pytest.fixture(scope="session")
def paper_a1_identified():
    """The paper's A1 with the emulator's defaults: its free 40 s chirp log (the grey-box bench's
    first joint, the same samples as ``bench_log(BENCH_JOINTS[0])``), its clamped log, and
    ``identify_logs(free, fixed_log=fixed)`` with every default (the refinement included)."""
    from lbrtrack.identification.pipeline import identify_logs

    free = simulate(PAPER_A1, nonideal="paper")
    fixed = simulate(PAPER_A1, nonideal="paper", env="fixed")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return free, fixed, identify_logs(free, fixed_log=fixed)
