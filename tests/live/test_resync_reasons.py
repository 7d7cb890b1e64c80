"""The split of the client's resyncs into start, entries into COMMANDING_* and gaps."""

import numpy as np

from lbrtrack.fri.schema import SessionState as S
from lbrtrack.live.result import ResyncReasons
from lbrtrack.live.summary import resync_reasons


def _states(*runs):
    return np.concatenate([np.full(n, float(state)) for state, n in runs])


def test_a_clean_session_has_the_start_and_one_entry_into_commanding():
    state = _states((S.MONITORING_WAIT, 20), (S.MONITORING_READY, 50), (S.COMMANDING_WAIT, 10),
                    (S.COMMANDING_ACTIVE, 300))  # fmt: skip
    assert resync_reasons(state, 2) == ResyncReasons(1, 1, 0)


def test_gaps_and_a_second_motion_are_told_apart():
    state = _states((S.MONITORING_READY, 50), (S.COMMANDING_ACTIVE, 100), (S.MONITORING_READY, 50),
                    (S.COMMANDING_WAIT, 5), (S.COMMANDING_ACTIVE, 100))  # fmt: skip
    assert resync_reasons(state, 5) == ResyncReasons(1, 2, 2)


def test_a_log_starting_in_commanding_counts_that_entry_once():
    state = _states((S.COMMANDING_ACTIVE, 10))
    # the start and the entry fell on the same message: one resync, no gap invented
    assert resync_reasons(state, 1) == ResyncReasons(1, 0, 0)
    assert resync_reasons(np.zeros(0), 0) == ResyncReasons(0, 0, 0)
