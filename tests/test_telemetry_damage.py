"""A damaged log costs no more than the damage; log paths that are not files (issue 17, classes 3 and 6).

Single-byte corruptions of the time-stamp fields of real logs (the recorded logs of others, in a
``shared/flightlogs`` folder next to the repository; skipped, naming the path, when it is absent) and of the
simulated cyclic pull-up (``tablegen simulate --out``, fixture ``cyclic_climb_tlog``). The fields are found
by parsing each format here, independently of the readers: dataflash ``FMT`` records, ULog format and
subscription messages, tlog records and pymavlink's message layouts. Each damaged log is read (and, for one
log per format, replayed by the real ``qsam replay``) next to the intact one; away from the damage (more than
1 s from a damaged record's intact time) every sample must be the intact one, at the intact time, and the
time stamps that moved are counted as dropped.
"""

from __future__ import annotations

import csv
import os
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import REPO
from tests.test_telemetry import _real as _telemetry_real

#: Samples within this of a damaged record's intact time may differ [s] (the issue's acceptance).
NEAR_S = 1.0
#: Corruptions per damaged copy (the issue's acceptance), and damaged copies per log.
N_CORRUPT = 5
TRIALS = 3
#: A time stamp moved by more than this must be dropped and counted (a smaller shift may pass as jitter) [s].
COUNTED_BEYOND_S = 2.0
#: A MAVLink time_usec from this on reads as a Unix time (service.telemetry.tlog.EPOCH_USEC) [s].
EPOCH_S = 1e8


def _real(name):
    """tests/test_telemetry.py's real log (skipped where absent), and pymavlink for a tlog."""
    path = _telemetry_real(name)
    if name.endswith(".tlog"):
        pytest.importorskip("pymavlink")
    return path


# ---------------------------------------------------------------------------------------------------------
# where the time stamps are: (offset, size, record type, intact time [s], kind of field) per record

_DF_SIZES = {"a": 64, "b": 1, "B": 1, "g": 2, "h": 2, "H": 2, "i": 4, "I": 4, "f": 4, "d": 8, "n": 4, "N": 16,
             "Z": 64, "c": 2, "C": 2, "e": 4, "E": 4, "L": 4, "M": 1, "q": 8, "Q": 8}


def _dataflash_bin_fields(data: bytes, types):
    """The boot-time fields (``TimeUS`` [us], ``TimeMS`` [ms], GPS ``T`` [ms]) of the records of ``types``."""
    fmts = {128: (89, "BBnNZ", ["Type", "Length", "Name", "Format", "Columns"], "FMT")}
    out = []
    pos = 0
    while pos + 3 <= len(data):
        if data[pos] != 0xA3 or data[pos + 1] != 0x95 or data[pos + 2] not in fmts:
            pos += 1
            continue
        length, fmt, cols, name = fmts[data[pos + 2]]
        if data[pos + 2] == 128:
            text = [data[pos + a:pos + b].split(b"\0")[0].decode() for a, b in ((5, 9), (9, 25), (25, 89))]
            fmts[data[pos + 3]] = (data[pos + 4], text[1], text[2].split(","), text[0])
        elif name in types:
            off = pos + 3
            time_cols = ("TimeUS", "TimeMS") if "T" not in cols or name != "GPS" else ("T",)
            for ch, col in zip(fmt, cols, strict=True):
                if col in time_cols:
                    scale = 1e-6 if col == "TimeUS" else 1e-3
                    raw = int.from_bytes(data[off:off + _DF_SIZES[ch]], "little")
                    out.append((off, _DF_SIZES[ch], name, raw * scale, "int"))
                off += _DF_SIZES[ch]
        pos += length
    return out


