"""``demo --arm --quick``: the whole arm on the coupled emulated arm, end to end.

One short run (module-scoped): A1 identified at two poses through FRI, FSF and the position
mode streaming the same joint targets, the 20 % load-data run, the pole-spread table and the
report page.
"""

from __future__ import annotations

import json

import pytest

pytest.importorskip("pinocchio")

from lbrtrack.demo.arm import ARM_DEMO_CONTROLLERS, ArmDemoConfig, run_arm_demo


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("armdemo")
    config = ArmDemoConfig(
        out_dir=out,
        controllers=("fsf", "position-mode"),
        hand_s=3.0,
        identify=((0, "start"), (0, "stretched")),
        arm_joints=(4,),  # A5, the wrist: identified, designed on its motor's Jc
    )
    summary = run_arm_demo(config)
    return out, json.loads(json.dumps(summary))  # JSON-ready


def test_flange_keys_and_torque_mode_beats_position_mode(demo) -> None:
    _, s = demo
    fsf, pos = s["controllers"]["fsf"], s["controllers"]["position-mode"]
    for f in (fsf, pos):
        assert {"max_flange_m", "rms_flange_m", "peak_torque_Nm", "tracking_error_est"} <= set(f)
        assert f["ended"] == "done"
    assert s["best"] == "fsf"
    # the torque-mode controller at most a third of the position mode's error
    assert fsf["rms_flange_m"] < pos["rms_flange_m"] / 3.0
    assert fsf["max_flange_m"] < pos["max_flange_m"] / 3.0
    assert fsf["max_flange_m"] < 0.02


def test_load_error_and_pole_spread(demo) -> None:
    _, s = demo
    goals = s["goals"]
    assert goals["load_error"] == pytest.approx(0.2)
    assert goals["rms_growth_with_load_error"] < 0.5
    spread = {row["joint"]: row for row in s["pole_spread"]}
    a1 = spread["paper-A1"]
    assert a1["jl_max"] > 10 * a1["jl_min"]  # folded vs stretched
    assert a1["max_fixed"] > 0.2 and a1["max_scheduled"] < 0.01


def test_report_page(demo) -> None:
    out, _ = demo
    page = (out / "arm" / "index.html").read_text()
    assert "Flange error per controller" in page and "Pole spread" in page
    assert (out / "arm" / "arm-paths.png").stat().st_size > 10_000
    assert (out / "arm" / "arm-error.png").stat().st_size > 5_000


def test_a1_identified_at_two_poses_follows_the_mass_matrix(demo) -> None:
    _, s = demo
    start, stretched = s["identification"]
    assert start["completed"] and stretched["completed"]
    # the stretched arm's A1 inertia is about twice the start pose's, in the model and the fit
    model_ratio = stretched["M_ii"] / start["M_ii"]
    fit_ratio = stretched["Jl_identified"] / start["Jl_identified"]
    assert model_ratio == pytest.approx(1.98, abs=0.02)
    assert fit_ratio == pytest.approx(model_ratio, rel=0.2)
    # the held joints are series-elastic joints with held motors, not a clamp: the fit sees
    # 65-95 % of M_ii; the linear held-arm prediction is higher still by the link friction's
    # share (identified / predicted 0.75-0.80 with every non-ideality, docs/arm.md)
    for row in (start, stretched):
        assert 0.65 < row["ratio"] < 0.95
        assert 0.7 < row["ratio_to_expected"] < 0.9
        assert row["Jl_others_free"] < row["Jl_identified"]


def _a5_rows(summary) -> dict:
    (a5,) = summary["arm_identification"]["joints"]
    assert a5["joint"] == "A5" and a5["completed"]
    return {r["parameter"]: r for r in a5["rows"]}


def test_a5_identified_at_its_pose_and_the_design_uses_it(demo) -> None:
    _, s = demo
    rows = _a5_rows(s)
    # the wrist at its chosen pose on its bias-velocity carrier, every non-ideality, lockstep:
    # Jc -4.1, bc -2.3, Jl +1.7, K +3.1 % (bc -8.8 % at the earlier 75 % rate taper)
    for name in ("Jc", "bc", "Jl", "K"):
        assert abs(rows[name]["error"]) <= 0.10, rows[name]
    assert rows["Jl"]["true"] == pytest.approx(0.1109, rel=0.01)  # M_55 at the pose, tool on
    (a5,) = s["arm_identification"]["joints"]
    assert a5["decoupling"] > 0.999
    assert a5["fit"]["carrier"] and a5["fit"]["drive"] == "frequency-domain fit"
    assert s["designed_on"] == "identified A2-A7"


def test_a5_bl_within_ten_percent(demo) -> None:
    """The wrist's link viscous slope from steady-state velocities (the carrier sweep): +0.4 %
    on A5 (the chirp's refinement with its friction model chosen on held-back segments +0.5 %,
    with a fixed Stribeck term on both sides +10.6 %)."""
    _, s = demo
    assert abs(_a5_rows(s)["bl"]["error"]) <= 0.10


def test_acceleration_feedforward_lowers_the_model_based_flange_error() -> None:
    # lockstep, 3 s of the hand: max / RMS 10.6 / 3.87 mm without, 9.08 / 3.39 mm with
    from lbrtrack.demo.arm import _session

    figures = {}
    for mode in ("off", "auto"):  # auto: on for model-based
        config = ArmDemoConfig(hand_s=3.0, acceleration_feedforward=mode, report=False)
        run = _session(config, "model-based", 0.0).figures()
        assert run["ended"] == "done"
        figures[mode] = run
    assert figures["auto"]["rms_flange_m"] < 0.93 * figures["off"]["rms_flange_m"]
    assert figures["auto"]["max_flange_m"] < 0.93 * figures["off"]["max_flange_m"]
    assert figures["auto"]["rms_flange_m"] < 4e-3


def test_acceleration_feedforward_auto_is_on_for_fsf_and_model_based_only() -> None:
    from lbrtrack.errors import ParameterError
    from lbrtrack.live.arm_session import arm_conditioning

    on = {c: arm_conditioning(c).acceleration_feedforward for c in ARM_DEMO_CONTROLLERS}
    assert on == {c: c in ("fsf", "model-based") for c in ARM_DEMO_CONTROLLERS}
    assert arm_conditioning("model-based").smoothing_hz == 5.0
    # the PD laws' rate-only targets smoothed at 5 Hz, the position mode's not
    assert arm_conditioning("pd").smoothing_hz == arm_conditioning("pd-stiffness").smoothing_hz
    assert arm_conditioning("pd").smoothing_hz == 5.0
    assert not arm_conditioning("pd").acceleration_feedforward
    assert arm_conditioning("position-mode").smoothing_hz == 0.0
    assert arm_conditioning("pd", "off", offset=(0, 0, 0.2)).offset == (0, 0, 0.2)
    assert arm_conditioning("pd", "on").acceleration_feedforward
    assert not arm_conditioning("fsf", "off").acceleration_feedforward
    with pytest.raises(ParameterError, match="acceleration feedforward: expected one of"):
        arm_conditioning("fsf", "sometimes")


def test_the_printed_summary_has_the_identified_table(demo, capsys) -> None:
    from lbrtrack.cli.demo import _print_arm_summary

    _, s = demo
    _print_arm_summary(s)
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if line.startswith("A5")]
    assert [line.split()[1] for line in lines] == ["Jc", "bc", "Jl", "bl", "K"]
    assert all("missed" not in line for line in lines)  # every A5 figure within its goal
    assert all(line.split()[-1] == "10%" for line in lines)
