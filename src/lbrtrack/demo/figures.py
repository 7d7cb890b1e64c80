"""The demo report's figures (Fig. 2, 7, 8 of the paper) and tables."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from lbrtrack.core.modes import POSITION_MODE, is_position_mode
from lbrtrack.demo.report import Figure, Section, Table, write_report
from lbrtrack.demo.runs import SETTLE_S
from lbrtrack.model.friction import LinkFriction

if TYPE_CHECKING:
    from lbrtrack.demo.runs import DemoResult, HandRun

__all__ = [
    "TRACKING_COLUMNS",
    "emulated_friction",
    "plot_fig2",
    "plot_fig8",
    "run_rows",
    "tracking_table",
    "write_demo_report",
]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_fig2(result: DemoResult, path: Path) -> Path:
    """Endpoint error at the tip against the hand: position mode vs the best controller."""
    plt = _pyplot()
    r = result.config.tip_radius
    fig, (ax_path, ax_err) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    best = result.best
    ax_path.plot(best.t, best.theta_hand, "k", lw=1.0, label="hand (A1 angle)")
    shown = [best]
    if any(is_position_mode(run.name) for run in result.runs):
        shown.insert(0, result.run(POSITION_MODE))
    for run, color in zip(shown, ("tab:orange", "tab:blue")[-len(shown) :], strict=True):
        ax_path.plot(run.t, run.theta_link, color=color, lw=1.0, label=f"{run.name} link")
        ax_err.plot(run.t, 1e3 * run.endpoint_series(r), color=color, lw=1.0, label=run.name)
    ax_path.set_ylabel("A1 angle [rad]")
    ax_err.set_ylabel("tip error vs hand [mm]")
    ax_err.set_xlabel("time [s]")
    ax_path.legend(loc="best", fontsize=8)
    ax_err.legend(loc="best", fontsize=8)
    ax_path.set_title(f"Fig. 2: endpoint tracking error at the tip (r = {r:g} m)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_fig8(result: DemoResult, path: Path) -> Path:
    """Link error (true, vs the target), motor velocity and torque of every run (Fig. 8 layout,
    shared y-axes per row; :func:`lbrtrack.experiments.plot.draw_fig8`)."""
    from lbrtrack.experiments.plot import Fig8Column, draw_fig8, torque_panel

    columns = []
    for run in result.runs:
        tau_j = run.tau_J if run.tau_J is not None else np.full_like(run.tau_d, np.nan)
        torque, label = torque_panel(run.name, run.tau_d, tau_j)
        columns.append(
            Fig8Column(
                name=run.name,
                t_error=run.t,
                error=run.theta_des - run.theta_link,
                t=run.t,
                omega_m=run.omega_m,
                omega_m_des=None,
                torque=torque,
                torque_label=label,
            )
        )
    return draw_fig8(
        columns,
        path,
        "Fig. 8 layout on the hand motion: link error (true), motor velocity, torque",
    )


def emulated_friction() -> LinkFriction:
    """The emulated A1's own link friction (what the torque-step fit should find)."""
    from lbrtrack.emulator.robot import default_joint_configs

    joint = default_joint_configs()[0]
    lf = joint.nonideal.link_friction
    return lf.curve() if lf.enabled else LinkFriction.viscous_only(joint.params.bl)


def _friction_section(result: DemoResult, out: Path) -> Section:
    from lbrtrack.identification.plot import plot_friction_fit

    text = (
        "Torque steps on A1 through FRI (each level held 2 s per sign); each settled run gives"
        " one point (velocity, friction torque = measured tau_J less the inertial part), and"
        " Coulomb, viscous and the sensor offset are fitted to the moving points by least"
        " squares, the static friction bracketed by the stuck and moving runs."
    )
    fit = result.friction
    if fit is None:
        return Section("Friction (Sec. III, Fig. 4)", f"{text} Not drawn: {result.friction_note}")
    truth = emulated_friction()
    plot_friction_fit(fit, out / "friction.png", truth, "emulated joint's friction")
    c = fit.curve
    rows = [
        ["Coulomb [N m]", truth.coulomb, c.coulomb],
        ["viscous [N m s/rad]", truth.viscous, c.viscous],
        ["static [N m]", truth.static, c.static],
        ["sensor offset [N m]", "-", fit.torque_offset],
        ["RMS residual [N m]", "-", fit.rms_residual],
    ]
    return Section(
        "Friction (Sec. III, Fig. 4)",
        text,
        [Table("Link friction", ["parameter", "emulated", "fitted"], rows)],
        [Figure("Friction", "friction.png", "Fitted curve over the measured steady states.")],
    )


def _tracking_row(run: HandRun) -> list[object]:
    f = run.figures()
    stops = run.robot.describe_stops() if run.robot is not None else "-"
    commands_torque = not is_position_mode(run.name)  # the position mode sends no tau_d
    return [
        run.name,
        1e3 * f["max_endpoint_m"],
        1e3 * f["rms_endpoint_m"],
        1e3 * f["max_vs_target_m"],
        1e3 * f["band_velocity_rad_s"],
        1e3 * f["band_velocity_target_rad_s"],
        f["band_torque_Nm"] if commands_torque else "no torque command",
        f["peak_torque_Nm"] if commands_torque else "no torque command",
        1e3 * f["latency_s"],
        f["commanding_s"],
        f["dropouts"],
        stops,
        f"{f['attempts']} ({f['earlier_dropouts']} drop-outs before)" if f["attempts"] > 1 else "1",
    ]