def _dataflash_text_fields(data: bytes, types):
    """The clock column's digits of the lines of ``types`` (a log without a boot clock: GPS ``Time``, the GPS
    time of week [ms]; else ``TimeUS`` / ``TimeMS``)."""
    cols = {}
    lines = []
    pos = 0
    for line in data.split(b"\n"):
        lines.append((pos, line))
        pos += len(line) + 1
        parts = line.decode("latin-1").split(",")
        if parts[0] == "FMT" and len(parts) > 5:
            cols[parts[3].strip()] = [c.strip() for c in parts[5:]]
    boot = any(c in ("TimeUS", "TimeMS") for cs in cols.values() for c in cs)
    out = []
    for start, line in lines:
        parts = line.split(b",")
        name = parts[0].decode("latin-1").strip()
        if name not in types or name not in cols or len(parts) != len(cols[name]) + 1:
            continue
        for j, col in enumerate(cols[name]):
            if (boot and col in ("TimeUS", "TimeMS")) or (not boot and name == "GPS" and col == "Time"):
                field = parts[j + 1]
                lead = len(field) - len(field.lstrip())
                digits = field.strip()
                off = start + sum(len(p) + 1 for p in parts[:j + 1]) + lead
                scale = 1e-6 if col == "TimeUS" else 1e-3
                out.append((off, len(digits), name, int(digits) * scale, "digits" if boot else "gps_tow"))
    return out


def _ulog_fields(data: bytes, topics):
    """The ``timestamp`` [us] of the data messages of ``topics`` (first instance), from the ULog's format
    (``F``) and subscription (``A``) messages."""
    sizes = {"int8_t": 1, "uint8_t": 1, "bool": 1, "char": 1, "int16_t": 2, "uint16_t": 2, "int32_t": 4,
             "uint32_t": 4, "float": 4, "int64_t": 8, "uint64_t": 8, "double": 8}
    formats, subs, out = {}, {}, []

    def size_of(name):
        total = 0
        for f in formats[name]:
            typ, _ = f
            base, _, count = typ.partition("[")
            n = int(count[:-1]) if count else 1
            total += n * (sizes[base] if base in sizes else size_of(base))
        return total

    pos = 16
    while pos + 3 <= len(data):
        size, typ = struct.unpack_from("<HB", data, pos)
        body = data[pos + 3:pos + 3 + size]
        if typ == ord("F"):
            name, _, fields = body.decode("latin-1").partition(":")
            formats[name] = [tuple(f.split(" ")) for f in fields.split(";") if f]
        elif typ == ord("A"):
            multi, msg_id = struct.unpack_from("<BH", body)
            name = body[3:].decode("latin-1")
            if multi == 0 and name in topics:
                off = 0
                for ftyp, fname in formats[name]:
                    if fname == "timestamp":
                        break
                    base, _, count = ftyp.partition("[")
                    off += (int(count[:-1]) if count else 1) * (sizes[base] if base in sizes else size_of(base))
                subs[msg_id] = (name, off)
        elif typ == ord("D"):
            msg_id = struct.unpack_from("<H", body)[0]
            if msg_id in subs:
                name, off = subs[msg_id]
                at = pos + 3 + 2 + off
                out.append((at, 8, name, int.from_bytes(data[at:at + 8], "little") * 1e-6, "int"))
        pos += 3 + size
    return out


def _tlog_fields(data: bytes, types):
    """Per tlog record of ``types``: its 8-byte receive time (``"receive"``, big-endian [us]) and the
    message's vehicle time field (``"vehicle"``; the checksum is recomputed after the change)."""
    from pymavlink.dialects.v20 import ardupilotmega as mav

    times = {"time_boot_ms": 1e-3, "time_usec": 1e-6}
    out = []
    pos = 0
    while pos + 11 <= len(data):
        magic, plen = data[pos + 8], data[pos + 9]
        hdr = 6 if magic == 0xFE else 10
        msg_id = data[pos + 13] if magic == 0xFE else int.from_bytes(data[pos + 15:pos + 18], "little")
        total = 8 + hdr + plen + 2 + (13 if magic == 0xFD and data[pos + 10] & 1 else 0)
        cls = mav.mavlink_map.get(msg_id)
        if cls is not None and cls.msgname in types:
            out.append((pos, 8, cls.msgname, int.from_bytes(data[pos:pos + 8], "big") * 1e-6, "receive"))
            off = 0
            for name, typ in zip(cls.ordered_fieldnames, _wire_types(cls), strict=False):
                if name in times:
                    start = pos + 8 + hdr + off
                    size = struct.calcsize("<" + typ)
                    if off + size <= plen:  # MAVLink 2 trims trailing zero bytes
                        raw = int.from_bytes(data[start:start + size], "little")
                        how = "vehicle_usec" if name == "time_usec" else "vehicle"
                        out.append((start, size, cls.msgname, raw * times[name], (how, pos, hdr, plen,
                                                                                   cls.crc_extra)))
                    break
                off += struct.calcsize("<" + typ)
        pos += total
    return out


