"""Repeated records and damaged message definitions in real logs (issue 17, class 3).

A stretch of records written twice in a row, or a single record written twice (as a logger or a copy can do),
must not be taken for a reboot: every reader drops a record that repeats an earlier one of its segment (the
same type, time stamp and values) and counts it ``duplicate_record`` (``service.telemetry._common``), and the
replay state is the intact log's. The damaged copies are made here by framing each format's records
independently of the readers (tlog records, dataflash ``FMT`` lengths, text lines, ULog messages); the
expected count is what the damage added to the log: the records of the types the readers put on their clock
(dataflash: the types the streams are made of; tlog: the vehicle's messages of those types), read from the
counts of records read. The real logs are the recorded logs of others (a ``shared/flightlogs`` folder next to
the repository; skipped, naming the path, when absent), and the simulated pull-up (``tablegen simulate``).
"""

from __future__ import annotations

import struct

import numpy as np
import pytest

from tests.test_telemetry import _real as _telemetry_real
from tests.test_telemetry_damage import _DF_SIZES

LOGS = ("log171.bin", "tradheli_brownout.log", "vtol.tlog", "sample.ulg", "simulated.tlog")
@pytest.fixture
def log_file(request, cyclic_climb_tlog):
    name = request.param
    if name == "simulated.tlog":
        return cyclic_climb_tlog
    path = _telemetry_real(name)
    if name.endswith(".tlog"):
        pytest.importorskip("pymavlink")
    return path


# ---------------------------------------------------------------------------------------------------------
# the records of each format, framed here: (offset, length, type, has a time stamp of its own)


def _tlog_records(data: bytes):
    out, pos = [], 0
    while pos + 11 <= len(data):
        magic, plen = data[pos + 8], data[pos + 9]
        assert magic in (0xFE, 0xFD), f"the intact tlog frames cleanly (offset {pos})"
        n = 8 + (6 if magic == 0xFE else 10) + plen + 2 + (13 if magic == 0xFD and data[pos + 10] & 1 else 0)
        msg_id = data[pos + 13] if magic == 0xFE else int.from_bytes(data[pos + 15:pos + 18], "little")
        out.append((pos, n, msg_id, True))  # the sequence number tells every packet apart
        pos += n
    return out


def _bin_records(data: bytes):
    fmts = {128: (89, "FMT", ["Type", "Length", "Name", "Format", "Columns"], "BBnNZ")}
    out, pos = [], 0
    while pos + 3 <= len(data):
        if data[pos] != 0xA3 or data[pos + 1] != 0x95 or data[pos + 2] not in fmts:
            pos += 1
            continue
        length, name, cols, fmt = fmts[data[pos + 2]]
        if data[pos + 2] == 128:
            text = [data[pos + a:pos + b].split(b"\0")[0].decode() for a, b in ((5, 9), (9, 25), (25, 89))]
            fmts[data[pos + 3]] = (data[pos + 4], text[0], text[2].split(","), text[1])
        # its own time: the boot time, or an old GPS record's time of week (not set before the fix)
        col = next((c for c in ("TimeUS", "TimeMS") if c in cols), None)
        timed = False
        if col is not None:
            j = cols.index(col)
            off = pos + 3 + sum(_DF_SIZES[ch] for ch in fmt[:j])
            timed = int.from_bytes(data[off:off + _DF_SIZES[fmt[j]]], "little") != 0
        out.append((pos, length, name, timed))
        pos += length
    return out


def _text_records(data: bytes):
    out, pos = [], 0
    for line in data.split(b"\n"):
        name = line.split(b",")[0].strip().decode("latin-1")
        out.append((pos, len(line) + 1, name, name == "GPS"))  # a log timed by GPS alone: its GPS lines
        pos += len(line) + 1
    return out


def _ulog_records(data: bytes):
    """ULog messages; a data message (``D``, with its time stamp) by its topic's name (first instance)."""
    out, pos, topics = [], 16, {}
    while pos + 3 <= len(data):
        size, typ = struct.unpack_from("<HB", data, pos)
        name = chr(typ)
        if name == "A":
            multi, msg_id = struct.unpack_from("<BH", data, pos + 3)
            topics[msg_id] = data[pos + 6:pos + 3 + size].decode("latin-1") + ("" if multi == 0 else f"/{multi}")
        elif name == "D":
            name = topics.get(struct.unpack_from("<H", data, pos + 3)[0], "D")
        out.append((pos, 3 + size, name, chr(typ) == "D"))
        pos += 3 + size
    return out


