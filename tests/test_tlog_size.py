"""A tlog's size is bounded by its packets, before any is decoded (issue 17 class 5, found by its rerun): the
reader keeps every decoded packet (about 1.3 kB each), so a 100 MB tlog of 2.8 million small packets took 3.75 GB
of memory (37 times the file; the 2 GiB file limit allowed some 80 GB) and ran for two minutes before a word.
The framing counts the packets first and a tlog of more than MAX_TLOG_PACKETS is one line."""

from __future__ import annotations

import pytest

from service.errors import TelemetryError

pytest.importorskip("pymavlink")


def test_a_tlog_of_more_packets_than_the_limit_is_refused_before_decoding(cyclic_climb_tlog, monkeypatch):
    from service.telemetry import read_log, tlog

    assert tlog.count_packets(cyclic_climb_tlog.read_bytes()) == 840  # every record of the simulated flight
    monkeypatch.setattr(tlog, "MAX_TLOG_PACKETS", 839)

    def no_decoding(*args, **kwargs):
        raise AssertionError("a packet was decoded before the count was checked")

    monkeypatch.setattr(tlog, "_decode_all", no_decoding)
    with pytest.raises(TelemetryError, match=r"more than 839 MAVLink packets, the most a tlog may hold"):
        read_log(cyclic_climb_tlog)


def test_a_tlog_at_the_limit_is_read(cyclic_climb_tlog, monkeypatch):
    from service.telemetry import read_log, tlog

    monkeypatch.setattr(tlog, "MAX_TLOG_PACKETS", 840)
    log = read_log(cyclic_climb_tlog)
    assert sum(log.counters.read.values()) == 840