def _wire_types(cls):
    """The struct codes of a pymavlink message's fields in wire order (arrays as one code with a count)."""
    import re

    return [f"{n}{c}" if n else c for n, c in re.findall(r"(\d*)([a-zA-Z])", cls.unpacker.format[1:])]


def _fix_tlog_checksum(buf: bytearray, pos: int, hdr: int, plen: int, crc_extra: int) -> None:
    from pymavlink.generator.mavcrc import x25crc

    crc = x25crc(bytes(buf[pos + 9:pos + 8 + hdr + plen]))
    crc.accumulate(bytes([crc_extra]))
    struct.pack_into("<H", buf, pos + 8 + hdr + plen, crc.crc)


def _corrupt(data: bytes, fields, rng, n=N_CORRUPT):
    """``n`` single-byte changes, each in the time field of a different record; the damaged bytes and
    per change ``(record type, intact time [s], damaged time [s], field kind, reach)``: ``reach`` is the span
    of intact times that rest on the damaged stamp (itself; in a log timed by GPS alone, every record between
    the GPS stamps on either side, whose times are interpolated from it)."""
    buf = bytearray(data)
    picks = rng.choice(len(fields), size=n, replace=False)
    damage = []
    for i in sorted(picks.tolist()):
        off, size, name, t, how = fields[i]
        reach = (t, t)
        if how == "gps_tow":
            reach = (fields[max(i - 1, 0)][3], fields[min(i + 1, len(fields) - 1)][3])
        if how in ("digits", "gps_tow"):  # a text log: another digit, so that the line still parses
            j = off + int(rng.integers(size))
            buf[j] = ord(str((int(chr(buf[j])) + int(rng.integers(1, 10))) % 10))
            moved = int(buf[off:off + size].decode()) * (t / int(data[off:off + size].decode()) if t else 0)
        else:
            j = off + int(rng.integers(size))
            buf[j] = (buf[j] + int(rng.integers(1, 256))) % 256
            order = "big" if how == "receive" else "little"
            scale = t / int.from_bytes(data[off:off + size], order) if t else 0.0
            moved = int.from_bytes(buf[off:off + size], order) * scale
            if isinstance(how, tuple):
                _fix_tlog_checksum(buf, *how[1:])
        damage.append((name, t, moved, how if isinstance(how, str) else how[0], reach))
    return bytes(buf), damage


# ---------------------------------------------------------------------------------------------------------
# comparing a damaged read with the intact one


def _away(t, reaches):
    far = np.ones(len(t), bool)
    for lo, hi in reaches:
        far &= (t < lo - NEAR_S) | (t > hi + NEAR_S)
    return far


def _assert_same_away_from_damage(intact, damaged, reaches):
    assert set(damaged.streams) == set(intact.streams)
    assert damaged.segments and len(damaged.segments) == len(intact.segments)
    for name, s in intact.streams.items():
        d = damaged.streams[name]
        assert d.source == s.source
        a, b = _away(s.t, reaches), _away(d.t, reaches)
        np.testing.assert_array_equal(d.t[b], s.t[a], err_msg=f"{name}: sample times away from the damage")
        for f, v in s.fields.items():
            np.testing.assert_array_equal(d[f][b], v[a], err_msg=f"{name}.{f} away from the damage")


