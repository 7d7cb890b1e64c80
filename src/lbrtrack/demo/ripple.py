"""The demo's ripple step: identify the gearing ripple through FRI, show what cancelling it does.

A constant-torque ramp (``+-4``, ``+-8`` N m, 1.5 s each: A1 runs at about 0.2 and 0.4 rad/s)
is played on A1 through FRI in torque mode, exactly as ``lbrtrack excite steps --robot`` does;
:func:`lbrtrack.identification.ripple.identify_ripple` fits the harmonics with the joint the demo
identified, and the model is checked against the demo's own FSF hand log
(:func:`~lbrtrack.identification.ripple.validate_ripple`). The comparison with and without the
feedforward runs on the simulated joint (the emulator's A1) on the Fig. 8 wave; the fsf hand run is
repeated through FRI with the feedforward (:func:`hand_comparison`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from lbrtrack.identification.ripple import RippleFit
from lbrtrack.model.params import JointParams

__all__ = [
    "COMPARED",
    "RAMP_HOLD_S",
    "RAMP_LEVELS",
    "RippleDemo",
    "check_against_log",
    "hand_comparison",
    "hand_row",
    "identify_ripple_through_fri",
    "ripple_section",
]


#: Torque holds of the ramp (N m) and their length (s).
RAMP_LEVELS = (4.0, 8.0)
RAMP_HOLD_S = 1.5
#: Controllers of the comparison.
COMPARED = ("pd", "fsf", "fsf-aggressive")


@dataclass(frozen=True)
class RippleDemo:
    """What the ripple step measured: the fit, its check, the comparison rows (SI units)."""

    fit: RippleFit
    samples: int
    rows: list[dict[str, Any]] = field(default_factory=list)
    validation: tuple[float, ...] | None = None
    #: fsf following the hand through FRI without and with the feedforward (:func:`hand_row`)
    hand: list[dict[str, Any]] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        return {
            "fit": self.fit.as_dict(),
            "ramp_samples": self.samples,
            "comparison": self.rows,
            "validation_reduction": None if self.validation is None else list(self.validation),
            "hand": self.hand,
        }


def hand_row(run: Any) -> dict[str, Any]:
    """One hand run (:class:`lbrtrack.demo.runs.HandRun`) as a comparison row (SI units):
    compensation, tip error max/RMS (m), band motor velocity (rad/s), band and peak tau_d
    (N m; with the feedforward the band command carries the cancelling torque)."""
    return {
        "run": run.name,
        "compensation": run.session.a1.ripple_compensation if run.session.a1 else "none",
        "max_endpoint_m": run.endpoint.max,
        "rms_endpoint_m": run.endpoint.rms,
        "band_velocity_rad_s": run.band_velocity,
        "band_torque_Nm": run.band_torque,
        "peak_torque_Nm": run.peak_torque,
        "dropouts": run.dropouts,
    }


def hand_comparison(demo: RippleDemo, plain: Any, compensated: Any) -> RippleDemo:
    """``demo`` with the live hand comparison of ``plain`` and ``compensated`` fsf runs."""
    from dataclasses import replace

    return replace(demo, hand=[hand_row(plain), hand_row(compensated)])


def identify_ripple_through_fri(config: Any, params: JointParams) -> RippleDemo:
    """Play the ramp through FRI (the demo's emulated robot), fit it, compare on the simulator."""
    from lbrtrack.demo.runs import robot
    from lbrtrack.experiments.ripple_compensation import compensation_rows
    from lbrtrack.identification.excitation import SafetyBounds, TorqueSteps
    from lbrtrack.identification.ripple import identify_ripple
    from lbrtrack.live.session import run_excitation_session
    from lbrtrack.recording import write_log
    from lbrtrack.simulation import JointSimConfig

    steps = TorqueSteps(levels=RAMP_LEVELS, hold=RAMP_HOLD_S, rest=0.5)
    with robot(config, "ripple-ramp") as (link, _):
        log = run_excitation_session(
            steps.signal(1e-3),
            link=link,
            bounds=SafetyBounds(max_position=2.0),
            loop=None,
            metadata={"source": "lbrtrack demo", "excitation": "constant-torque ramp (ripple)"},
            handle_sigint=False,
        )
    log = write_log(config.out_dir / "ripple-ramp.csv", log.columns, dict(log.metadata))
    fit = identify_ripple(log, params)
    _add_to_parameter_file(config.out_dir / "identified.toml", fit)
    rows = compensation_rows(
        COMPARED, JointSimConfig(), fit.model, modes=("none", "feedforward"), seed=config.seed
    )
    return RippleDemo(fit=fit, samples=len(log), rows=rows)


def _add_to_parameter_file(path: Any, fit: RippleFit) -> None:
    """Write the ``[ripple]`` table into the demo's parameter file (other tables kept)."""
    import tomllib

    from lbrtrack.model.paramfile import read_param_file, write_param_file

    if not path.is_file():
        return
    raw = tomllib.loads(path.read_text(encoding="utf-8"))
    tables = {k: v for k, v in raw.items() if k not in ("joint", "ripple")}
    tables["ripple"] = fit.as_table()
    write_param_file(path, read_param_file(path).joint, tables)


def check_against_log(demo: RippleDemo, log_path: Any, params: JointParams) -> RippleDemo:
    """``demo`` with the model checked against a tracking log of the same joint (a CSV)."""
    from dataclasses import replace

    from lbrtrack.errors import LbrtrackError
    from lbrtrack.identification.ripple import validate_ripple
    from lbrtrack.recording import read_log

    try:
        log = read_log(log_path, sampling_tolerance=float("inf"))
        check = validate_ripple(demo.fit.model, log, params)
    except (LbrtrackError, OSError):
        return demo
    return replace(demo, validation=check.reduction)


def ripple_section(demo: RippleDemo) -> Any:
    """The report's section on the ripple (a :class:`lbrtrack.demo.report.Section`)."""
    from lbrtrack.demo.report import Section, Table

    fit = demo.fit
    m = fit.model
    harmonic_rows = [
        [h, a, da, p, dp]
        for h, a, da, p, dp in zip(
            m.harmonics,
            m.amplitude,
            fit.amplitude_interval,
            m.phase,
            fit.phase_interval,
            strict=True,
        )
    ]
    rows = [
        [
            r["controller"],
            r["compensation"],
            1e3 * r["max_error"],
            1e3 * r["velocity_oscillation"],
            r["torque_ripple"],
            r["feedback_ripple"],
        ]
        for r in demo.rows
    ]
    check = (
        ""
        if demo.validation is None
        else " Checked against the fsf hand log: each harmonic removes "
        + ", ".join(f"{100 * v:.1f} %" for v in demo.validation)
        + " of that log's residual variance (negative: the harmonic would add ripple)."
    )
    tables = [
        Table(
            "Identified ripple (95 % intervals)",
            ["harmonic", "amplitude [N m]", "+-", "phase [rad]", "+-"],
            harmonic_rows,
        ),
        Table(
            "Ripple compensation on the simulated joint (15-32 Hz band)",
            [
                "controller",
                "compensation",
                "max link err [mrad]",
                "band motor vel [mrad/s]",
                "band tau_d [N m]",
                "feedback ripple [N m]",
            ],
            rows,
        ),
    ]
    if demo.hand:
        tables.append(
            Table(
                "fsf following the hand through FRI (15-32 Hz band; band tau_d includes the"
                " cancelling torque)",
                [
                    "run",
                    "compensation",
                    "max tip err [mm]",
                    "RMS tip err [mm]",
                    "band motor vel [mrad/s]",
                    "band tau_d [N m]",
                    "peak tau_d [N m]",
                ],
                [
                    [
                        r["run"],
                        r["compensation"],
                        1e3 * r["max_endpoint_m"],
                        1e3 * r["rms_endpoint_m"],
                        1e3 * r["band_velocity_rad_s"],
                        r["band_torque_Nm"],
                        r["peak_torque_Nm"],
                    ]
                    for r in demo.hand
                ],
            )
        )
    return Section(
        "Gearing ripple: identified through FRI, cancelled in the 1 kHz loop",
        f"Constant-torque holds ({', '.join(f'+-{v:g}' for v in RAMP_LEVELS)} N m,"
        f" {RAMP_HOLD_S:g} s each, {demo.samples} samples) on A1 through FRI in torque mode; the"
        " residual of the identified joint's motor equation (eq. 6) is regressed on harmonics of"
        f" the motor position (period {m.period:.6g} rad, delay {fit.delay_samples} sample)."
        " The emulated ripple is 9 N m behind the hidden torque loop (Kp = 4), i.e. 1.8 N m"
        f" referred to tau_d, phase 0. Load dependence: {fit.load_coefficient:+.2g} +-"
        f" {fit.load_interval:.2g} per N m ({'significant' if fit.load_dependent else 'none'})."
        + check
        + " The comparison runs each controller on the simulated joint on the Fig. 8 wave"
        " without and with the position-indexed feedforward (docs/controllers.md); 'feedback"
        " ripple' is the band command without the cancelling torque."
        + (
            " The fsf hand run is then repeated through FRI with the identified model as the"
            " feedforward in the 1 kHz loop."
            if demo.hand
            else ""
        ),
        tables,
    )