#: Columns of the tracking table (one row per run, :func:`_tracking_row`).
TRACKING_COLUMNS = (
    "controller",
    "max tip err [mm]",
    "RMS tip err [mm]",
    "max vs target [mm]",
    "band motor vel [mrad/s]",
    "band target vel [mrad/s]",
    "band tau_d [N m]",
    "peak tau_d [N m]",
    "latency [ms]",
    "commanding [s]",
    "drop-outs",
    "safety stops",
    "runs",
)


def tracking_table(result: DemoResult) -> Table:
    """The table of figures of every hand run; drop-outs and safety stops as the robot (the
    emulator's statistics) recorded them."""
    return Table(
        "Tracking figures",
        list(TRACKING_COLUMNS),
        [_tracking_row(run) for run in result.runs],
        f"Best torque-mode controller: {result.best.name}. Drop-outs and safety stops are the"
        " robot's own record (the emulator's statistics): a drop-out is the robot leaving"
        " COMMANDING_ACTIVE while the client ran (a safety stop when the connection quality"
        " fell or commands stopped coming, e.g. late replies on a loaded machine); a safety"
        " stop after the client's last cycle is the robot noticing the client had ended. A run"
        " that dropped out is re-armed and run again (up to three runs, as an operator would),"
        " and the figures are the last run's.",
    )


def run_rows(result: DemoResult) -> list[list[str]]:
    """The run table: provenance, machine, real-time scheduling, emulator mode."""
    from lbrtrack.demo.provenance import collect_run_info

    info = result.info or collect_run_info(result.config.seed, None)
    mode = "lockstep (quick)" if result.config.quick else "real time, 1 kHz wall clock"
    return [*info.rows(result.realtime_summary()), ["emulator clock", mode]]


def _ripple_sections(result: DemoResult) -> list[Section]:
    """The ripple section (``lbrtrack.demo.ripple``) if the demo ran that step."""
    if result.ripple is None:
        return []
    from lbrtrack.demo.ripple import ripple_section

    return [ripple_section(result.ripple)]


def _add_friction_section(result: DemoResult, sections: list[Section]) -> None:
    """Insert the friction and ripple section after the identification section."""
    from lbrtrack.demo.friction_report import friction_section
    from lbrtrack.emulator import default_joint_configs

    section = friction_section(result.identification, default_joint_configs()[0])
    if section is not None:
        titles = [s.title for s in sections]
        at = (
            titles.index("Identification (Sec. IV)") + 1
            if "Identification (Sec. IV)" in titles
            else 1
        )
        sections.insert(at, section)