def _outliers(log):
    """Records dropped for a time stamp that disagrees with its neighbours (``late_packet``: MAVLink's name)."""
    r = log.counters.by_reason()
    return r.get("time_outlier", 0) + r.get("late_packet", 0)


FORMATS = {  # log -> (its time fields' locator, corruptions per damaged copy: the simulated flight lasts 5 s)
    "log171.bin": (_dataflash_bin_fields, N_CORRUPT),
    "tradheli_brownout.log": (_dataflash_text_fields, N_CORRUPT),
    "sample.ulg": (_ulog_fields, N_CORRUPT),
    "vtol.tlog": (_tlog_fields, N_CORRUPT),
    "simulated.tlog": (_tlog_fields, 2),
}


@pytest.fixture
def log_file(request, cyclic_climb_tlog):
    name = request.param
    return cyclic_climb_tlog if name == "simulated.tlog" else _real(name)


def _damaged_copies(path, tmp_path, seed, trials=TRIALS, n=None, streams=None):
    """The intact log and ``trials`` damaged copies of ``n`` corruptions (default per log, :data:`FORMATS`) in
    the records of the given ``streams`` (default all): ``(intact, [(path, damage), ...])``."""
    from service.telemetry import read_log

    intact = read_log(path)
    data = path.read_bytes()
    locate, n_default = FORMATS[path.name if path.name in FORMATS else "simulated.tlog"]
    types = {s.source for k, s in intact.streams.items() if streams is None or k in streams}
    fields = [f for f in locate(data, types) if f[4] != "receive"]
    if not fields and streams is not None:  # a log timed by GPS alone: its clock is the GPS records
        fields = locate(data, {s.source for s in intact.streams.values()})
    assert len(fields) > 200, "the test's own parser found the time stamps"
    rng = np.random.default_rng(seed)
    copies = []
    for k in range(trials):
        bad, damage = _corrupt(data, fields, rng, n or n_default)
        out = tmp_path / f"damaged-{k}{path.suffix}"
        out.write_bytes(bad)
        copies.append((out, damage))
    return intact, copies


@pytest.mark.parametrize("log_file", ["vtol.tlog", "simulated.tlog"], indirect=True)
def test_damaged_tlog_receive_times_change_nothing(log_file, tmp_path):
    """The tlog's own receive times are not the vehicle's clock (tlog module docstring): 5 corrupted ones
    leave every sample and count as it was."""
    from service.telemetry import read_log

    intact = read_log(log_file)
    data = log_file.read_bytes()
    fields = [f for f in _tlog_fields(data, {s.source for s in intact.streams.values()}) if f[4] == "receive"]
    bad, damage = _corrupt(data, fields, np.random.default_rng(3))
    assert any(abs(m - t) > 60.0 for _, t, m, *_ in damage)
    (tmp_path / "receive.tlog").write_bytes(bad)
    log = read_log(tmp_path / "receive.tlog")
    assert log.counters == intact.counters and log.segments == intact.segments
    _assert_same_away_from_damage(intact, log, [])


@pytest.mark.parametrize("log_file", list(FORMATS), indirect=True)
def test_single_byte_time_stamp_damage_costs_only_the_samples_near_it(log_file, tmp_path):
    """The issue's acceptance, per format: 5 single-byte corruptions in time-stamp fields lose at most the
    samples within 1 s of the damage; the rest are the intact log's, at the intact times."""
    from service.telemetry import read_log

    intact, copies = _damaged_copies(log_file, tmp_path, seed=17)
    moved = []
    for path, damage in copies:
        log = read_log(path)
        print(path.name, damage, log.counters.by_reason())
        assert log.counters.n_read >= intact.counters.n_read - len(damage)  # a failed checksum costs its packet
        _assert_same_away_from_damage(intact, log, [reach for *_, reach in damage])
        # the moved time stamps are dropped and counted as outliers, and nothing else is; a time_usec moved to
        # what reads as a Unix time is no boot time at all and takes the carried clock (service/telemetry/tlog.py)
        counted = _outliers(log) - _outliers(intact)
        big = sum(1 for _, t, m, how, _ in damage if abs(m - t) > COUNTED_BEYOND_S
                  and not (how == "vehicle_usec" and m >= EPOCH_S))
        assert big <= counted <= len(damage), (damage, log.counters.by_reason())
        moved.append(big)
    assert sum(moved) > 0, "some corruption moved a time stamp by more than 2 s (else the test tests nothing)"


