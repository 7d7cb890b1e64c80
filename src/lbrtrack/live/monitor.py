"""The first contact with a robot: a session that only watches (docs/real-robot.md, section 3).

:class:`MonitorClient` never commands motion: in every state it sends the session's safe
default (torque mode: the measured position and zero torque; position mode: the interpolator's
position), and records the session states it saw and the range of every joint's measured
position and torque, and the mean and peak of the robot's external-torque estimate.
:func:`run_monitor_session` runs it for a number of cycles.

**Load-data check** (:func:`rest_torque_check`): in torque mode the robot adds its gravity
compensation, computed from the configured load data of the tool, to the client's torque. When
the load data is wrong, the compensation is off by a constant torque per joint and a zero
command no longer holds the arm: it drifts. The robot's external-torque estimate shows that
error directly: at rest, with nothing touching the arm, it is the model error and must be near
zero. The check fails when a joint's mean external torque exceeds ``limit`` (N m), and passes
when none does and the arm did not move during the session.

**Torque-sign check** (:func:`torque_sign_check`): at rest the springs hold the links against
gravity, so with ``tau_J = K (theta_m - theta_l)`` (docs/conventions.md) the measured torque of
every joint gravity loads equals the robot model's gravity torque ``g(q)`` at the measured pose
(pinocchio, :class:`lbrtrack.model.rigid.ArmDynamics`). A measured torque of the opposite sign
on those joints is a wrong ``--torque-sign`` (or a controller reporting the other convention):
the check fails naming the joints. It needs a pose in which gravity loads a joint (A2, A4 or A6
bent; in the upright pose nothing carries weight and the check is skipped).
"""

from __future__ import annotations

from typing import Any

from lbrtrack.fri.client import LBRClient, RobotCommand, RobotState
from lbrtrack.fri.schema import NUMBER_OF_JOINTS, SessionState
from lbrtrack.live.link import LinkSettings, open_link

__all__ = [
    "AT_REST_RANGE_RAD",
    "GRAVITY_LOADED_NM",
    "REST_TORQUE_LIMIT_NM",
    "MonitorClient",
    "monitor_duration_s",
    "rest_torque_check",
    "run_monitor_session",
    "torque_sign_check",
]


_N = NUMBER_OF_JOINTS


class MonitorClient(LBRClient):
    """Records what the robot reports; commands only the hold default (allocation-free)."""

    def __init__(self) -> None:
        self.cycles = 0
        self.states: list[str] = []
        self.theta_min = [float("inf")] * _N
        self.theta_max = [float("-inf")] * _N
        self.tau_min = [float("inf")] * _N
        self.tau_max = [float("-inf")] * _N
        self.last_theta = [0.0] * _N
        self.last_tau = [0.0] * _N
        self.tau_sum = [0.0] * _N
        self.ext_samples = 0
        self.ext_sum = [0.0] * _N
        self.ext_peak = [0.0] * _N
        self.send_period_s = 1e-3

    def on_state_change(self, old: SessionState, new: SessionState, state: RobotState) -> None:
        self.states.append(SessionState(new).name)

    def _record(self, state: RobotState) -> None:
        self.cycles += 1
        self.send_period_s = state.send_period_s
        th, ta = state.theta_m, state.tau_J
        for i in range(_N):
            q, t = th[i], ta[i]
            if q < self.theta_min[i]:
                self.theta_min[i] = q
            if q > self.theta_max[i]:
                self.theta_max[i] = q
            if t < self.tau_min[i]:
                self.tau_min[i] = t
            if t > self.tau_max[i]:
                self.tau_max[i] = t
            self.last_theta[i] = q
            self.last_tau[i] = t
            self.tau_sum[i] += t
        ext = state.external_torque
        if ext is not None:
            self.ext_samples += 1
            for i in range(_N):
                e = ext[i]
                self.ext_sum[i] += e
                if abs(e) > self.ext_peak[i]:
                    self.ext_peak[i] = abs(e)

    def monitor(self, state: RobotState, command: RobotCommand) -> None:
        self._record(state)

    def wait_for_command(self, state: RobotState, command: RobotCommand) -> None:
        self._record(state)

    def command(self, state: RobotState, command: RobotCommand) -> None:
        self._record(state)


#: Default bound of the mean external torque at rest of the load-data check, N m.
REST_TORQUE_LIMIT_NM = 1.0
#: Largest motor-position range (rad) over the session for the arm to count as at rest.
AT_REST_RANGE_RAD = 1e-3


