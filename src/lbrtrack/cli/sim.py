"""``lbrtrack sim friction|ripple|ramp|link``: the paper's experiments on the joint simulator.

Each writes a PNG (``-o/--output``) and, with ``--csv``, the samples (SI units, a header line); with
``--json`` it prints one summary object. The joint is ``--params`` (preset or TOML ``[joint]``)
or ``--config`` (TOML with ``[joint]`` and ``[simulation]``, see
:mod:`lbrtrack.simulation.config`); ``--ideal`` switches every non-ideality off.

- ``friction``: steady-state velocity against held torque (Fig. 4);
- ``ripple``: slow torque ramp then zero (Fig. 9), against time and motor position;
- ``ramp``: torque ramps of 2 and 5 N m/s (Fig. 10) and the error at which torque appears;
- ``link``: motor vs link position in a position-mode square-wave motion (Fig. 6).

Every commanded torque (``friction``'s ``--max-torque``, the ramps' rate x time) is checked
against A1's torque limit (exit 2 naming the option); ``link``'s square wave is checked against
A1's limits before it runs (:mod:`lbrtrack.experiments.feasibility`: exit 2 naming
``--acceleration``/``--half-period`` and the limit), and a run whose link passes A1's range or
speed or whose joint torque passes its torque limit ends with exit 1 naming the limit (the
figure and CSV are written first); so does a ``ripple`` or ``ramp`` run (the true link, the
applied command) and a ``friction`` sweep whose steady velocity passes 1.1x A1's speed
(``"faulted"`` in ``--json``, empty when clean).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from lbrtrack.cli.common import (
    add_json_argument,
    add_output_argument,
    add_params_argument,
    add_progress_argument,
    finish,
    half_period,
    positive_float,
    progress,
    run_duration,
    seed_arg,
)
from lbrtrack.control.runtime.limits import A1_LIMITS
from lbrtrack.errors import ParameterError
from lbrtrack.experiments.feasibility import VELOCITY_SLACK, beyond_limits
from lbrtrack.model.paramfile import resolve_param_file
from lbrtrack.simulation import JointSimConfig, NonIdealities, figures, load_sim_config
from lbrtrack.simulation import experiments as ex
from lbrtrack.simulation.config import sim_config_from_param_file

__all__ = [
    "register",
    "run",
]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add ``sim`` and its four experiments."""
    parser = sub.add_parser("sim", help="experiments on the joint simulator (Figs. 4, 6, 9, 10)")
    exps = parser.add_subparsers(dest="experiment", metavar="EXPERIMENT")
    exps.required = True

    def common(p: argparse.ArgumentParser, default_png: str) -> None:
        add_params_argument(p)
        p.add_argument("--config", metavar="TOML", help="[joint] + [simulation] file")
        p.add_argument("--ideal", action="store_true", help="switch every non-ideality off")
        p.add_argument("--seed", type=seed_arg, default=0, help="noise seed (default 0)")
        add_output_argument(
            p,
            default=default_png,
            metavar="PNG",
            help=f"figure path (default {default_png})",
            old=("--out",),
        )
        p.add_argument(
            "--csv", metavar="FILE", help="also write the samples beside the figure (CSV, SI units)"
        )
        add_progress_argument(p)
        add_json_argument(p)
        p.set_defaults(func=run)

    p = exps.add_parser("friction", help="steady-state velocity against torque (Fig. 4)")
    common(p, "sim_friction.png")
    p.add_argument(
        "--max-torque", type=float, default=20.0, help="largest |tau_d|, N m (default 20)"
    )
    p.add_argument("--points", type=int, default=12, help="torques per sign, count (default 12)")
    p.add_argument("--settle", type=positive_float, default=3.0, help="settling time per torque, s")

    p = exps.add_parser("ripple", help="slow torque ramp then zero (Fig. 9)")
    common(p, "sim_ripple.png")
    p.add_argument("--rate", type=float, default=4.0, help="ramp rate, N m/s (default 4)")
    p.add_argument(
        "--ramp-time", type=positive_float, default=3.5, help="ramp duration, s (default 3.5)"
    )
    p.add_argument("--total", type=positive_float, default=6.0, help="run length, s (default 6)")

    p = exps.add_parser("ramp", help="torque ramps and the stiction deadzone (Fig. 10)")
    common(p, "sim_ramp.png")
    p.add_argument(
        "--rates", type=float, nargs="+", default=[2.0, 5.0], help="ramp rates, N m/s (default 2 5)"
    )
    p.add_argument(
        "--duration", type=run_duration, default=3.0, help="ramp duration, s (default 3)"
    )

    p = exps.add_parser("link", help="motor vs link position in a motion (Fig. 6)")
    common(p, "sim_link.png")
    p.add_argument(
        "--acceleration",
        type=float,
        default=2.0,
        help="square-wave acceleration, rad/s^2 (default 2)",
    )
    p.add_argument(
        "--half-period",
        type=half_period,
        default=0.72,
        help="square-wave half-period, s (default 0.72)",
    )


