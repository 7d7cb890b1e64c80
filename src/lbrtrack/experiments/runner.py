"""The tracking experiment of Sec. V: each controller on the simulated joint, one trajectory.

For every controller the simulator (:mod:`lbrtrack.simulation`, non-idealities as configured)
is reset at the trajectory's start, and each 1 kHz cycle does

    ref   <- trajectory at t            (in place)
    tau_d <- controller.step(state, t, sim.theta_m, sim.tau_J, ref)   (sensed signals)
    sim.step(tau_d)

``position-mode`` instead sends theta_l,des as the motor-position command to the simulator's
built-in position mode (interpolator + stiff loop), as a user of FRI's position mode would.
The link error is measured externally (:class:`~.tracker.OpticalTracker` on the true link angle).

Each run also says how it ended (:attr:`TrackingRun.outcome`, empty when clean): the
controller's latched fault bits by name (:func:`~lbrtrack.control.runtime.limits.describe_fault`),
the saturation watchdog's reason as the robot path would have tripped it
(:mod:`lbrtrack.control.runtime.watchdog`, observed only: the run goes on so that it can be
measured), and what went beyond the joint's physical limits
(:func:`~.feasibility.beyond_limits`: a command past the joint's torque limit, the true link
past its range or speed). A sweep that expects faults (recovery maps, robustness) reads them
as data; the ``experiment`` command makes them its outcome.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from lbrtrack.control.runtime.controller import TrackingController
from lbrtrack.control.runtime.factory import CONTROLLER_NAMES, make_controller
from lbrtrack.control.runtime.limits import A1_LIMITS, JointLimits, describe_fault
from lbrtrack.control.runtime.settings import ControllerSettings
from lbrtrack.control.runtime.watchdog import DEFAULT_WATCHDOG, WatchdogReason, WatchdogState, watch
from lbrtrack.core.modes import POSITION_MODE, is_position_mode
from lbrtrack.core.reference import Reference
from lbrtrack.errors import ParameterError
from lbrtrack.experiments.feasibility import beyond_limits
from lbrtrack.experiments.metrics import DEFAULT_BAND_HZ, TrackingMetrics, tracking_metrics
from lbrtrack.experiments.tracker import OpticalTracker
from lbrtrack.model.friction import LinkFriction
from lbrtrack.simulation import JointSimConfig, JointSimulator
from lbrtrack.simulation.disturbance import NO_PUSHES, PushSchedule
from lbrtrack.trajectories import AccelSquareWave, Trajectory

__all__ = [
    "EXPERIMENT_CONTROLLERS",
    "TrackingResult",
    "TrackingRun",
    "friction_from_simulation",
    "run_controller",
    "run_tracking",
]


#: Every name :func:`run_tracking` accepts, in report order.
EXPERIMENT_CONTROLLERS = (*CONTROLLER_NAMES, POSITION_MODE)


def friction_from_simulation(config: JointSimConfig, smoothing: float = 0.01) -> LinkFriction:
    """The link-friction feedforward model matching the simulator's nonlinear friction.

    Stands in for the identified friction (:mod:`lbrtrack.identification.friction`) when the
    controllers run on the simulator: the same Stribeck/Coulomb/viscous curve, regularised over
    ``smoothing`` rad/s; with the simulator's nonlinear friction off, the linear ``bl``.
    """
    lf = config.nonideal.link_friction
    if not lf.enabled:
        return LinkFriction.viscous_only(config.params.bl)
    return lf.curve(smoothing)


@dataclass(frozen=True)
class TrackingRun:
    """One controller's run: sampled signals (1 per cycle), tracker frames and metrics."""

    name: str
    t: np.ndarray
    theta_l_des: np.ndarray
    theta_l_true: np.ndarray
    theta_l_est: np.ndarray
    theta_m: np.ndarray
    tau_J: np.ndarray
    omega_m: np.ndarray
    omega_m_des: np.ndarray
    tau_d: np.ndarray
    t_frames: np.ndarray
    error_frames: np.ndarray
    metrics: TrackingMetrics
    description: dict[str, object] = field(default_factory=dict)
    outcome: tuple[str, ...] = ()
    watchdog: dict[str, object] = field(default_factory=dict)

    @property
    def faulted(self) -> bool:
        """Whether the run latched a fault, tripped the watchdog or passed a physical limit."""
        return bool(self.outcome)

    def log_columns(self) -> dict[str, np.ndarray]:
        """Columns for :func:`lbrtrack.recording.write_log` (project CSV format)."""
        return {
            "t": self.t,
            "tau_d": self.tau_d,
            "theta_m": self.theta_m,
            "tau_J": self.tau_J,
            "theta_l_des": self.theta_l_des,
            "theta_l_true": self.theta_l_true,
            "theta_l_est": self.theta_l_est,
            "omega_m_true": self.omega_m,
            "omega_m_des": self.omega_m_des,
        }


