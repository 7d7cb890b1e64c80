"""Fault injector: each fault kind does what it says, reproducibly."""

import pytest

from lbrtrack.emulator import FaultConfig, FaultSpec
from lbrtrack.emulator.faults import FROM_CLIENT, TO_CLIENT, FaultInjector
from lbrtrack.errors import ParameterError


def _run(spec, n=200, seed=0):
    inj = FaultInjector(FaultConfig(from_client=spec, seed=seed))
    delivered = []
    for k in range(n):
        delivered.extend(inj.due(FROM_CLIENT, k))
        delivered.extend(inj.process(FROM_CLIENT, bytes([k % 256, k // 256]), k))
    delivered.extend(inj.due(FROM_CLIENT, n + 100))
    return inj, delivered


def test_drop_all_and_none():
    inj, out = _run(FaultSpec(drop=1.0))
    assert out == [] and inj.counts == {"from_client_dropped": 200}
    inj, out = _run(FaultSpec())
    assert len(out) == 200 and inj.counts == {}


def test_duplicate_and_drop_fractions_match_counts():
    inj, out = _run(FaultSpec(drop=0.1, duplicate=0.1), n=5000)
    dropped = inj.counts["from_client_dropped"]
    duplicated = inj.counts["from_client_duplicated"]
    assert len(out) == 5000 - dropped + duplicated
    assert dropped == pytest.approx(500, abs=80) and duplicated == pytest.approx(500, abs=80)


def test_delay_releases_after_delay_cycles():
    inj = FaultInjector(FaultConfig(to_client=FaultSpec(delay=1.0, delay_cycles=3)))
    assert inj.process(TO_CLIENT, b"a", 10) == []
    assert inj.due(TO_CLIENT, 12) == []
    assert inj.due(TO_CLIENT, 13) == [b"a"]
    assert inj.due(TO_CLIENT, 14) == []


def test_reorder_swaps_with_the_next_datagram():
    inj = FaultInjector(FaultConfig(from_client=FaultSpec(reorder=1.0)))
    assert inj.process(FROM_CLIENT, b"1", 0) == []
    # the second datagram cannot be held too (one slot): it passes, then the held one
    assert inj.process(FROM_CLIENT, b"2", 1) == [b"2", b"1"]
    assert inj.counts == {"from_client_reordered": 1}


def test_same_seed_same_faults():
    a = _run(FaultSpec(drop=0.2, delay=0.2, duplicate=0.2, reorder=0.2), seed=5)[1]
    b = _run(FaultSpec(drop=0.2, delay=0.2, duplicate=0.2, reorder=0.2), seed=5)[1]
    c = _run(FaultSpec(drop=0.2, delay=0.2, duplicate=0.2, reorder=0.2), seed=6)[1]
    assert a == b and a != c


@pytest.mark.parametrize(
    "kwargs", [{"drop": -0.1}, {"drop": 0.6, "delay": 0.6}, {"delay_cycles": 0}, {"reorder": 2}]
)
def test_fault_spec_validated(kwargs):
    with pytest.raises(ParameterError):
        FaultSpec(**kwargs)


def test_restart_cycles_validated_and_sorted():
    assert FaultConfig(restart_at_cycles=(50, 10, 50)).restart_at_cycles == (10, 50)
    with pytest.raises(ParameterError):
        FaultConfig(restart_at_cycles=(0,))