def _config(args: argparse.Namespace) -> JointSimConfig:
    if args.config:
        cfg = load_sim_config(args.config)
    else:
        cfg = sim_config_from_param_file(resolve_param_file(args.params))
    if args.ideal:
        cfg = JointSimConfig(
            params=cfg.params,
            nonideal=NonIdealities.off(),
            environment=cfg.environment,
            added_inertia=cfg.added_inertia,
            dt=cfg.dt,
            substep_rate=cfg.substep_rate,
            Kp=cfg.Kp,
            position_mode=cfg.position_mode,
        )
    return cfg


def _write_csv(path: str, header: list[str], table: np.ndarray) -> None:
    try:
        np.savetxt(path, table, delimiter=",", header=",".join(header), comments="", fmt="%.9g")
    except OSError as exc:
        raise ParameterError(f"{path}: cannot write CSV ({exc.strerror})") from exc


def _check_out(path: str) -> None:
    parent = Path(path).resolve().parent
    if not parent.is_dir():
        raise ParameterError(f"-o {path}: directory {parent} does not exist")


def _check_link_wave(args: argparse.Namespace, cfg: JointSimConfig) -> None:
    """Refuse a ``sim link`` square wave beyond A1's limits (exit 2, the options named)."""
    from lbrtrack.experiments import friction_from_simulation
    from lbrtrack.experiments.feasibility import (
        InfeasibleReferenceError,
        check_feasible,
        reference_demand,
    )
    from lbrtrack.trajectories import AccelSquareWave

    wave = AccelSquareWave(args.acceleration, args.half_period, cycles=1)
    demand = reference_demand(wave, cfg.observable_params(), friction_from_simulation(cfg))
    bad = check_feasible(demand, A1_LIMITS)
    if bad is not None:
        where = f"--acceleration {args.acceleration:g} rad/s^2"
        if bad.quantity in ("position", "velocity"):
            where += f" at --half-period {args.half_period:g} s"
        raise InfeasibleReferenceError(f"{where}: {bad.text('A1')}", bad, demand, "A1")


def _check_torque(option: str, torque: float) -> None:
    """Refuse a commanded torque beyond A1's data-sheet limit (exit 2, the option named)."""
    limit = A1_LIMITS.torque
    if abs(torque) > limit:
        raise ParameterError(
            f"{option}: a command of {torque:.4g} N m beyond A1's torque limit {limit:g} N m"
        )