def _records(path, data):
    if path.suffix == ".tlog":
        return _tlog_records(data)
    if path.suffix == ".bin":
        return _bin_records(data)
    if path.suffix == ".log":
        return _text_records(data)
    recs = _ulog_records(data)
    first = next(i for i, r in enumerate(recs) if r[3])  # the data section: after the definitions
    return [r if i >= first else (r[0], r[1], r[2], None) for i, r in enumerate(recs)]


def _repeated(data: bytes, recs, stretches):
    """``data`` with each stretch ``(first record, count)`` written a second time right after itself."""
    out, pos = [], 0
    for i, k in sorted(stretches):
        end = recs[i + k - 1][0] + recs[i + k - 1][1]
        out += [data[pos:end], data[recs[i][0]:end]]
        pos = end
    out.append(data[pos:])
    return b"".join(out)


# ---------------------------------------------------------------------------------------------------------
# comparing with the intact log


def _clocked(log) -> set[str]:
    """The message types of ``log`` that its reader puts on the clock (the repeat rule sees those only)."""
    if log.format == "tlog":
        from service.telemetry.tlog import FIELDS

        return set(FIELDS) | {"NAMED_VALUE_FLOAT"}
    if log.format.startswith("dataflash"):
        from service.telemetry.dataflash import USED

        return set(USED)
    return set(log.counters.read)


def _expected_repeats(intact, damaged) -> int:
    return sum(n - intact.counters.read.get(k, 0) for k, n in damaged.counters.read.items() if k in _clocked(intact))


def _assert_same_state(intact_log, log):
    from service.state import build_state

    a, b = build_state(intact_log), build_state(log)
    assert b.rate_hz == a.rate_hz
    np.testing.assert_array_equal(b.t, a.t, err_msg="the replay's row times")
    np.testing.assert_array_equal(b.segment, a.segment)
    assert b.fields.keys() == a.fields.keys()
    for k, f in a.fields.items():
        g = b.fields[k]
        assert (g.source, g.origin) == (f.source, f.origin), k
        np.testing.assert_array_equal(g.values, f.values, err_msg=k)
        np.testing.assert_array_equal(g.stale, f.stale, err_msg=f"{k} stale")


def _check_copy(log_file, tmp_path, intact, data, recs, stretches, tag):
    from service.telemetry import read_log

    bad = tmp_path / f"{tag}{log_file.suffix}"
    bad.write_bytes(_repeated(data, recs, stretches))
    log = read_log(bad)
    assert log.segments == intact.segments, (tag, stretches, log.counters.by_reason())
    _assert_same_state(intact, log)
    expected = _expected_repeats(intact, log)
    assert expected > 0, "the repeated records are of the clocked types (else the test tests nothing)"
    assert log.counters.by_reason().get("duplicate_record", 0) == expected, (tag, stretches, log.counters.by_reason())
    other = {k: v for k, v in log.counters.by_reason().items() if k != "duplicate_record"}
    assert other == intact.counters.by_reason(), (tag, stretches)


def _data_range(recs):
    """Indices of the records a stretch may start at: after the definitions and the first records."""
    first = next(i for i, r in enumerate(recs) if r[3] is not None)
    return first + 20, len(recs)


