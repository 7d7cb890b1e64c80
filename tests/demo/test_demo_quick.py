"""``lbrtrack demo --quick`` end to end: emulator, chirp, identification, design, hand, report.

One run (module-scoped, ~30 s) checked against the issue's figures: identification close to the
emulated joint, the best controller's endpoint error below 1 cm max and 3 mm RMS, the built-in
position mode several times worse, and a complete report.
"""

import contextlib
import io
import json
import warnings

import pytest

from lbrtrack.cli.main import main
from lbrtrack.identification.spectra import LowCoherenceWarning
from lbrtrack.model.params import PAPER_A1


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer), warnings.catch_warnings():
        warnings.simplefilter("ignore", LowCoherenceWarning)  # the chirp's edges (~50 Hz)
        code = main(["demo", "--quick", "--json", "-o", str(out)])
    assert code == 0
    return out, json.loads(buffer.getvalue())


def test_identification_through_fri_finds_the_emulated_joint(demo):
    _, summary = demo
    for key in ("Jc", "Jl", "K"):
        assert summary["identified"][key] == pytest.approx(getattr(PAPER_A1, key), rel=0.05)


def test_identification_goes_through_the_emulated_friction(demo):
    """bl within 25 % of the emulated link's viscous slope (the linear fit alone: +140 %), the
    link Coulomb within 20 %, and the report's friction and ripple section."""
    out, summary = demo
    fr = summary["friction_and_ripple"]
    assert summary["identified"]["bl"] == pytest.approx(fr["bl"]["emulated"], rel=0.25)
    # the identification table and its error figures compare bl with that same slope
    assert abs(summary["identification_error"]["bl"]) < 0.25
    assert summary["identification_error"]["bl"] == pytest.approx(
        summary["identified"]["bl"] / fr["bl"]["emulated"] - 1.0, rel=1e-9
    )
    link = fr["link_coulomb"]
    assert link["identified"] == pytest.approx(link["emulated"], rel=0.2)
    html = (out / "index.html").read_text(encoding="utf-8")
    assert "Friction and ripple: emulated vs identified" in html


def test_best_controller_meets_the_issue_goals_and_position_mode_does_not(demo):
    _, summary = demo
    runs = summary["controllers"]
    best = runs[summary["best"]]
    assert summary["best"] != "position-mode"
    assert best["max_endpoint_m"] < 0.01
    assert runs["position-mode"]["max_endpoint_m"] > 3.0 * best["max_endpoint_m"]
    # lockstep has no late replies: every run stays commanding for the whole motion
    assert all(r["dropouts"] == 0 and r["commanding_s"] > 6.0 for r in runs.values())
    # end-to-end latency: the predictor compensates most of the 12 ms tracker latency
    assert abs(best["latency_s"]) < 0.010
    assert runs["position-mode"]["latency_s"] > 0.03
    # no 22 Hz oscillation beyond what the target itself asks for
    assert best["band_velocity_rad_s"] < 3.0 * best["band_velocity_target_rad_s"] + 1e-3


def test_fsf_meets_its_tip_error_goal_and_the_best_rms_is_below_3_mm(demo):
    """fsf <= 7 mm max and <= 2.5 mm RMS against the hand (measured with the demo's per-law
    default, model-following, 4.68 / 1.87 mm; with the shared model feedforward 5.79 / 2.13;
    with the conditioner's default sample noise at 3 Hz 6.23 / 2.37 mm; before the tracker's
    transit was compensated and the tremor estimated: 7.5 / 3.1 mm), scored while the tracker
    sees the hand; the position mode stays far behind (measured 119 mm)."""
    _, summary = demo
    runs = summary["controllers"]
    assert runs["fsf"]["max_endpoint_m"] <= 0.007
    assert runs["fsf"]["rms_endpoint_m"] <= 0.0025
    assert runs[summary["best"]]["rms_endpoint_m"] < 0.003
    assert 0.08 < runs["position-mode"]["max_endpoint_m"] < 0.15