def rest_torque_check(
    theta_min: list[float],
    theta_max: list[float],
    ext_mean: list[float] | None,
    limit: float = REST_TORQUE_LIMIT_NM,
) -> dict[str, Any]:
    """The load-data check of a monitoring session (see the module doc); nobody may touch the
    arm during it. ``theta_min``, ``theta_max``: each motor's range over the session, rad;
    ``ext_mean``: each joint's mean external-torque estimate, N m (None: not sent).

    Returns ``{"result": "passed"|"failed"|"skipped", "reason", "limit_Nm", "worst_joint",
    "worst_mean_Nm"}``: failed when a joint's mean external torque exceeds ``limit`` N m
    (whether or not the arm drifted); passed when none does and the arm stayed at rest (every
    motor range within :data:`AT_REST_RANGE_RAD`); skipped when the robot sent no
    external-torque estimate or the arm moved with a small estimate (moved by hand?).
    """
    out: dict[str, Any] = {"limit_Nm": limit, "worst_joint": None, "worst_mean_Nm": None}
    if ext_mean is None:
        return {**out, "result": "skipped", "reason": "the robot sent no external torque"}
    spans = [hi - lo for lo, hi in zip(theta_min, theta_max, strict=True)]
    moved = [f"A{i + 1}" for i, span in enumerate(spans) if not span <= AT_REST_RANGE_RAD]
    worst = max(range(_N), key=lambda i: abs(ext_mean[i]))
    out |= {"worst_joint": f"A{worst + 1}", "worst_mean_Nm": ext_mean[worst]}
    if abs(ext_mean[worst]) > limit:
        drift = f"; {', '.join(moved)} drifted" if moved else ""
        reason = (
            f"A{worst + 1} external torque at rest {ext_mean[worst]:+.2f} N m exceeds"
            f" {limit:g} N m{drift}: check the tool's load data (docs/real-robot.md)"
        )
        return {**out, "result": "failed", "reason": reason}
    if moved:
        reason = (
            f"not at rest: {', '.join(moved)} moved with a small external torque (by hand?);"
            " repeat without touching the arm"
        )
        return {**out, "result": "skipped", "reason": reason}
    reason = f"every joint's external torque at rest within {limit:g} N m"
    return {**out, "result": "passed", "reason": reason}


#: Gravity torque (N m) above which a joint takes part in the torque-sign check.
GRAVITY_LOADED_NM = 5.0


def torque_sign_check(
    theta_m: list[float] | None,
    tau_mean: list[float] | None,
    robot_model: str = "iiwa14",
    loaded_nm: float = GRAVITY_LOADED_NM,
) -> dict[str, Any]:
    """The torque-sign check of a monitoring session at rest (see the module doc).

    ``theta_m`` is the measured pose (rad; the motor positions, within the springs' deflection
    of the links), ``tau_mean`` the mean measured ``tau_J`` with the client's torque sign
    applied (N m). Returns ``{"result": "passed"|"failed"|"skipped", "reason", "joints":
    {"A2": {"tau_J_Nm", "gravity_Nm"}, ...}}`` over the joints whose model gravity torque
    exceeds ``loaded_nm``: failed when every one of them measures less than minus half its
    gravity torque (the opposite sign), passed when every one measures more than half of it,
    skipped otherwise (no joint loaded, no pinocchio, or a measurement that follows neither).
    ``robot_model`` names the arm whose gravity torques are compared.
    """
    out: dict[str, Any] = {"joints": {}}
    if theta_m is None or tau_mean is None:
        return {**out, "result": "skipped", "reason": "no monitoring message arrived"}
    from lbrtrack.core.extras import MissingExtraError

    try:
        from lbrtrack.model.rigid import ArmDynamics
        from lbrtrack.model.robot import load_robot_model

        gravity = ArmDynamics(load_robot_model(robot_model)).gravity(theta_m)
    except MissingExtraError as exc:
        return {**out, "result": "skipped", "reason": str(exc)}
    loaded = [i for i in range(_N) if abs(gravity[i]) > loaded_nm]
    out["joints"] = {
        f"A{i + 1}": {"tau_J_Nm": tau_mean[i], "gravity_Nm": float(gravity[i])} for i in loaded
    }
    if not loaded:
        reason = (
            f"no joint carries more than {loaded_nm:g} N m of gravity in this pose: bend A2 or A4"
            " to check the torque sign"
        )
        return {**out, "result": "skipped", "reason": reason}
    ratios = [tau_mean[i] / float(gravity[i]) for i in loaded]
    names = ", ".join(f"A{i + 1}" for i in loaded)
    detail = "; ".join(
        f"A{i + 1} tau_J {tau_mean[i]:+.1f} N m, gravity {float(gravity[i]):+.1f} N m"
        for i in loaded
    )
    if all(r < -0.5 for r in ratios):
        reason = (
            f"the measured torque has the opposite sign of gravity on {names} ({detail}):"
            " the torque sign is wrong, run with the other --torque-sign (docs/conventions.md)"
        )
        return {**out, "result": "failed", "reason": reason}
    if all(r > 0.5 for r in ratios):
        return {**out, "result": "passed", "reason": f"tau_J follows gravity on {names}"}
    reason = (
        f"the measured torque follows neither sign of gravity on {names} ({detail}):"
        " a wrong --robot-model or tool load, or the arm was touched?"
    )
    return {**out, "result": "skipped", "reason": reason}


