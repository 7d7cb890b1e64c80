"""The position mode across a gap while the arm is under way.

In position mode the robot holds the last joint position command through a gap; the robot's
interpolated position (``ipoJointPosition``) is the motion's base (where it started), not
where the arm is. A re-anchor after a gap within one commanding period goes on from the
command the robot holds, on the client (the desired motion's anchor) and on the session (the
guard's position limiter and the held default command): anchored at the base instead, the
command stepped back to the start (0.54 rad in a real-time demo run), the emulator rejected it
(``position_offset``) and safety-stopped the arm.

As ``test_reanchoring_after_a_gap_does_not_jump`` (the torque mode): the client stalls 1.6 s
mid-motion and the lockstep timeout (0.4 s) ends the cycles it does not answer.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from lbrtrack.harness.emulated import EMULATED, default_emulator
from lbrtrack.live import LinkSettings, run_tracking_session
from lbrtrack.trajectories import Sinusoid


def test_a_gap_under_way_goes_on_from_the_held_command() -> None:
    stalled: list[float] = []

    def stall(client) -> None:
        if not stalled and client.elapsed > 0.9:
            stalled.append(client.t)
            time.sleep(1.6)

    emu = replace(default_emulator(), lockstep_timeout_s=0.4)
    result = run_tracking_session(
        "position-mode",
        Sinusoid(0.4, 0.5, start=0.2),
        link=LinkSettings(emulator=emu, harness=EMULATED),
        duration=2.5,
        native=False,
        on_cycle=stall,
        handle_sigint=False,
    )
    s = result.as_dict()
    emulator = s["emulator"]
    assert stalled and s["ended"] == "done" and s["resync_reasons"]["gaps"] >= 1
    assert emulator["lost_cycles"] >= 3
    assert emulator["safety_stops"] == 0 and emulator["rejected"] == 0
    log = result.log
    active = log.column("active") == 1.0
    t = log.t[active]
    des = log.column("theta_l_des")[active]
    est = log.column("theta_l_est")[active]
    k = int(np.argmax(np.diff(t))) + 1  # the first row after the stall's gap
    assert t[k] - t[k - 1] >= 3e-3 and abs(t[k - 1] - stalled[0]) < 2e-3
    # the command goes on from where it was (the robot held it): no step back to the base
    assert abs(des[k] - des[k - 1]) < 1.71 * (t[k] - t[k - 1]) + 1e-9
    assert abs(des[k - 1]) > 0.2  # under way, far from the motion's base (0 rad)
    # the arm did not move in the gap (held) and goes on: no jump in its estimate either
    assert abs(est[k] - est[k - 1]) < 0.01