@pytest.mark.parametrize("log_file", LOGS, indirect=True)
def test_a_repeated_stretch_is_dropped_and_counted_and_the_replay_is_the_intact_one(log_file, tmp_path):
    """Stretches of 25 to 3000 records written twice (early, in the middle, late, two in one copy): every
    repeated record is dropped and counted ``duplicate_record``, nothing else is counted, the segments are the
    intact log's (a repeat is not a reboot) and so is the replay state, row for row."""
    from service.telemetry import read_log

    intact = read_log(log_file)
    assert "duplicate_record" not in intact.counters.by_reason(), "an intact log has no repeats"
    data = log_file.read_bytes()
    recs = _records(log_file, data)
    lo, hi = _data_range(recs)
    n = hi - lo
    big = min(3000, n // 4)
    cases = {"late-long": [(lo + int(0.7 * n), big)],
             "middle": [(lo + int(0.45 * n), min(300, n // 10))],
             "early-short-and-late": [(lo + int(0.1 * n), 25), (lo + int(0.85 * n), min(700, n // 8))]}
    for tag, stretches in cases.items():
        _check_copy(log_file, tmp_path, intact, data, recs, stretches, tag)


@pytest.mark.parametrize("log_file", LOGS, indirect=True)
def test_single_repeated_records_are_dropped_and_counted(log_file, tmp_path):
    """Twenty single records, each written twice in a row, anywhere in the log (records with a time stamp of
    their own, or, in a tlog, a sequence number: the repeat of a record without either cannot be told from a
    record at rest): each repeat is dropped and counted, and the replay state is the intact one."""
    from service.telemetry import read_log

    intact = read_log(log_file)
    data = log_file.read_bytes()
    recs = _records(log_file, data)
    lo, hi = _data_range(recs)
    clocked = _clocked(intact)
    if log_file.suffix == ".tlog":
        from pymavlink.dialects.v20 import ardupilotmega as mav

        names = {i: mav.mavlink_map[i].msgname for i in mav.mavlink_map}
        recs = [(p, n, names.get(t, "?"), timed) for p, n, t, timed in recs]
    picks = [i for i in range(lo, hi - 1) if recs[i][3] and recs[i][2] in clocked]
    rng = np.random.default_rng(17)
    chosen = sorted(rng.choice(len(picks), size=20, replace=False).tolist())
    _check_copy(log_file, tmp_path, intact, data, recs, [(picks[j], 1) for j in chosen], "singles")


def test_a_reboot_whose_records_equal_ones_before_it_is_still_a_reboot(tmp_path):
    """A reboot whose clock starts again at the same times, some of its records equal (time, values and
    sequence number) to records before the reboot: they are the new segment's, not repeats; the same log with
    a stretch of the first boot written twice drops that stretch only."""
    pytest.importorskip("pymavlink")
    from service.telemetry import read_log
    from tests.test_telemetry import _writer

    rng = np.random.default_rng(5)
    boot = [1000 + 100 * i for i in range(80)]  # 8 s, then a reboot: 4 s on the same clock times again
    pitch1 = rng.normal(0.0, 0.05, len(boot))
    pitch2 = rng.normal(0.0, 0.05, 40)
    pitch2[10:20] = pitch1[10:20]  # at rest: the second boot's records 10..19 equal the first boot's

    def write(path, repeat=None):
        with open(path, "wb") as fh:
            w = _writer(fh, 1, 1)
            for k, pitch in enumerate((pitch1, pitch2)):
                w.mav.seq = 0  # a reboot starts the sequence numbers again
                w.send(1.7e9, w.mav.heartbeat_encode(4, 3, 145, 0, 4))
                for ms, p in zip(boot[:len(pitch)], pitch, strict=True):
                    w.send(1.7e9, w.mav.attitude_encode(ms, 0.0, float(p), 0.0, 0.0, 0.0, 0.0))
                    if k == 0 and repeat and ms == boot[repeat[1]]:  # write records repeat[0]..repeat[1] again
                        w.mav.seq = (w.mav.seq - (repeat[1] - repeat[0] + 1)) % 256
                        for ms2, p2 in zip(boot[repeat[0]:repeat[1] + 1], pitch[repeat[0]:repeat[1] + 1],
                                           strict=True):
                            w.send(1.7e9, w.mav.attitude_encode(ms2, 0.0, float(p2), 0.0, 0.0, 0.0, 0.0))

    write(tmp_path / "reboot.tlog")
    log = read_log(tmp_path / "reboot.tlog")
    assert len(log.segments) == 2 and len(log.streams["attitude"]) == 120, log.counters.by_reason()
    assert "duplicate_record" not in log.counters.by_reason()
    write(tmp_path / "repeat.tlog", repeat=(30, 69))
    rep = read_log(tmp_path / "repeat.tlog")
    assert rep.counters.by_reason()["duplicate_record"] == 40, rep.counters.by_reason()
    assert rep.segments == log.segments
    np.testing.assert_array_equal(rep.streams["attitude"].t, log.streams["attitude"].t)
    np.testing.assert_array_equal(rep.streams["attitude"]["pitch"], log.streams["attitude"]["pitch"])


def test_records_at_rest_between_two_time_stamps_are_not_repeats():
    """The rule on its own: records without a time stamp of their own, of one type and equal values between the
    same two time stamps (a vehicle at rest in a log timed by GPS alone), are all kept; the same records as
    part of a stretch written again after the next stamp are repeats, the stamp's own repeat too."""
    from service.telemetry._common import repeated_records

    nan = np.nan
    t = np.array([1.0, nan, nan, nan, 2.0, nan, nan, 1.0, nan, nan])
    kind = np.array([0, 1, 1, 2, 0, 1, 1, 0, 1, 1])
    vals = np.array([5, 7, 7, 9, 6, 7, 8, 5, 7, 7])
    rep = repeated_records(t, kind, vals)
    # 1, 2: at rest (kept); 5: equal values after another stamp (kept); 7: the stamp 1.0 again with its values;
    # 8, 9: the records 1, 2 again after it, in the same places
    np.testing.assert_array_equal(rep, [-1, -1, -1, -1, -1, -1, -1, 0, 1, 2])
    # a record whose values tell it apart (a sequence number among them) is a repeat wherever it is
    rep = repeated_records(t, kind, vals, distinct=True)
    assert rep[2] == 1 and rep[8] == 1 and rep[9] == 1


# ---------------------------------------------------------------------------------------------------------
# a damaged message definition: its records are counted bad_format (docs/service.md §9)


def _bin_fmt(data: bytes, name: str) -> int:
    """Offset of the binary FMT record of ``name``."""
    i = data.find(name.encode() + b"\0")
    while i >= 0 and data[i - 5:i - 2] != b"\xa3\x95\x80":
        i = data.find(name.encode() + b"\0", i + 1)
    assert i > 0, f"no FMT record of {name}"
    return i - 5


def _count(recs, name):
    return sum(1 for r in recs if r[2] == name)


@pytest.mark.parametrize("damage", ["letter", "type_id", "length"])
def test_a_damaged_binary_fmt_record_is_counted_bad_format_or_read_around(damage, tmp_path):
    """log171.bin's FMT record of ATT damaged: a format letter of another size ('c' -> 'Z') or its type id
    (ATT's records are then of an id no FMT defines) costs the ATT records, each counted ``bad_format`` (not
    ``unknown_format`` or junk bytes); a damaged length is read around (the letters give it: the records chain
    at that length), the log notes say so and the attitude is the intact one. Every other stream is whole."""
    from service.telemetry import read_log

    path = _telemetry_real("log171.bin")
    data = bytearray(path.read_bytes())
    at = _bin_fmt(bytes(data), "ATT")
    n_att = _count(_bin_records(bytes(data)), "ATT")
    if damage == "letter":
        j = data.index(b"c", at + 9)
        data[j] = ord("Z")
    elif damage == "type_id":
        data[at + 3] ^= 0x40
        assert data[at + 3] not in {r[2] for r in _bin_records(path.read_bytes()) if isinstance(r[2], int)}
    else:
        data[at + 4] ^= 0x10
    bad = tmp_path / f"{damage}.bin"
    bad.write_bytes(bytes(data))
    intact, log = read_log(path), read_log(bad)
    dropped = {k: v for k, v in log.counters.dropped.items() if k not in intact.counters.dropped}
    if damage == "length":
        assert dropped == {} and any("ATT" in note and "length" in note for note in log.notes), log.notes
        np.testing.assert_array_equal(log.streams["attitude"]["pitch"], intact.streams["attitude"]["pitch"])
    else:
        key = "ATT" if damage == "letter" else f"type {data[at + 3] ^ 0x40}"
        assert dropped == {("bad_format", key): n_att}, log.counters.dropped
        assert "attitude" not in log.streams
    for k, s in intact.streams.items():
        if k != "attitude":
            np.testing.assert_array_equal(log.streams[k].t, s.t, err_msg=k)


@pytest.mark.parametrize("damage", ["name", "columns"])
def test_a_damaged_text_fmt_line_is_counted_bad_format(damage, tmp_path):
    """tradheli_brownout.log's FMT line of ATT with its name damaged (ATT -> AXT: the ATT lines have no FMT),
    or of CTUN with two columns run together (every CTUN line has a field more than its FMT): each of its
    lines is counted ``bad_format`` under its name (they were ``junk_lines`` / ``bad_record``)."""
    from service.telemetry import read_log

    path = _telemetry_real("tradheli_brownout.log")
    data = path.read_bytes()
    name = "ATT" if damage == "name" else "CTUN"
    lines = data.split(b"\n")
    k = next(i for i, ln in enumerate(lines) if ln.startswith(b"FMT") and f", {name}, ".encode() in ln)
    lines[k] = lines[k].replace(b", ATT, ", b", AXT, ") if damage == "name" else lines[k].replace(b"ThrIn,SonAlt",
                                                                                                   b"ThrInSonAlt")
    assert lines[k] != data.split(b"\n")[k]
    bad = tmp_path / f"{damage}.log"
    bad.write_bytes(b"\n".join(lines))
    intact, log = read_log(path), read_log(bad)
    n = _count(_text_records(data), name)
    assert log.counters.dropped[("bad_format", name)] == n, log.counters.dropped
    assert log.counters.by_reason()["junk_lines"] == intact.counters.by_reason()["junk_lines"]
    assert "bad_record" not in log.counters.by_reason()
