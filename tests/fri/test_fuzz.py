"""The decoders survive random and mutated datagrams (the 100 000-datagram run is
``benchmarks/bench_fri.py --fuzz``)."""

from __future__ import annotations

import pytest

from lbrtrack.fri.schema import FriVersion
from lbrtrack.testing.fuzz import fuzz_decoders


@pytest.mark.parametrize("version", list(FriVersion))
def test_fuzz_no_escape_every_bad_datagram_rejected(version: FriVersion) -> None:
    results = fuzz_decoders(version, n=650, seed=7)
    for name, r in results.items():
        assert r.escaped == [], (name, r.escaped[:3])
        assert r.invalid_accepted == 0
        assert r.accepted + r.rejected_total == r.datagrams == 650
        # the mutations reach deep checks, not only the parser
        assert r.rejected_total > 300
        assert r.rejected["parse"] > 0
    if version.framed:
        assert results["monitoring"].rejected["crc"] > 0
    assert (
        results["monitoring"].rejected["joint_count"] + results["monitoring"].rejected["non_finite"]
        > 0
    )