def _stream_reach(log, source, reach):
    """``reach`` widened to the intact samples before and after it of the streams made of ``source`` records."""
    lo, hi = reach
    for s in log.streams.values():
        if s.source == source and len(s):
            before, after = s.t[s.t < reach[0]], s.t[s.t > reach[1]]
            lo = min(lo, before[-1] if len(before) else lo)
            hi = max(hi, after[0] if len(after) else hi)
    return lo, hi


def _qsam(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "service.cli", *args], capture_output=True, text=True, cwd=REPO,
                          timeout=timeout)  # fmt: skip


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


@pytest.mark.parametrize("log_file", list(FORMATS), indirect=True)
def test_damaged_log_replays_as_the_intact_one_away_from_the_damage(log_file, replay_table, tmp_path):
    """``qsam replay`` of a log with 5 damaged time stamps writes the intact log's rows, byte for byte, at every
    time more than 1 s from the damage (state, table point, levels, advisories), and reports the outliers."""
    n = 1 if log_file.name not in FORMATS else None  # the simulated flight: 5 s
    # in the attitude records, the state's time base (the other streams' damage is the reader test's)
    intact_log, [(damaged, damage)] = _damaged_copies(log_file, tmp_path, seed=40, trials=1, n=n,
                                                      streams=("attitude",))
    assert any(COUNTED_BEYOND_S < m - t < 3600.0 for _, t, m, *_ in damage), "a stamp moved ahead: the test tests"
    out = {}
    for name, path in (("intact", log_file), ("damaged", damaged)):
        out[name] = tmp_path / f"{name}.csv"
        p = _qsam("replay", str(path), "--table", str(replay_table), "--out", str(out[name]), "--quiet")
        assert p.returncode == 0, p.stderr
        if name == "damaged":
            assert "time_outlier" in p.stdout or "late_packet" in p.stdout, p.stdout
    intact, bad = _rows(out["intact"]), _rows(out["damaged"])
    assert bad[0] == intact[0]
    # a state sample interpolates its inputs between the samples around it: a damaged sample reaches as far as
    # its stream's intact neighbours (3 s in vtol.tlog, whose position messages thin out around a late burst)
    reaches = [_stream_reach(intact_log, name, reach) for name, *_, reach in damage]
    col = intact[0].index("t_s")

    def away(rows):
        return [r for r in rows[1:] if _away(np.array([float(r[col])]), reaches)[0]]

    kept = away(intact)
    assert len(kept) > 0.3 * (len(intact) - 1)
    assert away(bad) == kept


# ---------------------------------------------------------------------------------------------------------
# log paths that are not (readable, non-empty) regular files


def _not_files(tmp_path):
    """``(path, what the message must say)``: a directory, a FIFO without a writer, /dev/null, an empty file,
    a missing file and a path through a file."""
    fifo = tmp_path / "pipe.tlog"
    os.mkfifo(fifo)
    (tmp_path / "empty.bin").write_bytes(b"")
    cases = [(tmp_path, "is a directory"), (fifo, "is a FIFO"), (tmp_path / "empty.bin", "the file is empty"),
             (tmp_path / "missing.ulg", "no such file"), (tmp_path / "empty.bin" / "x.tlog", "no such file")]
    if Path("/dev/null").exists():
        cases.append((Path("/dev/null"), "is a character device"))
    return cases


def test_log_paths_that_are_not_files_are_refused_for_what_they_are(tmp_path):
    from service.errors import TelemetryError
    from service.telemetry import read_log

    for path, what in _not_files(tmp_path):
        with pytest.raises(TelemetryError) as exc:
            read_log(path)  # a FIFO without a writer must not block the open
        msg = str(exc.value)
        assert msg.startswith(f"{path}: {what}") and "\n" not in msg and ".tlog" in msg, msg


