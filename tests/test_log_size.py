"""A tlog's size is bounded by its packets, before any is decoded (issue 17 class 5, found by its rerun): the
reader keeps every decoded packet (about 1.3 kB each), so a 100 MB tlog of 2.8 million small packets took 3.75 GB
of memory (37 times the file; the 2 GiB file limit allowed some 80 GB) and ran for two minutes before a word.
The framing counts the packets first and a tlog of more than MAX_TLOG_PACKETS is one line; a dataflash log is
bounded the same way by its records (MAX_BIN_RECORDS, MAX_TEXT_LINES)."""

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


@pytest.mark.parametrize("name, limit", [("log171.bin", "MAX_BIN_RECORDS"),
                                         ("tradheli_brownout.log", "MAX_TEXT_LINES")])
def test_a_dataflash_log_of_more_records_than_the_limit_is_refused_before_parsing(name, limit, monkeypatch):
    """The same for dataflash logs (a 100 MB .bin of 4.3 million records took 2.07 GB, a 93 MB text log of 1.7
    million lines 1.28 GB): counted before parsing (the record headers, the lines), refused in one line."""
    from service.telemetry import dataflash, read_log
    from tests.conftest import REPO

    log = REPO.parent / "shared" / "flightlogs" / name
    if not log.exists():
        pytest.skip(f"the real logs are not here ({log})")
    data = log.read_bytes()
    n = data.count(b"\n") if name.endswith(".log") else data.count(b"\xa3\x95")
    monkeypatch.setattr(dataflash, limit, n - 1)

    def no_parsing(*args, **kwargs):
        raise AssertionError("the log was parsed before its records were counted")

    monkeypatch.setattr(dataflash, "parse_text" if name.endswith(".log") else "parse_bin", no_parsing)
    with pytest.raises(TelemetryError, match=rf"{n} (records|lines), more than the {n - 1} a dataflash log may hold"):
        read_log(log)
    monkeypatch.undo()
    monkeypatch.setattr(dataflash, limit, n)
    assert read_log(log).counters.n_read > 1000  # at the limit it is read