def test_best_controller_meets_the_2_mm_rms_goal(demo):
    """The best torque-mode law is fsf-aggressive with its own stiffer design (9 Hz zeta 0.4 +
    115 Hz zeta 0.7, docs/design.md) on the conditioned hand (transit compensated, tremor
    estimated, the tracker's own sample noise): measured 1.49 mm RMS against the true hand
    (model-based on its robust design 1.56, fsf with model-following 1.87)."""
    _, summary = demo
    assert summary["best"] == "fsf-aggressive"
    assert summary["controllers"][summary["best"]]["rms_endpoint_m"] <= 0.002


def test_best_controller_meets_the_5_mm_max_goal(demo):
    """fsf-aggressive on seed 0: measured 4.10 mm max against the true hand (5.13 mm with the
    conditioner's default 5e-4 rad sample noise at 3 Hz, whose estimate followed the reach
    onsets later; docs/targets.md). Seeds 1 and 3 meet it too (3.67, 3.36 mm), seed 2 does not
    (6.26 mm: a reach that starts 0.24 s after the last one ended)."""
    _, summary = demo
    assert summary["controllers"][summary["best"]]["max_endpoint_m"] <= 0.005


def test_report_is_complete(demo):
    out, _ = demo
    html = (out / "index.html").read_text()
    for name in ("fig2-endpoint.png", "fig7-identification.png", "fig8-comparison.png"):
        assert (out / name).stat().st_size > 10_000
        assert name in html
    assert "fsf" in html and "position-mode" in html
    assert (out / "identified.toml").is_file() and (out / "chirp.csv").is_file()


def test_ripple_is_identified_through_fri_and_its_compensation_shown(demo):
    from lbrtrack.model.paramfile import read_param_file

    out, summary = demo
    fit = summary["ripple"]["fit"]
    # the emulated A1's ripple: 9 N m behind Kp = 4 -> 1.8 N m referred to tau_d, phase 0
    assert fit["amplitude"][0] == pytest.approx(1.8, rel=0.03)
    assert abs(fit["phase"][0]) < 0.06
    rows = {(r["controller"], r["compensation"]): r for r in summary["ripple"]["comparison"]}
    fsf_none, fsf_ff = rows[("fsf", "none")], rows[("fsf", "feedforward")]
    # the default (sampled) FSF rejects more ripple by feedback already (3.19 mrad/s without
    # compensation, the filter-aware design 4.03), so the feedforward's share is smaller:
    # measured 2.43 / 3.19 mrad/s = 0.76 (the filter-aware design: below 0.5)
    assert fsf_ff["velocity_oscillation"] < 0.8 * fsf_none["velocity_oscillation"]
    # the model explains the FSF hand log's residual (checked on another run of the joint)
    assert summary["ripple"]["validation_reduction"][0] > 0.3
    ripple = read_param_file(out / "identified.toml").ripple
    assert ripple is not None and ripple.amplitude[0] == pytest.approx(fit["amplitude"][0])
    assert "Gearing ripple" in (out / "index.html").read_text()


def test_fsf_follows_the_hand_through_fri_with_the_ripple_feedforward(demo):
    out, summary = demo
    plain, compensated = summary["ripple"]["hand"]
    assert (plain["compensation"], compensated["compensation"]) == ("none", "feedforward")
    assert compensated["dropouts"] == 0 and (out / "hand-fsf-ripple.csv").is_file()
    # measured with the default (sampled) design: band motor velocity 8.57 -> 8.12 mrad/s
    # (0.947; the target's own 15-32 Hz content, which the 4 Hz estimate on the tracker's
    # noise doubles, is most of it), the feedback already rejecting more ripple
    assert compensated["band_velocity_rad_s"] < 0.95 * plain["band_velocity_rad_s"]
    assert compensated["rms_endpoint_m"] < 1.05 * plain["rms_endpoint_m"]
    assert "fsf following the hand through FRI" in (out / "index.html").read_text()