def test_qsam_replay_of_a_path_that_is_not_a_file_is_one_line_and_exit_2(tmp_path, replay_table):
    for path, what in _not_files(tmp_path):
        p = _qsam("replay", str(path), "--table", str(replay_table), "--out", str(tmp_path / "out.csv"),
                  "--quiet", timeout=60)
        assert p.returncode == 2, (path, p.stdout, p.stderr)
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and what in lines[0] and "Traceback" not in p.stderr, (path, p.stderr)
        assert not (tmp_path / "out.csv").exists()


# ---------------------------------------------------------------------------------------------------------
# a damaged definition costs the records it defines, not the log (no traceback)


def _one_byte(data: bytes, marker: bytes, from_end: int, new: bytes) -> bytes:
    """``data`` with the byte ``from_end`` bytes before the end of ``marker`` replaced by ``new``."""
    at = data.index(marker) + len(marker) - from_end
    assert data[at:at + 1] != new
    return data[:at] + new + data[at + 1:]


@pytest.mark.parametrize("name, marker, from_end, new, lost", [
    # ATT's FMT record: the column "Pitch" renamed "Pxtch"
    ("log171.bin", b"TimeMS,DesRoll,Roll,DesPitch,Pitch", 4, b"x", ("attitude",)),
    # GPS's FMT line: "Lng" renamed "Lxg"
    ("tradheli_brownout.log", b"Status,Time,NSats,HDop,Lat,Lng", 2, b"x", ("global_position",)),
    # vehicle_attitude's format: "float[4] q" renamed "float[4] z"
    ("sample.ulg", b"vehicle_attitude:uint64_t timestamp;float rollspeed;float pitchspeed;float yawspeed;float[4] q",
     1, b"z", ("attitude",)),
])
def test_a_damaged_message_definition_costs_only_its_own_streams(name, marker, from_end, new, lost, tmp_path):
    from service.telemetry import read_log

    path = _real(name)
    intact = read_log(path)
    bad = tmp_path / f"fmt{path.suffix}"
    bad.write_bytes(_one_byte(path.read_bytes(), marker, from_end, new))
    log = read_log(bad)
    source = intact.streams[lost[0]].source
    assert log.counters.dropped[("bad_format", source)] > 0, log.counters.by_reason()
    assert not set(lost) & set(log.streams)
    for k, s in intact.streams.items():  # the other messages' streams are whole (or, where the damaged one
        if s.source != source:           # was preferred, another source stands in: the GPS velocity -> NTUN)
            np.testing.assert_array_equal(log.streams[k].t, s.t, err_msg=k)
        elif k not in lost:
            assert k not in log.streams or log.streams[k].source != source


def test_a_ulog_parameter_of_a_damaged_type_is_counted_not_a_traceback(tmp_path):
    from service.telemetry import read_log

    path = _real("sample.ulg")
    data = path.read_bytes()
    # the first parameter message ('P') of type float: its type name damaged ("float" -> "flxat")
    pos = 16
    while True:
        size, typ = struct.unpack_from("<HB", data, pos)
        if typ == ord("P") and data[pos + 4:pos + 10] == b"float ":
            break
        pos += 3 + size
    at = pos + 4 + 2
    bad = tmp_path / "param.ulg"
    bad.write_bytes(data[:at] + b"x" + data[at + 1:])
    intact, log = read_log(path), read_log(bad)
    assert log.counters.by_reason().get("bad_parameter", 0) >= 1
    assert len(log.params) == len(intact.params) - log.counters.by_reason()["bad_parameter"]


# ---------------------------------------------------------------------------------------------------------
# a damaged value or format letter: physically implausible values are dropped and counted, never used