@dataclass(frozen=True)
class TrackingResult:
    """All runs of one experiment, in the order requested."""

    runs: list[TrackingRun]
    trajectory: dict[str, object]
    band_hz: tuple[float, float]
    tracker: OpticalTracker

    def run(self, name: str) -> TrackingRun:
        """The run of controller ``name``."""
        for r in self.runs:
            if r.name == name:
                return r
        raise KeyError(name)

    def faulted_runs(self) -> dict[str, tuple[str, ...]]:
        """Controller name -> the outcome of each run that did not end clean (module doc)."""
        return {r.name: r.outcome for r in self.runs if r.outcome}

    def summary(self) -> dict[str, object]:
        """JSON-friendly summary: trajectory, band, tracker and per-controller metrics (with
        ``outcome``: the names of what went wrong, empty when clean, and ``watchdog``)."""
        return {
            "trajectory": self.trajectory,
            "band_hz": list(self.band_hz),
            "tracker": {
                "frame_rate_hz": self.tracker.frame_rate_hz,
                "latency": self.tracker.latency,
                "noise_std": self.tracker.noise_std,
            },
            "controllers": {
                r.name: {
                    **r.metrics.as_dict(),
                    "outcome": list(r.outcome),
                    "watchdog": r.watchdog,
                    "description": r.description,
                }
                for r in self.runs
            },
            "faulted": {name: list(o) for name, o in self.faulted_runs().items()},
        }


def run_controller(
    controller: TrackingController | str,
    trajectory: Trajectory,
    config: JointSimConfig,
    *,
    seed: int = 0,
    tracker: OpticalTracker | None = None,
    settle: float = 0.5,
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ,
    pushes: PushSchedule = NO_PUSHES,
    limits: JointLimits | None = None,
) -> TrackingRun:
    """Run one controller (or ``"position-mode"``) on a fresh simulator; see the module doc.
    ``pushes``: external link torques on A1 (:mod:`lbrtrack.simulation.disturbance`);
    ``limits``: the joint's physical limits the outcome is judged against (default: the
    controller's own, A1's for the position mode)."""
    tracker = tracker or OpticalTracker()
    dt = config.dt
    n = round((trajectory.duration + settle) / dt) + 1
    sim = JointSimulator(config, seed=seed)
    ref = Reference()
    trajectory.sample(0.0, ref)
    sim.reset(theta=ref.pos)
    posmode = isinstance(controller, str) and is_position_mode(controller)
    if not posmode and not isinstance(controller, TrackingController):
        raise ParameterError(f"unknown controller {controller!r}")
    state = None if posmode else controller.new_state()
    if limits is None:
        limits = A1_LIMITS if posmode else controller.limits
    wd = WatchdogState()
    cols = np.zeros((10, n))
    for k in range(n):
        t = k * dt
        trajectory.sample(t, ref)
        theta_m = sim.theta_m
        tau_J = sim.tau_J
        row = cols[:, k]
        row[0] = t
        row[1] = ref.pos
        row[2] = sim.true_theta_l
        row[4] = theta_m
        row[5] = tau_J
        row[6] = sim.true_omega_m
        ext = pushes.torque(t) if pushes else 0.0
        if posmode:
            sim.step_position(ref.pos, ext)
            row[3] = theta_m - tau_J / config.params.K
            row[7] = ref.vel
            row[8] = sim.tau_d_applied
        else:
            tau = controller.step(state, t, theta_m, tau_J, ref)
            sim.step(tau, ext)
            error = ref.pos - state.theta_l_est
            watch(DEFAULT_WATCHDOG, wd, t, state.saturated, error, state.fault)
            row[3] = state.theta_l_est
            row[7] = state.omega_m_des
            row[8] = tau
            row[9] = state.ripple_ff
    t_arr = cols[0]
    t_cap, _, measured = tracker.measure(t_arr, cols[2], seed=seed + 1)
    error = np.interp(t_cap, t_arr, cols[1]) - measured
    start = getattr(trajectory, "start", 0.0)
    corners = trajectory.corner_times() if isinstance(trajectory, AccelSquareWave) else None
    metrics = tracking_metrics(
        t=t_arr,
        tau_d=cols[8],
        omega_m=cols[6],
        omega_m_des=cols[7],
        t_frames=t_cap,
        error_frames=error,
        motion=(start, trajectory.duration + settle),
        corners=corners,
        band_hz=band_hz,
        faults=0 if state is None else state.fault,
        ripple_feedforward=cols[9],
    )
    name = POSITION_MODE if posmode else controller.name
    outcome = describe_fault(0 if state is None else state.fault)
    if wd.reason and wd.reason != WatchdogReason.FAULT:  # a fault is named by its bits
        outcome.append(f"watchdog-{WatchdogReason(wd.reason).label}")
    outcome.extend(beyond_limits(cols[0], cols[2], cols[8], limits))
    desc = {"name": POSITION_MODE} if posmode else controller.describe()
    if state is not None and controller.feedforward == "model-following":
        # cycles in which the torque or torque-rate limit cut the internal joint's command
        desc["feedforward_limited_cycles"] = state.ff_limited
    return TrackingRun(
        name=name,
        t=t_arr,
        theta_l_des=cols[1],
        theta_l_true=cols[2],
        theta_l_est=cols[3],
        theta_m=cols[4],
        tau_J=cols[5],
        omega_m=cols[6],
        omega_m_des=cols[7],
        tau_d=cols[8],
        t_frames=t_cap,
        error_frames=error,
        metrics=metrics,
        description=desc,
        outcome=tuple(outcome),
        watchdog={} if state is None else wd.summary(),
    )


