"""The first contact with a robot: a session that only watches (docs/real-robot.md, section 3).

:class:`MonitorClient` never commands motion: in every state it sends the session's safe
default (torque mode: the measured position and zero torque; position mode: the interpolator's
position), and records the session states it saw and the range of every joint's measured
position and torque. :func:`run_monitor_session` runs it for a number of cycles.
"""

from __future__ import annotations

from typing import Any

from lbrtrack.fri.client import LBRClient, RobotCommand, RobotState
from lbrtrack.fri.schema import NUMBER_OF_JOINTS, SessionState
from lbrtrack.live.link import LinkSettings, open_link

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

    def on_state_change(self, old: SessionState, new: SessionState, state: RobotState) -> None:
        self.states.append(SessionState(new).name)

    def _record(self, state: RobotState) -> None:
        self.cycles += 1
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

    def monitor(self, state: RobotState, command: RobotCommand) -> None:
        self._record(state)

    def wait_for_command(self, state: RobotState, command: RobotCommand) -> None:
        self._record(state)

    def command(self, state: RobotState, command: RobotCommand) -> None:
        self._record(state)


def run_monitor_session(link: LinkSettings, cycles: int) -> dict[str, Any]:
    """Watch the robot for ``cycles`` monitoring messages; JSON-ready figures (rad, N m)."""
    client = MonitorClient()
    opened = open_link(link, client, trace_seconds=cycles * 1e-3)
    try:
        stats = opened.session.run(max_cycles=cycles, duration_s=link.connect_timeout + cycles)
    finally:
        emulator = opened.close()
    summary = stats.summary()
    return {
        "cycles": client.cycles,
        "states": client.states,
        "quality_seen": {k: v for k, v in summary["quality_seen"].items() if v},
        "late_fraction": summary["late_fraction"],
        "missed": summary["missed"],
        "response_p99_s": summary["latency"]["p99_s"],
        "theta_m": {"min": client.theta_min, "max": client.theta_max, "last": client.last_theta},
        "tau_J": {"min": client.tau_min, "max": client.tau_max, "last": client.last_tau},
        "emulator": None if emulator is None else {"safety_stops": emulator.get("safety_stops")},
    }