def _dataflash_column(data: bytes, name: str, column: str):
    """``(format letter, offsets)`` of the column ``column`` in every binary dataflash record ``name``, and the
    offset of that column's letter in the type's FMT record."""
    fmts = {128: (89, "BBnNZ", ["Type", "Length", "Name", "Format", "Columns"], "FMT", None)}
    offs, letter, letter_at = [], None, None
    pos = 0
    while pos + 3 <= len(data):
        if data[pos] != 0xA3 or data[pos + 1] != 0x95 or data[pos + 2] not in fmts:
            pos += 1
            continue
        length, fmt, cols, typ, _ = fmts[data[pos + 2]]
        if data[pos + 2] == 128:
            text = [data[pos + a:pos + b].split(b"\0")[0].decode() for a, b in ((5, 9), (9, 25), (25, 89))]
            fmts[data[pos + 3]] = (data[pos + 4], text[1], text[2].split(","), text[0], pos + 9)
            if text[0] == name:
                j = text[2].split(",").index(column)
                letter, letter_at = text[1][j], pos + 9 + j
        elif typ == name:
            j = cols.index(column)
            offs.append(pos + 3 + sum(_DF_SIZES[ch] for ch in fmt[:j]))
        pos += length
    return letter, offs, letter_at


def test_a_damaged_format_letter_costs_its_stream_counted_bad_format(tmp_path):
    """ATT's Pitch declared 'h' (int16) instead of 'c' (int16 hundredths): every pitch 100 times too large.
    The stream is dropped whole and counted, not used; every other stream is the intact one."""
    from service.telemetry import read_log

    path = _real("log171.bin")
    data = bytearray(path.read_bytes())
    letter, _, at = _dataflash_column(bytes(data), "ATT", "Pitch")
    assert letter == "c"
    data[at] = ord("h")
    bad = tmp_path / "letter.bin"
    bad.write_bytes(bytes(data))
    intact, log = read_log(path), read_log(bad)
    assert "attitude" not in log.streams
    assert log.counters.dropped[("bad_format", "ATT.attitude")] == len(intact.streams["attitude"])
    assert any("ATT.attitude" in n for n in log.notes)
    for k, s in intact.streams.items():
        if k != "attitude":
            np.testing.assert_array_equal(log.streams[k].t, s.t, err_msg=k)


@pytest.mark.parametrize("column, value, stream", [("AccX", 8e36, "accel"), ("AccZ", -1e4, "accel"),
                                                   ("GyrY", float("inf"), "gyro")])
def test_an_implausible_value_costs_its_sample_counted(column, value, stream, tmp_path):
    """One IMU value out of physical bounds (a float32 of 8e36, an acceleration of 1000 g, infinity): that
    sample is dropped and counted ``implausible_value``; every other sample is the intact one."""
    from service.telemetry import read_log

    path = _real("log171.bin")
    data = bytearray(path.read_bytes())
    letter, offs, _ = _dataflash_column(bytes(data), "IMU", column)
    assert letter == "f"
    k = len(offs) // 2
    struct.pack_into("<f", data, offs[k], value)
    bad = tmp_path / "value.bin"
    bad.write_bytes(bytes(data))
    intact, log = read_log(path), read_log(bad)
    assert log.counters.dropped[("implausible_value", f"IMU.{stream}")] == 1, log.counters.by_reason()
    a, b = intact.streams[stream], log.streams[stream]
    assert len(b) == len(a) - 1
    keep = np.ones(len(a), bool)
    keep[np.flatnonzero(np.isin(a.t, np.setdiff1d(a.t, b.t)))] = False
    assert keep.sum() == len(b)
    for f in a.fields:
        np.testing.assert_array_equal(b[f], a[f][keep], err_msg=f)


