"""What the reference feedforward does on the Sec. V experiment (docs/controllers.md).

The FSF gains are the filter-aware placement of the paper's poles (``design_cutoff_hz=50``,
the default when this was measured); the feedforward itself does not depend on them.
"""

from __future__ import annotations

import pytest

from lbrtrack.experiments import OpticalTracker, run_tracking
from lbrtrack.model.paramfile import resolve_param_file
from lbrtrack.simulation.config import sim_config_from_param_file
from lbrtrack.trajectories import AccelSquareWave

LAWS = ("pd", "pd-stiffness", "fsf", "fsf-aggressive", "model-based")


@pytest.fixture(scope="module")
def runs():
    source = resolve_param_file(None)
    config = sim_config_from_param_file(source)  # every non-ideality
    traj = AccelSquareWave(1.2, 0.5, cycles=1, start=0.2)
    out = {}
    for ff in (None, "model-following"):
        kw = {} if ff is None else {"feedforward": ff}
        result = run_tracking(
            (*LAWS, "position-mode"),
            traj,
            config,
            seed=0,
            tracker=OpticalTracker(),
            friction=source.friction,
            design_cutoff_hz=50.0,
            **kw,
        )
        out[ff or "law"] = {r.name: r.metrics for r in result.runs}
    return out


def test_model_following_takes_every_law_to_a_third_of_the_position_mode(runs):
    pm = runs["law"]["position-mode"].max_error
    mf = runs["model-following"]
    for law in LAWS:
        assert mf[law].max_error <= 0.33 * pm, law
        # model-following beats each law's own feedforward (by 0.82x for fsf with the sampled
        # default design); model-based's own model inverse is better still (0.77 mrad), and so
        # is the stiff aggressive design with its inertial feedforward (0.50 against 0.89 mrad:
        # with the ripple uncancelled the internal loop's corner recovery is what limits it)
        if law in ("model-based", "fsf-aggressive"):
            assert runs["law"][law].max_error < mf[law].max_error, law
        else:
            assert mf[law].max_error < 0.85 * runs["law"][law].max_error, law
    assert mf["fsf-aggressive"].max_error <= 0.25 * pm
    assert mf["fsf"].max_error <= 0.33 * pm


def test_model_following_keeps_the_band_velocity_of_the_laws(runs):
    for law in ("pd", "pd-stiffness", "fsf-aggressive", "model-based"):
        got = runs["model-following"][law].velocity_oscillation
        assert got <= runs["law"][law].velocity_oscillation, law


def test_fsf_band_velocity_not_above_its_own_with_model_following(runs):
    """With the sampled default design model-following lowers fsf's 15-32 Hz band velocity
    (2.80 against 3.19 mrad/s); with the filter-aware design it raised it (4.19 vs 4.03)."""
    assert (
        runs["model-following"]["fsf"].velocity_oscillation
        <= runs["law"]["fsf"].velocity_oscillation
    )


def test_model_based_at_a_fifth_of_the_position_mode(runs):
    """Each law's own feedforward and the ripple left in (the paper's choice): with the shared
    default design model-based stays at 0.205x (its model inverse on the soft 5 Hz loop; the
    ripple at low speed is a disturbance only the feedback can fight); on its robust design
    (``ROBUST_POLES_HZ``, 9 Hz zeta 0.5 and 112 Hz zeta 0.7, the per-law default of
    ``experiment tracking``) the same law reaches 0.126x (0.471 against 3.749 mrad)."""
    from lbrtrack.experiments.lawdefaults import robust_design

    source = resolve_param_file(None)
    config = sim_config_from_param_file(source)
    traj = AccelSquareWave(1.2, 0.5, cycles=1, start=0.2)
    pm = runs["law"]["position-mode"].max_error
    assert runs["law"]["model-based"].max_error > 0.2 * pm  # the shared soft design: 0.205x
    got = run_tracking(
        ("model-based",),
        traj,
        config,
        seed=0,
        tracker=OpticalTracker(),
        friction=source.friction,
        law_options={"model-based": {"design": robust_design(config.observable_params())}},
    )
    mb = got.run("model-based").metrics
    assert mb.faults == 0
    assert mb.max_error <= 0.2 * pm
    assert mb.max_error / pm == pytest.approx(0.126, abs=0.006)
    # at a 15-32 Hz band velocity below the law's own at the start (4.30 mrad/s)
    assert mb.velocity_oscillation <= 4.304e-3


def test_with_the_ripple_cancelled_every_goal_is_met():
    """The gearing ripple identified from a simulated ramp and cancelled (the position-indexed
    ripple feedforward) and model-following at the internal poles the CLI then uses: every
    law <= 0.2x the position mode (fsf <= 0.33x, fsf-aggressive <= 0.25x, model-based
    <= 0.2x asked) and no band velocity above the law's own uncompensated one."""
    from lbrtrack.cli.feedforwardargs import RIPPLE_COMPENSATED_FOLLOWING_POLES_HZ
    from lbrtrack.experiments.ripple_compensation import identify_simulated_ripple

    source = resolve_param_file(None)
    config = sim_config_from_param_file(source)
    traj = AccelSquareWave(1.2, 0.5, cycles=1, start=0.2)
    ripple = identify_simulated_ripple(config, seed=0).model
    common = {"tracker": OpticalTracker(), "friction": source.friction, "design_cutoff_hz": 50.0}
    own = {
        r.name: r.metrics
        for r in run_tracking((*LAWS, "position-mode"), traj, config, **common).runs
    }
    got = run_tracking(
        LAWS,
        traj,
        config,
        ripple=ripple,
        ripple_compensation="feedforward",
        feedforward="model-following",
        following_poles_hz=RIPPLE_COMPENSATED_FOLLOWING_POLES_HZ,
        **common,
    )
    pm = own["position-mode"].max_error
    for r in got.runs:
        assert r.metrics.max_error <= 0.2 * pm, r.name
        assert r.metrics.velocity_oscillation <= own[r.name].velocity_oscillation, r.name