def run(args: argparse.Namespace) -> int:
    """Run the chosen experiment; write the PNG (and CSV); print text or JSON."""
    with progress(args, f"sim {args.experiment}"):
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    cfg = _config(args)
    _check_out(args.output)
    summary: dict[str, Any] = {"experiment": args.experiment, "figure": args.output}
    if args.experiment == "friction":
        if args.points < 1 or not args.max_torque > 0:
            raise ParameterError("--points must be >= 1 and --max-torque > 0")
        _check_torque(f"--max-torque {args.max_torque:g}", args.max_torque)
        # geometric spacing resolves the Stribeck region just above the breakaway torque
        mags = np.geomspace(args.max_torque / 15.0, args.max_torque, args.points)
        torques = np.concatenate([-mags[::-1], mags])
        curve = ex.friction_curve(cfg, torques, settle=args.settle, seed=args.seed)
        model = ex.friction_model(cfg)
        figures.plot_friction(curve, args.output, model)
        if args.csv:
            _write_csv(
                args.csv,
                ["tau_d", "velocity", "tau_J"],
                np.column_stack([curve.tau_d, curve.velocity, curve.tau_J]),
            )
        summary |= {
            "tau_d": curve.tau_d,
            "velocity": curve.velocity,
            "tau_J": curve.tau_J,
            "model": {**model.friction.as_dict(), "torque_offset": model.torque_offset},
            # at rest the model allows any torque up to the static friction: no value
            "model_tau_J": [
                float(m) if abs(v) > 1e-6 else None
                for v, m in zip(curve.velocity, model.sensed_torque(curve.velocity), strict=True)
            ],
        }
        fast = np.abs(curve.velocity) > VELOCITY_SLACK * A1_LIMITS.velocity
        beyond = (
            ["velocity-limit"] if np.any(fast) or not np.all(np.isfinite(curve.velocity)) else []
        )
        lines = [
            f"{u:8.2f} N m -> {v:8.4f} rad/s"
            for u, v in zip(curve.tau_d, curve.velocity, strict=True)
        ]
    elif args.experiment == "ripple":
        peak = args.rate * min(args.ramp_time, args.total)
        _check_torque(f"--rate {args.rate:g} N m/s for --ramp-time {args.ramp_time:g} s", peak)
        tr = ex.ripple_ramp(cfg, args.rate, args.ramp_time, args.total, seed=args.seed)
        beyond = beyond_limits(tr.t, tr["true_theta_l"], tr["tau_d_applied"], A1_LIMITS)
        figures.plot_ripple(tr, args.output)
        if args.csv:
            _write_csv(args.csv, *tr.as_table())
        during = ex.oscillation_amplitude(tr, 0.0, args.ramp_time)
        after = ex.oscillation_amplitude(tr, args.ramp_time + 0.1, args.total)
        try:
            period: float | None = ex.spatial_period(tr)
        except ParameterError:
            period = None
        summary |= {
            "amplitude_during_ramp": during,
            "amplitude_after_ramp": after,
            "spatial_period": period,
        }
        lines = [
            f"ripple amplitude during the ramp {during:.2f} N m,"
            f" from 0.1 s after it {after:.2f} N m",
            "spatial period "
            + (f"{period:.5f} rad" if period is not None else "n/a (joint did not move)"),
        ]
    elif args.experiment == "ramp":
        fastest = max(args.rates, key=abs)
        _check_torque(
            f"--rates {fastest:g} N m/s for --duration {args.duration:g} s",
            fastest * args.duration,
        )
        traces = [ex.torque_ramp(cfg, r, args.duration, seed=args.seed) for r in args.rates]
        beyond = sorted(
            {
                name
                for tr in traces
                for name in beyond_limits(tr.t, tr["true_theta_l"], tr["tau_d_applied"], A1_LIMITS)
            }
        )
        figures.plot_ramps(traces, args.rates, args.output)
        if args.csv:
            names = ["t"] + [f"{c}@{r:g}" for r in args.rates for c in ("tau_d", "tau_J")]
            cols = [traces[0].t] + [tr[c] for tr in traces for c in ("tau_d", "tau_J")]
            _write_csv(args.csv, names, np.column_stack(cols))
        errs = []
        for tr in traces:
            try:
                errs.append(ex.breakaway_error(tr))
            except ParameterError:
                errs.append(None)
        summary |= {"rates": args.rates, "breakaway_error": errs}
        lines = [
            f"ramp {r:g} N m/s: torque appears at error "
            + (f"{e:.2f} N m" if e is not None else "n/a (never)")
            for r, e in zip(args.rates, errs, strict=True)
        ]
    else:
        _check_link_wave(args, cfg)
        tr = ex.link_motion(cfg, args.acceleration, args.half_period, seed=args.seed)
        figures.plot_link(tr, cfg.params.K, args.output)
        if args.csv:
            _write_csv(args.csv, *tr.as_table())
        diff = float(np.max(np.abs(tr["theta_m"] - tr["true_theta_l"])))
        est = tr["theta_m"] - tr["tau_J"] / cfg.params.K
        est_err = float(np.max(np.abs(est - tr["delayed_theta_l"])))
        beyond = beyond_limits(tr.t, tr["true_theta_l"], tr["tau_J"], A1_LIMITS)
        summary |= {"max_motor_link_difference": diff, "max_estimate_error": est_err}
        lines = [
            f"max |theta_m - theta_l| {diff:.5f} rad;"
            f" max |theta_m - tau_J/K - theta_l| {est_err:.5f} rad"
        ]
    if args.csv:
        summary["csv"] = args.csv
    summary["faulted"] = beyond
    failures = [f"the run went beyond A1's limits: {', '.join(beyond)}"] if beyond else []

    def show(_: object) -> None:
        print("\n".join(lines))
        print(f"figure: {args.output}" + (f", samples: {args.csv}" if args.csv else ""))

    return finish(f"sim {args.experiment}", summary, failures, as_json=args.json, printer=show)
