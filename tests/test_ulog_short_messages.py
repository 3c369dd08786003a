"""A ULog message too short for its fields no longer ends the read (issue 17 class 3, found by its rerun with
other damage): pyulog's data reader catches a damaged message's IndexError, KeyError, ValueError and
OverflowError and reads on, but a struct.error (a DROPOUT, LOGGING or INFO message shorter than its fields)
ended the whole read as if the file ended there. A 4 KiB block of zeros in the real sample.ulg (a wiped flash
page) lost the last 17.4 s of the 68.9 s log, 25 % of its samples; a lone DROPOUT header of size 0 the same."""

from __future__ import annotations

import struct

import pytest

from service.telemetry import read_log
from tests.conftest import REPO

pytest.importorskip("pyulog")
LOG = REPO.parent / "shared" / "flightlogs" / "sample.ulg"


@pytest.fixture(scope="module")
def intact():
    if not LOG.exists():
        pytest.skip(f"the real logs are not here ({LOG})")
    return LOG.read_bytes(), read_log(LOG)


def _boundaries(data: bytes):
    """The offsets where the log's messages start (header of 16 bytes, then [uint16 size][uint8 type] body)."""
    p, out = 16, []
    while p + 3 <= len(data):
        out.append(p)
        p += 3 + struct.unpack_from("<H", data, p)[0]
    return out


def _kept_all_but_the_damage(log, ref, seconds=1.0):
    for name, s in ref.streams.items():
        d = log.streams[name]
        rate = (len(s.t) - 1) / (s.t[-1] - s.t[0])
        assert d.t[-1] == s.t[-1], (name, d.t[-1], s.t[-1])  # read to the end
        assert len(s.t) - len(d.t) <= 2 * seconds * rate + 2, (name, len(s.t), len(d.t))


def test_a_block_of_zeros_costs_only_its_own_samples(intact, tmp_path):
    data, ref = intact
    off = 3037660  # 75 % into the log: the block ends just before a size-0 DROPOUT header read out of the zeros
    f = tmp_path / "zeros.ulg"
    f.write_bytes(data[:off] + bytes(4096) + data[off + 4096:])
    log = read_log(f)
    assert log.counters.dropped[("corrupt", "-")] == 1
    _kept_all_but_the_damage(log, ref)


@pytest.mark.parametrize("frac", [0.3, 0.6, 0.9])
def test_a_message_too_short_for_its_fields_is_skipped(intact, tmp_path, frac):
    data, ref = intact
    p = next(b for b in _boundaries(data) if b > frac * len(data))
    for kind in (b"O", b"L", b"I"):  # DROPOUT, LOGGING, INFO of size 0 inserted between two messages
        f = tmp_path / f"short-{kind.decode()}.ulg"
        f.write_bytes(data[:p] + b"\x00\x00" + kind + data[p:])
        _kept_all_but_the_damage(read_log(f), ref, seconds=0.05)