def monitor_duration_s(cycles: int, send_period_s: float) -> float:
    """Wall time allowed for ``cycles`` more monitoring messages sent every ``send_period_s``
    (s), s: their send periods plus
    half that again and at least 2 s of slack (scheduling, a loaded machine)."""
    nominal = cycles * send_period_s
    return nominal + max(2.0, 0.5 * nominal)


def _ranges(
    client: MonitorClient, low: list[float], high: list[float], last: list[float]
) -> dict[str, list[float] | None]:
    """``{"min", "max", "last"}`` of a joint quantity; None each when no message arrived."""
    if not client.cycles:
        return {"min": None, "max": None, "last": None}
    return {"min": list(low), "max": list(high), "last": list(last)}


def run_monitor_session(
    link: LinkSettings,
    cycles: int,
    rest_torque_limit: float = REST_TORQUE_LIMIT_NM,
    client: MonitorClient | None = None,
    robot_model: str = "iiwa14",
) -> dict[str, Any]:
    """Watch the robot at ``link`` for ``cycles`` monitoring messages; JSON-ready figures (rad,
    N m); ``rest_torque_limit`` (N m) bounds the load-data check.

    ``client`` is the :class:`MonitorClient` to record with (a new one by default; pass one to
    read its ``cycles`` while the session runs, for a progress line); ``robot_model`` is the
    arm whose gravity torques the torque-sign check compares with."""
    client = MonitorClient() if client is None else client
    opened = open_link(link, client, trace_seconds=cycles * 1e-3)
    try:
        # the first message within the connect timeout; then the rest within their send
        # periods plus slack (a robot that stops sending ends the session)
        stats = opened.session.run(max_cycles=1, duration_s=link.connect_timeout)
        if client.cycles and cycles > 1:
            stats = opened.session.run(
                max_cycles=cycles - 1,
                duration_s=monitor_duration_s(cycles - 1, client.send_period_s),
            )
    finally:
        emulator = opened.close()
    summary = stats.summary()
    ext_mean = [v / client.ext_samples for v in client.ext_sum] if client.ext_samples else None
    check = rest_torque_check(client.theta_min, client.theta_max, ext_mean, rest_torque_limit)
    tau_mean = [v / client.cycles for v in client.tau_sum] if client.cycles else None
    sign = torque_sign_check(
        list(client.last_theta) if client.cycles else None, tau_mean, robot_model
    )
    return {
        "cycles": client.cycles,
        "states": client.states,
        "quality_seen": {k: v for k, v in summary["quality_seen"].items() if v},
        "late_fraction": summary["late_fraction"],
        "missed": summary["missed"],
        "response_p99_s": summary["latency"]["p99_s"],
        "theta_m": _ranges(client, client.theta_min, client.theta_max, client.last_theta),
        "tau_J": _ranges(client, client.tau_min, client.tau_max, client.last_tau),
        "external_torque": None
        if ext_mean is None
        else {"mean": ext_mean, "peak": list(client.ext_peak), "samples": client.ext_samples},
        "load_data_check": check,
        "torque_sign_check": sign,
        "emulator": None if emulator is None else {"safety_stops": emulator.get("safety_stops")},
    }
