"""``demo --arm --quick``'s PD laws and the saturation watchdog (lockstep, deterministic).

pd on the hand of seed 0 (6 s, the demo's quick length, the emulator's parameters) tripped the
watchdog at 4.0 s: at each 4 ms target tick the joint targets' velocity steps, the PD's
``Cd`` turns that into a 10-20 N m command step and the guard's 2 N m/ms slew spreads it over
5-10 cycles, on A2 and A4 in turns; counted as one run the limited cycles of all seven joints
joined up to 52 cycles. Each joint's own run stays at 10 (``docs/live.md``).
"""

from __future__ import annotations

from types import SimpleNamespace

import pytest

pytest.importorskip("pinocchio")

from lbrtrack.demo.arm import ArmDemoConfig, _session, best_torque_run


def test_pd_on_the_arm_runs_to_the_end_with_its_slew_limited_ticks(tmp_path) -> None:
    config = ArmDemoConfig(out_dir=tmp_path, seed=0, hand_s=6.0, report=False)
    run = _session(config, "pd", 0.0)
    s = run.summary
    assert s.done and s.active_s == pytest.approx(6.0, abs=2e-3)
    wd = s.watchdog
    assert wd is not None and not wd.tripped
    # the slew-limited ticks are there (a fifth of the cycles or more) ...
    assert wd.saturated_cycles > 1000
    # ... each joint's run far below the 50 ms that would mean a loop out of control
    assert wd.longest_saturation_cycles <= 15 and wd.longest_saturation_joint in ("A2", "A4")
    # no joint near its torque limit (A1/A2 320 N m, A4 176 N m): no real saturation
    assert s.peak_tau_d < 60.0
    f = run.figures()
    assert f["max_flange_m"] < 0.015 and f["rms_flange_m"] < 0.005  # the arm demo's goals


def _run(name: str, rms: float, done: bool) -> SimpleNamespace:
    return SimpleNamespace(
        name=name,
        summary=SimpleNamespace(done=done),
        figures=lambda: {"rms_flange_m": rms},
    )


def test_best_leaves_out_a_law_the_watchdog_stopped() -> None:
    runs = [
        _run("pd", 0.001, done=False),  # stopped early: its RMS covers only part of the path
        _run("fsf", 0.003, done=True),
        _run("model-based", 0.002, done=True),
        _run("position-mode", 0.0005, done=True),
    ]
    assert best_torque_run(runs).name == "model-based"  # type: ignore[arg-type, union-attr]
    assert best_torque_run([runs[0], runs[3]]) is None  # type: ignore[list-item]


def test_demo_arm_gives_each_law_its_own_feedforward_unless_asked(monkeypatch) -> None:
    """``demo`` defaults to the per-law feedforwards for A1; one feedforward passed to every law of
    ``demo --arm`` it made pd and pd-stiffness (the same PD gains) and fsf and model-based (the
    same FSF gains) one law each, with identical figures: ``--arm`` without ``--feedforward``
    runs each law with its own."""
    import lbrtrack.demo.arm as arm_demo
    from lbrtrack.cli.main import build_parser

    seen = []
    monkeypatch.setattr(
        arm_demo,
        "run_arm_demo",
        lambda config: seen.append(config) or {"controllers": {}},
    )
    monkeypatch.setattr("lbrtrack.cli.demo.finish", lambda *a, **k: 0)
    parser = build_parser(["demo"])
    for argv, expected in (
        (["demo", "--arm", "--quick"], "law"),
        (["demo", "--arm", "--quick", "--feedforward", "model"], "model"),
    ):
        args = parser.parse_args(argv)
        args.func(args)
        assert seen[-1].feedforward == expected
    assert parser.parse_args(["demo", "--quick"]).feedforward == "per-law"  # the A1 demo's
