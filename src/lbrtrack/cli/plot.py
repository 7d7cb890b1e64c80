"""``lbrtrack plot``: Bode and pole-zero figures of the joint model in the style of Fig. 7.

Columns are the environments (free space; flange clamped when ``Jl_fixed`` and ``Ke`` are
known). Rows: magnitude and phase of ``tau_d -> theta_m`` (Fig. 7a/7c), of ``tau_d -> tau_J``
(Fig. 7b/7d), and the pole-zero map of ``H_theta`` (Fig. 7e/7f). ``--closed-loop`` adds a map
of the closed-loop poles of the Sec. V controllers on the Table I plant (50 Hz filter).
The format follows the output file's suffix (``.png``, ``.svg`` or ``.pdf``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from lbrtrack.cli.analyze import paper_controllers
from lbrtrack.cli.common import add_json_argument, add_params_argument, emit_json
from lbrtrack.control.analysis import closed_loop_poles
from lbrtrack.control.gains import PAPER_DERIVATIVE_CUTOFF_HZ
from lbrtrack.model import Environment, Output, plant_polynomials, resolve_params
from lbrtrack.model.params import JointParams
from lbrtrack.recording.figure import FIGURE_FORMATS, figure_format, pyplot, save_figure

__all__ = [
    "FORMATS",
    "FREQ_RANGE_HZ",
    "bode_data",
    "output_format",
    "plot_fig7",
    "register",
    "run",
]


#: Output formats by file suffix (:data:`lbrtrack.recording.figure.FIGURE_FORMATS`).
FORMATS = FIGURE_FORMATS

#: Frequency range of the Bode plots, Hz (the paper's chirps cover about 0.5-100 Hz).
FREQ_RANGE_HZ = (0.3, 200.0)


def bode_data(
    params: JointParams, output: Output, env: Environment, freq_hz: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Magnitude (dB re 1 rad/N m or N m/N m) and unwrapped phase (deg) of Table I's H."""
    num, den = plant_polynomials(params, output, env)
    h = np.polyval(num, 2j * np.pi * freq_hz) / np.polyval(den, 2j * np.pi * freq_hz)
    return 20.0 * np.log10(np.abs(h)), np.degrees(np.unwrap(np.angle(h)))


def output_format(path: Path) -> str:
    """The figure format of ``path`` from its suffix, or :class:`ParameterError`
    (:func:`lbrtrack.recording.figure.figure_format`)."""
    return figure_format(path)


