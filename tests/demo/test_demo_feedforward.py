"""The A1 demo's feedforward choices: one feedforward for every law, or ``per-law`` (each law
with ``experiment tracking``'s per-law defaults, the model-based law on its robust design)."""

import pytest

from lbrtrack.control.fsf import ROBUST_POLES_HZ, fsf_design
from lbrtrack.demo.pipeline import law_designs
from lbrtrack.demo.runs import DemoConfig
from lbrtrack.errors import ParameterError
from lbrtrack.experiments.lawdefaults import PER_LAW, robust_design
from lbrtrack.model.params import PAPER_A1


def _hz_zeta(p: complex) -> tuple[float, float]:
    """Natural frequency (Hz) and damping of a continuous pole given in Hz form."""
    c = complex(p)
    wn = abs(c)
    return wn, -c.real / wn if wn else 1.0


def test_per_law_takes_each_law_feedforward_from_experiment_tracking() -> None:
    config = DemoConfig(quick=True, feedforward=PER_LAW)
    assert config.law_feedforward("pd") is None  # its own (inertial, eq. 11)
    assert config.law_feedforward("pd-stiffness") is None
    assert config.law_feedforward("fsf") == "model-following"
    assert config.law_feedforward("fsf-aggressive") == "model"
    assert config.law_feedforward("model-based") == "model"
    assert config.law_feedforward("position-mode") is None
    shared = DemoConfig(quick=True, feedforward="model")
    assert {shared.law_feedforward(n) for n in ("pd", "fsf", "model-based")} == {"model"}
    assert DemoConfig(quick=True, feedforward="law").law_feedforward("fsf") is None
    # the summary (JSON) says what ran
    assert config.feedforward_summary(["pd", "fsf", "model-based", "position-mode"]) == {
        "choice": PER_LAW,
        "laws": {"pd": "own", "fsf": "model-following", "model-based": "model"},
    }


def test_per_law_runs_model_based_on_its_robust_design_placed_on_the_joint() -> None:
    """9 Hz zeta 0.5 and 112 Hz zeta 0.7 (ROBUST_POLES_HZ), its gains those of
    ``robust_design`` on the joint, stiffer than the shared design's."""
    designs = law_designs(DemoConfig(quick=True, feedforward=PER_LAW), PAPER_A1)
    assert set(designs) == {"model-based"}
    own = designs["model-based"]
    expected = robust_design(PAPER_A1)
    assert own.gains == expected.gains
    poles = sorted(own.poles_hz, key=lambda p: abs(complex(p)))
    (wn0, z0), (wn1, z1) = _hz_zeta(poles[0]), _hz_zeta(poles[-1])
    assert (wn0, z0) == (pytest.approx(9.0, rel=0.01), pytest.approx(0.5, rel=0.01))
    assert (wn1, z1) == (pytest.approx(112.0, rel=0.01), pytest.approx(0.7, rel=0.01))
    assert own.poles_hz == expected.poles_hz
    assert len(ROBUST_POLES_HZ) == 4
    shared = fsf_design(PAPER_A1, None)
    assert own.gains.Cp > 2.0 * shared.gains.Cp  # 17486 against 6538 N m/rad on A1


def test_per_law_keeps_a_design_asked_for_and_one_feedforward_keeps_the_shared_design() -> None:
    asked = DemoConfig(quick=True, feedforward=PER_LAW, poles_hz=(5.0, 5.0, 120.0, 120.0))
    assert law_designs(asked, PAPER_A1) == {}
    assert law_designs(DemoConfig(quick=True, feedforward="model"), PAPER_A1) == {}
    no_mb = DemoConfig(quick=True, feedforward=PER_LAW, controllers=("fsf", "position-mode"))
    assert law_designs(no_mb, PAPER_A1) == {}


def test_an_unknown_feedforward_is_refused_naming_the_choices() -> None:
    with pytest.raises(ParameterError, match="'feedforward' must be one of"):
        DemoConfig(quick=True, feedforward="per-joint")


def test_demo_arm_refuses_per_law_which_is_the_a1_demo_s() -> None:
    from lbrtrack.cli.main import build_parser

    parser = build_parser(["demo"])
    args = parser.parse_args(["demo", "--arm", "--quick", "--feedforward", PER_LAW])
    with pytest.raises(ParameterError, match="--feedforward per-law: the A1 demo's choice"):
        args.func(args)


def test_the_report_says_which_feedforward_and_design_each_law_ran() -> None:
    """Under per-law the report's design section no longer says fsf and model-based share the
    gains: model-based runs its own (Cp 17486 on A1 against the shared 6538 N m/rad)."""
    from types import SimpleNamespace

    from lbrtrack.demo.figures import _design_users, _law_rows
    from lbrtrack.demo.runs import DemoResult

    config = DemoConfig(quick=True, feedforward=PER_LAW)
    shared = fsf_design(PAPER_A1, None)
    own = law_designs(config, PAPER_A1)
    runs = [
        SimpleNamespace(name=n, session=SimpleNamespace(gains={"Cp": cp}))
        for n, cp in (
            ("pd", 2000.0),
            ("fsf", shared.gains.Cp),
            ("model-based", own["model-based"].gains.Cp),
        )
    ]
    runs.append(SimpleNamespace(name="position-mode", session=SimpleNamespace(gains=None)))
    result = DemoResult(
        config=config,
        identified=PAPER_A1,
        identification=None,
        fsf=shared,
        runs=runs,
        law_designs=own,
    )  # type: ignore[arg-type]
    rows = {r[0]: r for r in _law_rows(result)}
    assert set(rows) == {"pd", "fsf", "model-based"}
    assert rows["pd"][1:3] == ["own", "the PD gains"]
    assert rows["fsf"][1:3] == ["model-following", "the shared FSF design above"]
    assert rows["model-based"][1] == "model" and "its own" in rows["model-based"][2]
    assert float(rows["model-based"][3]) == pytest.approx(own["model-based"].gains.Cp, rel=1e-4)
    text = _design_users(result)
    assert text.startswith("the fsf run below uses these gains; model-based runs its own")
    result.law_designs = {}
    assert _design_users(result).startswith("the fsf and model-based runs below use")