def write_demo_report(result: DemoResult) -> Path:
    """Draw the figures and write ``index.html`` into the demo's output folder."""
    from lbrtrack.identification.plot import plot_identification

    out = result.config.out_dir
    plot_fig2(result, out / "fig2-endpoint.png")
    plot_identification(result.identification, out / "fig7-identification.png")
    plot_fig8(result, out / "fig8-comparison.png")
    friction = _friction_section(result, out)
    truth = result.identification_truth()
    ident = result.identified.to_dict()
    ci = result.identification.fit.estimates
    id_rows = []
    for key in ("Jc", "bc", "Jl", "bl", "K"):
        est = ci.get(key)
        lo, hi = (est.low, est.high) if est is not None else (float("nan"), float("nan"))
        id_rows.append([key, truth[key], ident[key], lo, hi, 100.0 * (ident[key] / truth[key] - 1)])
    g = result.fsf.gains
    design_rows = [[name, value] for name, value in g.as_dict().items()]
    from lbrtrack.control.fsf import design_summary

    loop = design_summary(result.fsf).get("sampled_loop") or {}
    margin_rows = [
        ["gain margin [dB]", loop.get("gain_margin_db", float("nan"))],
        ["phase margin [deg]", loop.get("phase_margin_deg", float("nan"))],
        ["delay margin [samples]", loop.get("delay_margin_samples", float("nan"))],
        ["sensitivity peak", loop.get("sensitivity_peak", float("nan"))],
    ]
    pole_rows = [[p["hz"], p["zeta"]] for p in loop.get("sampled_poles_hz", [])]
    lo, hi = result.config.band_hz
    mode = "lockstep (quick)" if result.config.quick else "real time, 1 kHz wall clock"
    sections = [
        Section(
            "Run",
            "Where this report came from; the files it was made from are linked at the end.",
            [
                Table("Run", ["item", "value"], run_rows(result)),
                Table(
                    "Wall time per step [s]",
                    ["step", "seconds"],
                    [[k, v] for k, v in result.timings.items()],
                ),
            ],
        ),
        Section(
            "Identification (Sec. IV)",
            "A periodic exponential chirp (0.5-50 Hz) on A1 through FRI in torque mode; the"
            " parameters are fitted to the H1 responses of tau_d -> theta_m and tau_d -> tau_J"
            " (the emulated joint is the paper's A1 with ripple, stiction, friction, slew limit"
            " and sensor effects, so the 'emulated' column is what the fit should find).",
            [
                Table(
                    "Identified parameters",
                    ["parameter", "emulated", "identified", "95% low", "95% high", "err %"],
                    id_rows,
                    "With friction on, bl is the link's viscous slope, compared with the emulated"
                    " link's (Table I's bl is that curve's secant); see the friction section.",
                )
            ],
            [
                Figure(
                    "Fig. 7",
                    "fig7-identification.png",
                    "Measured and fitted responses, coherence, poles and zeros.",
                )
            ],
        ),
        friction,
        Section(
            "Full-state-feedback design (Sec. V.C)",
            f"Design {result.fsf.name.value}: poles {list(result.fsf.poles_hz)} Hz placed on the"
            " identified Table I plant"
            + (
                " with ideal derivatives"
                if result.fsf.derivative_cutoff_hz is None
                else f" accounting for the {result.fsf.derivative_cutoff_hz:g} Hz derivative"
                " filters"
                + (
                    ", in z on the 1 kHz loop with one sample of delay"
                    if result.fsf.name.value in ("sampled", "lqr")
                    else ""
                )
            )
            + f" (docs/design.md); {_design_users(result)}. The"
            " sampled loop (1 kHz, one sample of delay, 50 Hz filters) broken at the torque"
            " command has the margins and poles below.",
            [
                Table("FSF gains (eq. 14)", ["gain", "value"], design_rows),
                Table(
                    f"Feedforward and design per law (--feedforward {result.config.feedforward})",
                    ["law", "feedforward", "design", "Cp [N m/rad]"],
                    _law_rows(result),
                ),
                Table("Sampled-loop margins", ["margin", "value"], margin_rows),
                Table("Sampled-loop poles", ["Hz", "damping"], pole_rows),
            ],
        ),
        Section(
            "Following the hand",
            f"Synthetic hand (reaches, pauses, 8-12 Hz tremor) seen by an optical tracker with"
            f" {1e3 * result.config.tracker_latency:g} ms latency, conditioned and predicted,"
            f" then followed by each controller through FRI ({mode}). Tip radius"
            f" {result.config.tip_radius:g} m. Endpoint error is the chord between the hand's"
            f" A1 angle and the true link angle at the tip, from {SETTLE_S:g} s to the end of"
            f" the hand's motion (while the tracker sees it); the conditioner predicts the"
            f" tracker's whole latency away (its network transit, which the timestamps cannot"
            f" show, given as a calibration) and estimates the tremor beside the voluntary"
            f" motion; latency is the delay of the link"
            f" behind the hand (least-squares time shift; negative: the link runs slightly ahead,"
            f" where prediction and feedforward overshoot the tracker latency)."
            f" Band: {lo:g}-{hi:g} Hz RMS of the true"
            f" motor velocity, beside the same band of the target's own velocity (the floor the"
            f" arm must follow: tracker frame steps and prediction).",
            [tracking_table(result)],
            [
                Figure("Fig. 2", "fig2-endpoint.png", "Position mode against the best."),
                Figure("Fig. 8", "fig8-comparison.png", "Every controller on the hand motion."),
            ],
        ),
        *_ripple_sections(result),
    ]
    _add_friction_section(result, sections)
    return write_report(
        out,
        "lbrtrack demo: interactive tracking on the emulated LBR iiwa",
        "Everything below was measured in this run on the built-in emulator, which speaks the"
        " FRI wire protocol over UDP on 127.0.0.1 and simulates the series-elastic joints.",
        sections,
    )


def _design_users(result: DemoResult) -> str:
    """Which runs use the shared design's gains, and which their own (the per-law defaults)."""
    shared = [n for n in ("fsf", "model-based") if n not in result.law_designs]
    text = (
        f"the {' and '.join(shared)} run{'s' if len(shared) > 1 else ''} below"
        f" use{'' if len(shared) > 1 else 's'} these gains"
        if shared
        else "no run below uses these gains"
    )
    for name, d in result.law_designs.items():
        text += (
            f"; {name} runs its own design {d.name.value} at"
            f" {[complex(p) for p in d.poles_hz]} Hz (Cp {d.gains.Cp:.5g} N m/rad)"
        )
    return text


def _law_rows(result: DemoResult) -> list[list[str]]:
    """One row per torque-mode run: its feedforward and the design it ran."""
    rows = []
    for run in result.runs:
        if is_position_mode(run.name):
            continue
        own = result.law_designs.get(run.name)
        if own is not None:
            design = f"its own ({own.name.value}, robust)"
        elif run.name in ("fsf", "model-based"):
            design = "the shared FSF design above"
        elif run.name == "fsf-aggressive":
            design = "its own aggressive FSF design"
        else:
            design = "the PD gains"
        cp = (run.session.gains or {}).get("Cp")
        ff = result.config.law_feedforward(run.name) or "own"
        rows.append([run.name, ff, design, "" if cp is None else f"{float(cp):.5g}"])
    return rows