def run_tracking(
    names: Sequence[str],
    trajectory: Trajectory,
    config: JointSimConfig,
    *,
    seed: int = 0,
    tracker: OpticalTracker | None = None,
    settle: float = 0.5,
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ,
    friction: LinkFriction | None = None,
    pushes: PushSchedule = NO_PUSHES,
    law_options: Mapping[str, Mapping[str, object]] | None = None,
    limits: JointLimits | None = None,
    **controller_options: object,
) -> TrackingResult:
    """Run every controller in ``names`` (see :data:`EXPERIMENT_CONTROLLERS`) on ``trajectory``.

    Controllers are built by :func:`~lbrtrack.control.runtime.factory.make_controller` for the
    simulated joint's observable parameters; ``friction`` (default
    :func:`friction_from_simulation`) feeds the model-based controller, which also knows the
    simulated sensor delay (FRI's latency is measurable); ``controller_options``
    (fields of :class:`~lbrtrack.control.runtime.ControllerSettings`) go to
    ``make_controller``; ``law_options`` maps a controller name to further fields for that
    law alone (applied after ``controller_options``: :func:`~.lawdefaults.tracking_law_options`,
    ``experiment tracking``'s per-law defaults); ``pushes`` act on A1's link in every run
    (:mod:`lbrtrack.simulation.disturbance`); ``limits``: the joint's limits (default A1's,
    ``IIWA14_LIMITS[0]``), which the controllers enforce and every run's outcome is judged
    against. Every run uses the same simulator seed.
    """
    unknown = [n for n in names if n not in EXPERIMENT_CONTROLLERS]
    if unknown:
        raise ParameterError(
            f"unknown controller(s) {unknown}; expected some of {list(EXPERIMENT_CONTROLLERS)}"
        )
    if not names:
        raise ParameterError("no controllers requested")
    tracker = tracker or OpticalTracker()
    params = config.observable_params()
    fr = friction if friction is not None else friction_from_simulation(config)
    sensors = config.nonideal.sensors
    delay = sensors.delay_samples if sensors.enabled else 0
    settings = ControllerSettings(
        dt=config.dt,
        friction=fr,
        measurement_delay=delay,
        limits=A1_LIMITS if limits is None else limits,
    ).updated(controller_options)
    per_law = dict(law_options or {})
    stray = sorted(set(per_law) - set(CONTROLLER_NAMES))
    if stray:
        raise ParameterError(
            f"law_options: unknown controller(s) {stray}; expected some of {list(CONTROLLER_NAMES)}"
        )
    runs = []
    for name in names:
        ctrl: TrackingController | str = (
            POSITION_MODE
            if is_position_mode(name)
            else make_controller(name, params, settings.updated(per_law.get(name)))
        )
        runs.append(
            run_controller(
                ctrl,
                trajectory,
                config,
                seed=seed,
                tracker=tracker,
                settle=settle,
                band_hz=band_hz,
                pushes=pushes,
                limits=settings.limits,
            )
        )
    return TrackingResult(
        runs=runs, trajectory=trajectory.describe(), band_hz=tuple(band_hz), tracker=tracker
    )