def test_a_log_larger_than_the_limit_is_refused_in_one_line_before_it_is_read(tmp_path):
    """A (sparse) file one byte over the size limit is refused up front, naming the file, its size and the
    limit, instead of being read into memory (a MemoryError traceback under a memory limit)."""
    from service.errors import TelemetryError
    from service.telemetry import MAX_LOG_BYTES, read_log

    big = tmp_path / "big.bin"
    with open(big, "wb") as fh:
        fh.write(b"\xa3\x95\x80")
        fh.truncate(MAX_LOG_BYTES + 1)
    with pytest.raises(TelemetryError) as exc:
        read_log(big)
    text = str(exc.value)
    assert "\n" not in text and str(big) in text and str(MAX_LOG_BYTES + 1) in text and str(MAX_LOG_BYTES) in text


def test_a_stream_lost_to_a_damaged_message_name_is_named_in_the_replay_summary(tmp_path, replay_table):
    """One byte of log171.bin's FMT record for ATT (its name ATT -> BTT): the attitude stream is gone; ``qsam
    replay`` says so on its ``inputs:`` line (MISSING: theta ...) instead of printing the intact log's counts
    alone, and the intact log's line names where every input came from."""
    data = bytearray(_real("log171.bin").read_bytes())
    i = data.find(b"ATT\x00")
    while i >= 0 and data[i - 5:i - 2] != b"\xa3\x95\x80":  # the FMT record: header, type 128, id, length, name
        i = data.find(b"ATT\x00", i + 1)
    assert i > 0, "no FMT record of ATT in log171.bin"
    bad = tmp_path / "att-renamed.bin"
    data[i] = ord("B")
    bad.write_bytes(bytes(data))
    p = _qsam("replay", str(_real("log171.bin")), "--table", str(replay_table), "--out", str(tmp_path / "a.csv"),
              "--quiet")  # fmt: skip
    line = next(ln for ln in p.stdout.splitlines() if ln.startswith("inputs: "))
    assert p.returncode == 0 and "theta ATT pitch" in line and "MISSING" not in line, p.stdout
    p = _qsam("replay", str(bad), "--table", str(replay_table), "--out", str(tmp_path / "b.csv"), "--quiet")
    line = next(ln for ln in p.stdout.splitlines() if ln.startswith("inputs: "))
    assert p.returncode == 0 and "MISSING: theta (no attitude in the log)" in line, p.stdout


def _cut_log(log, drop_first: int = 0, keep_fraction: float = 1.0):
    """``log`` with its first ``drop_first`` attitude samples lost (a damaged or missing first record) and
    every stream cut at ``keep_fraction`` of its timeline (a log cut short)."""
    import dataclasses

    t_end = log.segments[0][0] + keep_fraction * (log.segments[-1][1] - log.segments[0][0])
    streams = {}
    for name, s in log.streams.items():
        keep = s.t <= t_end
        if name == "attitude":
            keep[:drop_first] = False
        streams[name] = dataclasses.replace(s, t=s.t[keep], fields={k: v[keep] for k, v in s.fields.items()})
    segments = [(a, min(b, t_end)) for a, b in log.segments if a < t_end]
    return dataclasses.replace(log, streams=streams, segments=segments)


@pytest.mark.parametrize("log_file", list(FORMATS), indirect=True)
def test_losing_the_first_records_or_the_end_of_a_log_moves_no_state_time(log_file):
    """The replay's state times are whole multiples of its step on the log's clock, and its step the attitude
    rate in whole Hz: a lost first attitude record, or a log cut short, leaves every other row at its time and
    the rate as it was (the rows were anchored at the first attitude record and stepped by the median interval:
    losing the first record moved every row by 1 ms, and a cut log's step went from 0.101 to 0.100 s)."""
    from service.state import build_state
    from service.telemetry import read_log

    log = read_log(log_file)
    intact = build_state(log)
    for drop, keep in ((1, 1.0), (3, 1.0), (0, 0.55), (2, 0.3)):
        st = build_state(_cut_log(log, drop, keep))
        assert st.rate_hz == intact.rate_hz, (drop, keep)
        k = np.searchsorted(intact.t, st.t - 1e-9)
        assert np.all(k < len(intact.t)), (drop, keep)
        np.testing.assert_allclose(st.t, intact.t[k], rtol=0, atol=1e-9, err_msg=f"{drop}, {keep}")
