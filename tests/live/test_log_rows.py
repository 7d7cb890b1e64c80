"""One row builder for the cycles that command nothing new (idle, or an unconfirmed hold), in
the A1 client's and the arm client's logs."""

from __future__ import annotations

import pytest

from lbrtrack.core.vocabulary import LOG_A1, LOG_REQUIRED, TargetCode
from lbrtrack.fri.client import RobotState
from lbrtrack.fri.schema import ConnectionQuality, SessionState
from lbrtrack.live.client import LOG_EXTRA, A1Row, held_row


def _state() -> RobotState:
    st = RobotState()
    st.t = 1.25
    st.session_state = SessionState.COMMANDING_ACTIVE
    st.quality = ConnectionQuality.GOOD
    return st


def test_the_row_is_named_by_the_shared_column_table():
    assert A1Row._fields == LOG_A1
    assert LOG_EXTRA[: len(LOG_A1)] == LOG_A1  # the log's A1 columns, in this order
    assert len(LOG_REQUIRED) + len(A1Row._fields) == 4 + 11


@pytest.mark.parametrize("active", [0.0, 1.0])
def test_a_held_row_desires_the_estimate_at_rest(active):
    row = held_row(_state(), 0.125, 16, "reacquiring", active, 42.5)
    assert row.theta_l_est == row.theta_l_des == 0.125  # no tracking error while holding
    assert row.omega_l_des == 0.0 and row.blend == 0.0 and row.faults_other == 0.0
    assert row.fault == 16.0 and row.active == active and row.t_local == 42.5
    assert row.state == float(SessionState.COMMANDING_ACTIVE)
    assert row.quality == float(ConnectionQuality.GOOD)
    assert row.target == float(TargetCode.REACQUIRING)
    assert all(isinstance(v, float) for v in row)