def plot_fig7(
    params: JointParams, path: str | Path, *, closed_loop: bool = False
) -> dict[str, Any]:
    """Write the Fig. 7-style figure to ``path``; return a description of what was drawn."""
    path = Path(path)
    fmt = output_format(path)
    plt = pyplot()
    envs = [Environment.FREE] + ([Environment.FIXED] if params.has_fixed else [])
    freq = np.geomspace(*FREQ_RANGE_HZ, 800)
    rows = 5 + (1 if closed_loop else 0)
    fig, axes = plt.subplots(
        rows,
        len(envs),
        figsize=(6.0 * len(envs), 2.6 * rows),
        squeeze=False,
        gridspec_kw={"height_ratios": [1, 0.7, 1, 0.7, 1.4] + ([1.4] if closed_loop else [])},
    )
    panels = []
    for col, env in enumerate(envs):
        title = "free space" if env is Environment.FREE else "flange clamped"
        for k, (out, label, unit) in enumerate(
            [(Output.THETA_M, "theta_m", "rad/N m"), (Output.TAU_J, "tau_J", "N m/N m")]
        ):
            mag, phase = bode_data(params, out, env, freq)
            ax_m, ax_p = axes[2 * k, col], axes[2 * k + 1, col]
            ax_m.semilogx(freq, mag, color="tab:red")
            ax_m.set_ylabel(f"|{label}/tau_d| dB\n({unit})")
            ax_m.set_title(f"H_{env.value},{label} ({title})")
            ax_p.semilogx(freq, phase, color="tab:red")
            ax_p.set_ylabel("phase (deg)")
            ax_p.set_xlabel("frequency (Hz)")
            for ax in (ax_m, ax_p):
                ax.grid(True, which="both", alpha=0.3)
            panels.append(f"bode H_{env.value},{label}")
        num, den = plant_polynomials(params, Output.THETA_M, env)
        ax = axes[4, col]
        poles, zeros = np.roots(den), np.roots(num)
        ax.plot(poles.real, poles.imag, "x", color="tab:blue", markersize=9, label="poles")
        ax.plot(zeros.real, zeros.imag, "o", mfc="none", color="tab:green", label="zeros")
        ax.axvline(0.0, color="k", lw=0.5)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xlabel("Re s (rad/s)")
        ax.set_ylabel("Im s (rad/s)")
        ax.set_title(f"pole-zero map H_{env.value},theta_m")
        ax.legend(loc="best", fontsize=8)
        ax.grid(True, alpha=0.3)
        panels.append(f"pzmap H_{env.value},theta_m")
    if closed_loop:
        ax = axes[5, 0]
        markers = "xo+sd^v"
        for i, (key, (_label, gains)) in enumerate(paper_controllers(params).items()):
            p = closed_loop_poles(params, gains, derivative_cutoff_hz=PAPER_DERIVATIVE_CUTOFF_HZ)
            ax.plot(p.real, p.imag, markers[i % len(markers)], mfc="none", label=key)
        ax.axvline(0.0, color="k", lw=0.5)
        ax.set_xlabel("Re s (rad/s)")
        ax.set_ylabel("Im s (rad/s)")
        ax.set_title(f"closed-loop poles, Table I plant, {PAPER_DERIVATIVE_CUTOFF_HZ:g} Hz filter")
        ax.legend(loc="best", fontsize=7)
        ax.grid(True, alpha=0.3)
        for extra in axes[5, 1:]:
            extra.set_visible(False)
        panels.append("closed-loop poles")
    fig.tight_layout()
    save_figure(fig, path, fmt)
    return {"output": str(path), "format": fmt, "panels": panels}


def run(args: argparse.Namespace) -> int:
    """Write the figure; print its path (or a JSON description)."""
    if args.log is not None:
        import math

        from lbrtrack.recording import read_log
        from lbrtrack.recording.figure import plot_log

        log = read_log(args.log, sampling_tolerance=math.inf)
        output = args.output or str(Path(args.log).with_suffix(".png"))
        info = plot_log(log, output)
        if args.json:
            emit_json(info)
        else:
            print(
                f"wrote {info['output']} ({info['format']}): {', '.join(info['panels'])};"
                f" {info['rows']} rows, {len(info['dropouts'])} drop-out(s)"
            )
        return 0
    params = resolve_params(args.params)
    info = plot_fig7(params, args.output or "lbrtrack-fig7.png", closed_loop=args.closed_loop)
    if args.json:
        emit_json(info)
    else:
        print(f"wrote {info['output']} ({info['format']}): {', '.join(info['panels'])}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``plot`` subcommand."""
    parser = sub.add_parser(
        "plot",
        help="Bode and pole-zero figures of the joint (Fig. 7 style), or a run's log at a glance",
    )
    add_params_argument(parser)
    parser.add_argument(
        "--log",
        metavar="FILE",
        help="draw this CSV or MCAP log instead: A1 link position and error (rad, mrad),"
        " commanded and measured torques (N m), session state, drop-outs shaded",
    )
    parser.add_argument(
        "-o",
        "--output",
        default=None,
        metavar="FILE",
        help="figure file, .png, .svg or .pdf (default: lbrtrack-fig7.png; with --log the"
        " log's name with .png)",
    )
    parser.add_argument(
        "--closed-loop", action="store_true", help="add the closed-loop poles of Sec. V"
    )
    add_json_argument(parser)
    parser.set_defaults(func=run)
