"""ArduPilot dataflash logs: binary ``.bin`` and text ``.log`` (own parsers; no pymavlink needed).

Both carry self-describing records: ``FMT`` records give each message type its name, field format and
column names (the ArduPilot ``LogStructure`` convention; binary records start with 0xA3 0x95 and the
type id). Binary values are decoded with numpy; the format letters ``c C e E`` are hundredths and ``L``
is degrees times 1e7 (as in ArduPilot's ``LogStructure.h``), so ATT angles come out in degrees, GPS
``Alt`` in m, ``Spd`` in m/s. Text logs print the values already scaled.

Clock: ``TimeUS`` [us] (modern) or ``TimeMS`` [ms] (old) since boot; in old GPS records ``TimeMS`` is the
GPS time of week and ``T`` the boot time. A log without any boot time (old text logs such as ArduCopter
3.0's) is timed by the GPS time of week: every record takes the time interpolated, by its position in the
log, between the GPS records around it (records before the first or after the last GPS record are dropped
as ``no_clock``); the log notes say so.

Damage: bytes that do not form a record are skipped and counted (``junk_bytes``), as are lines of a text
log that are not records (``junk_lines``), records whose field count does not match their ``FMT``
(``bad_record``) and an incomplete last record (``truncated``). A damaged ``FMT`` costs its type's records,
counted ``bad_format`` (another source stands in where there is one): letters that do not describe the
records, columns that lack what a stream needs, a damaged type id (:func:`parse_bin`), a damaged name or
column list of a text log (:func:`parse_text`); a damaged length is read around (:func:`parse_bin`). GPS
records before a 3-D fix (``Status < 3``, or ``Week`` = 0) carry bogus altitudes and are dropped as
``no_gps_fix``. A record that repeats an earlier one (type, time and values: a stretch written twice) is
dropped as ``duplicate_record`` (:func:`service.telemetry._common.repeated_records`; in a log timed by GPS alone,
before the GPS clock is made). A time stamp (``TimeUS``, ``TimeMS``, GPS ``T``; the GPS time of week where it
is the clock) that disagrees with its neighbours is an outlier, dropped and counted as ``time_outlier``
(:func:`service.telemetry._common.time_outliers`).
"""

from __future__ import annotations

import math

import numpy as np

from service.errors import TelemetryError
from service.telemetry._common import (
    BAD_FORMAT_MIN,
    Counters,
    Stream,
    TelemetryLog,
    content_ids,
    repeated_records,
    resolve_clock,
    time_outliers,
)

HEADER = b"\xa3\x95"
FMT_ID = 128
FMT_LEN = 89
# format letter -> (numpy dtype, scale); strings are kept as bytes
LETTERS = {
    "a": ("<i2", None, 32), "b": ("i1", None, 1), "B": ("u1", None, 1), "g": ("<f2", None, 1),
    "h": ("<i2", None, 1), "H": ("<u2", None, 1), "i": ("<i4", None, 1), "I": ("<u4", None, 1),
    "f": ("<f4", None, 1), "d": ("<f8", None, 1), "n": ("S4", None, 1), "N": ("S16", None, 1),
    "Z": ("S64", None, 1), "c": ("<i2", 0.01, 1), "C": ("<u2", 0.01, 1), "e": ("<i4", 0.01, 1),
    "E": ("<u4", 0.01, 1), "L": ("<i4", 1e-7, 1), "M": ("u1", None, 1), "q": ("<i8", None, 1),
    "Q": ("<u8", None, 1),
}
#: Message types the streams are made of (others are counted as read and otherwise ignored).
USED = ("ATT", "IMU", "GPS", "BARO", "CTUN", "NTUN", "RCOU", "RPM", "EKF1", "NKF1", "XKF1")
WEEK_S = 604800.0


class _Fmt:
    """One ``FMT`` record: name, length, format letters, columns; ``dtype`` of the letters (None when a letter
    is unknown or the letters and columns do not pair up) and ``size``, the record length the letters give."""

    def __init__(self, name: str, length: int, fmt: str, columns: list[str]):
        self.name, self.length, self.fmt, self.columns = name, length, fmt, columns
        self.dtype = None
        self.unknown_letter = any(ch not in LETTERS for ch in fmt)
        try:
            parts = []
            for col, ch in zip(columns, fmt, strict=True):
                dt, _, count = LETTERS[ch]
                parts.append((col, dt, (count,)) if count > 1 else (col, dt))
            self.dtype = np.dtype(parts)
        except (KeyError, ValueError, TypeError):
            self.dtype = None
        self.size = self.dtype.itemsize + 3 if self.dtype is not None else None

    def decodes(self, length: int) -> bool:
        """Whether records of ``length`` bytes (header included) are decoded by the letters."""
        return self.size == length

    def reason(self) -> str:
        """What its records that cannot be decoded are counted as: ``unknown_format`` for a type the streams do
        not use whose format has a letter this reader does not know (a newer log), else ``bad_format`` (a
        damaged ``FMT``: its letters do not describe its records)."""
        return "unknown_format" if self.unknown_letter and self.name not in USED and self.name != "PARM" \
            else "bad_format"


def _cstr(b: bytes) -> str:
    return b.split(b"\x00", 1)[0].decode("ascii", errors="replace")


# parse_bin is one function of about 110 lines on purpose: one pass over the bytes frames each record (by its FMT
# length or its letters), decodes it and counts its damage, with the formats, offsets and counters it carries
# shared by every step of that pass; split, that state would become a class passed between the parts.
def parse_bin(data: bytes, counters: Counters, notes: list[str] | None = None):
    """Records of a binary dataflash log: ``{name: (seq, columns)}`` and the number of records.

    A record is framed by its ``FMT`` length when the next record starts right after it, else by the length
    its format letters give when the next record starts there (a damaged length: the log notes say so);
    records whose letters do not describe them are counted ``bad_format`` (:meth:`_Fmt.reason`). Records of
    a type id that no ``FMT`` defines (a damaged type id) are junk, but when there are at least
    :data:`~service.telemetry._common.BAD_FORMAT_MIN` of one id they are counted ``bad_format`` under
    ``type N``, one per record, instead of their bytes as ``junk_bytes``.
    """
    n = len(data)
    fmts: dict[int, _Fmt] = {FMT_ID: _Fmt("FMT", FMT_LEN, "BBnNZ", ["Type", "Length", "Name", "Format", "Columns"])}
    where: dict[int, list[int]] = {}
    seqs: dict[int, list[int]] = {}
    undecoded: dict[int, int] = {}
    by_letters: dict[int, int] = {}
    undefined: dict[int, list[int]] = {}  # type id -> [records, bytes]
    junk = 0

    def chains(end: int) -> bool:  # the next record starts right after (or the file ends there)
        return end == n or end + 1 == n or (end + 1 < n and data[end] == 0xA3 and data[end + 1] == 0x95)

    pos = 0
    seq = 0
    junk_from = None
    while pos + 3 <= n:
        if data[pos] == 0xA3 and data[pos + 1] == 0x95:
            mid = data[pos + 2]
            f = fmts.get(mid)
            if f is not None:
                length = f.length
                if not (pos + length <= n and chains(pos + length)) and f.size is not None and f.size != length \
                        and pos + f.size <= n and chains(pos + f.size):
                    length = f.size
                    by_letters[mid] = by_letters.get(mid, 0) + 1
                end = pos + length
                if end > n:
                    counters.drop("truncated", f.name)
                    counters.drop("truncated_bytes", n=n - pos)
                    if junk_from is not None:
                        junk += pos - junk_from
                        junk_from = None
                    pos = n
                    break
                if chains(end):
                    if junk_from is not None:
                        junk += pos - junk_from
                        junk_from = None
                    if mid == FMT_ID:
                        typ, flen, name, fmt, cols = np.frombuffer(data, fmts[FMT_ID].dtype, 1, pos + 3)[0].tolist()
                        if typ != FMT_ID:
                            fmts[typ] = _Fmt(_cstr(name), flen, _cstr(fmt), _cstr(cols).split(",") if cols else [])
                    elif f.decodes(length):
                        where.setdefault(mid, []).append(pos + 3)
                        seqs.setdefault(mid, []).append(seq)
                        seq += 1
                    else:
                        undecoded[mid] = undecoded.get(mid, 0) + 1
                    pos = end
                    continue
        if junk_from is None:
            junk_from = pos
        nxt = data.find(HEADER, pos + 1)
        if pos + 2 < n and data[pos] == 0xA3 and data[pos + 1] == 0x95 and data[pos + 2] not in fmts:
            u = undefined.setdefault(data[pos + 2], [0, 0])
            u[0] += 1
            u[1] += (nxt if nxt >= 0 else n) - pos
        if nxt < 0:
            pos = n
            break
        pos = nxt
    if junk_from is not None:
        junk += pos - junk_from
    for mid, (records, nbytes) in sorted(undefined.items()):
        if records >= BAD_FORMAT_MIN:
            counters.drop("bad_format", f"type {mid}", records)
            junk -= nbytes
    counters.drop("junk_bytes", n=junk)
    if pos < n:
        counters.drop("truncated_bytes", n=n - pos)
    for mid, k in by_letters.items():
        f = fmts[mid]
        if notes is not None:
            notes.append(f"the FMT record of {f.name} gives {f.length} bytes, its format {f.size}: {k} records "
                         "framed by the format (a damaged length)")
    for mid, k in undecoded.items():
        f = fmts[mid]
        counters.read[f.name] += k
        counters.drop(f.reason(), f.name, k)
    buf = np.frombuffer(data, np.uint8)
    out = {}
    for mid, offs in where.items():
        f = fmts[mid]
        counters.read[f.name] += len(offs)
        if f.name not in USED and f.name != "PARM":
            continue
        idx = np.asarray(offs)[:, None] + np.arange(f.size - 3)[None, :]
        rec = buf[idx].copy().view(f.dtype).reshape(-1)
        cols = {}
        for col, ch in zip(f.columns, f.fmt, strict=True):
            v = rec[col]
            scale = LETTERS[ch][1]
            if v.dtype.kind == "S":
                cols[col] = v
            else:
                cols[col] = v.astype(float) * scale if scale is not None else v.astype(float)
        out[f.name] = (np.asarray(seqs[mid], np.int64), cols)
    return out, seq


def parse_text(text: str, counters: Counters):
    """Records of a text dataflash log: ``{name: (seq, columns)}`` and the number of records.

    A damaged ``FMT`` line costs its type's records, counted ``bad_format`` under the type's name: at least
    :data:`~service.telemetry._common.BAD_FORMAT_MIN` lines of a type that no ``FMT`` line defines (a damaged
    name), or of a type whose lines mostly have another field count than its ``FMT`` line's columns. Fewer
    such lines are ``junk_lines`` (lines that are no record) and ``bad_record`` (a damaged record).
    """
    fmts: dict[str, list[str]] = {}
    formats: dict[str, str] = {}
    rows: dict[str, list] = {}
    seqs: dict[str, list[int]] = {}
    undefined: dict[str, int] = {}
    miscounted: dict[str, int] = {}
    junk = 0
    seq = 0
    lines = text.splitlines()
    for i, line in enumerate(lines):
        parts = [p.strip() for p in line.split(",")]
        name = parts[0]
        if name == "FMT" and len(parts) >= 5:
            try:
                int(parts[1])
                int(parts[2])
            except ValueError:
                counters.drop("bad_record", "FMT")
                continue
            fmts[parts[3]] = [c for c in parts[5:] if c]
            formats[parts[3]] = parts[4]
            continue
        cols = fmts.get(name)
        if cols is None:
            if len(parts) > 1 and name:
                undefined[name] = undefined.get(name, 0) + 1
            else:
                junk += 1
            continue
        vals = parts[1:]
        if len(vals) != len(cols):
            if i == len(lines) - 1:
                counters.drop("truncated", name)
            else:
                miscounted[name] = miscounted.get(name, 0) + 1
            continue
        counters.read[name] += 1
        if name not in USED and name != "PARM":
            continue
        row = []
        fmt = formats.get(name, "")
        try:
            for j, v in enumerate(vals):
                ch = fmt[j] if j < len(fmt) else "f"
                row.append(v.encode() if ch in "nNZ" else float(v))
        except ValueError:
            counters.drop("bad_record", name)
            continue
        rows.setdefault(name, []).append(row)
        seqs.setdefault(name, []).append(seq)
        seq += 1
    for name, k in undefined.items():
        if k >= BAD_FORMAT_MIN:
            counters.drop("bad_format", name, k)
        else:
            junk += k
    counters.drop("junk_lines", n=junk)
    for name, k in miscounted.items():
        damaged = k >= BAD_FORMAT_MIN and k > counters.read[name]
        counters.drop("bad_format" if damaged else "bad_record", name, k)
    out = {}
    for name, r in rows.items():
        cols = {}
        for j, c in enumerate(fmts[name]):
            col = [row[j] for row in r]
            cols[c] = np.array(col) if isinstance(col[0], bytes) else np.array(col, float)
        out[name] = (np.asarray(seqs[name], np.int64), cols)
    return out, seq


def _instance(cols, n):
    for key in ("I", "Instance", "C", "Core"):
        if key in cols:
            return cols[key].astype(np.int64)
    return np.zeros(n, np.int64)


def _record_times(tables, nrec):
    """Own time [s] of each record (NaN where none), and whether the log has a boot clock."""
    t = np.full(nrec, np.nan)
    boot = False
    for name, (seq, cols) in tables.items():
        if name == "GPS" and "T" in cols:
            t[seq], boot = cols["T"] * 1e-3, True
        elif "TimeUS" in cols:
            t[seq], boot = cols["TimeUS"] * 1e-6, True
        elif "TimeMS" in cols and name != "GPS":
            t[seq], boot = cols["TimeMS"] * 1e-3, True
    return t, boot


def _renumber(tables):
    """The records the streams use numbered 0..m-1, in log order: ``(tables, m)``."""
    allseq = np.sort(np.concatenate([seq for seq, _ in tables.values()])) if tables else np.zeros(0, np.int64)
    return {k: (np.searchsorted(allseq, seq), c) for k, (seq, c) in tables.items()}, len(allseq)


def _kinds(tables, nrec):
    """Stream key of each record (message type and instance) and the type name of each key."""
    kind = np.zeros(nrec, np.int64)
    names = {}
    for k, (name, (seq, cols)) in enumerate(tables.items()):
        inst = np.clip(_instance(cols, len(seq)), 0, 63)
        kind[seq] = k * 64 + inst
        for i in np.unique(inst).tolist():
            names[k * 64 + i] = name
    return kind, names


def _content_ids(tables, nrec):
    """An id of each record's values (equal ids: equal values and type), for the repeat rule."""
    vid = np.zeros(nrec, np.int64)
    base = 0
    for seq, cols in tables.values():
        rows = np.hstack([np.asarray(v, float).reshape(len(seq), -1) for v in cols.values()]) if cols else \
            np.zeros((len(seq), 0))
        ids = content_ids(rows)
        vid[seq] = ids + base
        base += int(ids.max(initial=-1)) + 1
    return vid


def _gps_time_key(cols):
    return next((k for k in ("TimeMS", "Time", "GMS") if k in cols), None)


def _gps_week_stamps(tables, nrec):
    """The GPS time of week [s] of the GPS records that carry one (> 0), NaN elsewhere."""
    t = np.full(nrec, np.nan)
    if "GPS" in tables and (key := _gps_time_key(tables["GPS"][1])) is not None:
        seq, cols = tables["GPS"]
        tow = cols[key] * 1e-3
        t[seq] = np.where(tow > 0, tow, np.nan)
    return t


def _gps_week_clock(tables, nrec, counters: Counters, notes: list[str]):
    """Times of all records interpolated between GPS time-of-week stamps (logs without a boot clock)."""
    t = np.full(nrec, np.nan)
    if "GPS" not in tables:
        return t
    seq, cols = tables["GPS"]
    key = _gps_time_key(cols)
    if key is None:
        return t
    tow = cols[key] * 1e-3
    ok = tow > 0
    seq, tow = seq[ok], tow[ok]
    # a stamp that disagrees with the GPS stamps around it is an outlier, not a new time base (nor a week
    # roll-over): the shared rule, before the roll-over is unwrapped
    lone = time_outliers(tow, np.zeros(len(tow), np.int64)) != 0
    counters.drop("time_outlier", "GPS", int(lone.sum()))
    seq, tow = seq[~lone], tow[~lone]
    if len(seq) < 2:
        return t
    tow = tow + WEEK_S * np.cumsum(np.concatenate([[0], np.diff(tow) < -WEEK_S / 2]))  # week roll-over
    # the GPS stamps must increase for the interpolation: drop those that do not
    keep = np.concatenate([[True], np.diff(np.maximum.accumulate(tow)) > 0]) & (tow >= np.maximum.accumulate(tow))
    counters.drop("time_backwards", "GPS", int((~keep).sum()))
    seq, tow = seq[keep], tow[keep]
    inside = (np.arange(nrec) >= seq[0]) & (np.arange(nrec) <= seq[-1])
    t[inside] = np.interp(np.arange(nrec)[inside], seq, tow)
    notes.append(f"no boot clock in the log: times interpolated between {len(seq)} GPS time-of-week stamps")
    return t


#: The most records a dataflash log may hold, counted before it is parsed (binary: the record headers 0xA3 0x95,
#: an upper bound; text: the lines). Records cost far more memory than their bytes while read (measured: a
#: 100 MB .bin of 4.3 million ATT records 2.07 GB, 20x the file; a 93 MB text log of 1.7 million lines 1.28 GB,
#: 14x), so the 2 GiB file limit alone allowed some 40 GB. The bounds keep a log to about 3 GB while read, as
#: the replay's 2,000,000 predictions: about 6 million binary records (260 MB of .bin; 4.6 h at log171.bin's
#: 360 records/s) and 4 million text lines.
MAX_BIN_RECORDS = 6_000_000
MAX_TEXT_LINES = 4_000_000


def read_dataflash(path, data: bytes, *, text: bool) -> TelemetryLog:
    """Read an ArduPilot dataflash log (module docstring); ``data`` is the file's content."""
    counters = Counters()
    notes: list[str] = []
    count, limit, what = ((data.count(b"\n"), MAX_TEXT_LINES, "lines") if text else
                          (data.count(b"\xa3\x95"), MAX_BIN_RECORDS, "records"))
    if count > limit:
        raise TelemetryError(f"{path}: {count} {what}, more than the {limit} a dataflash log may hold (each record "
                             "costs hundreds of bytes of memory while it is read); split the log")
    if text:
        tables, nrec = parse_text(data.decode("latin-1"), counters)
    else:
        tables, nrec = parse_bin(data, counters, notes)
    if counters.n_read == 0:
        kind = "text" if text else "binary"
        raise TelemetryError(f"{path}: no dataflash record could be read; expected an ArduPilot {kind} dataflash "
                             "log (FMT records describing the messages, then the messages)")
    params = {}
    if "PARM" in tables:
        _, c = tables.pop("PARM")
        if "Name" in c and "Value" in c and c["Name"].dtype.kind == "S" and c["Value"].dtype.kind == "f":
            params = {_cstr(bytes(k)): float(v) for k, v in zip(c["Name"], c["Value"], strict=True)}
        else:  # a damaged FMT record of PARM: no names and values
            counters.drop("bad_format", "PARM", len(next(iter(c.values()), ())))
    # no stream uses text: a numeric column that a damaged FMT record declares as text is as good as absent
    tables = {k: (seq, {c: v for c, v in cols.items() if v.dtype.kind != "S"}) for k, (seq, cols) in tables.items()}
    tables, nrec = _renumber(tables)
    t, boot = _record_times(tables, nrec)
    kind, names = _kinds(tables, nrec)
    vid = _content_ids(tables, nrec)
    tow = _gps_week_stamps(tables, nrec)
    if not boot:
        # GPS time never starts again: a record equal to an earlier one is a repeat wherever it is, and must go
        # before its GPS stamp is taken for the clock (the shared repeat rule, on the GPS time of week)
        rep = repeated_records(tow, kind, vid) >= 0
        for name, (seq, _) in tables.items():
            counters.drop("duplicate_record", name, int(rep[seq].sum()))
        if rep.any():
            tables = {k: (seq[~rep[seq]], {c: v[~rep[seq]] for c, v in cols.items()})
                      for k, (seq, cols) in tables.items()}
            tables, nrec = _renumber(tables)
            kind, names = _kinds(tables, nrec)
        t = _gps_week_clock(tables, nrec, counters, notes)
        if not np.isfinite(t).any():
            raise TelemetryError(f"{path}: no clock in the log (no TimeUS/TimeMS and no GPS time of week); "
                                 "expected an ArduPilot dataflash log with a time base")
    fin = np.isfinite(t) if not boot else np.ones(nrec, bool)
    # (with a boot clock, a GPS record's time of week, among its values, tells it apart from any other)
    clock = resolve_clock(np.where(fin, t, np.nan), kind, counters, names, strict=False,
                          values=vid if boot else None, distinct=np.isfinite(tow))
    if not boot:  # the interpolated times are the clock: records after its span have none either
        late = clock.keep & ~fin
        for name, (seq, _) in tables.items():
            counters.drop("no_clock", name, int(late[seq].sum()))
        clock.keep &= fin
    kept = {}
    for name, (seq, cols) in tables.items():
        k = clock.keep[seq]
        kept[name] = (clock.timeline[seq][k], {c: v[k] for c, v in cols.items()})
    streams = _streams(kept, counters)
    vehicle = "ArduPilot" + (f" (SYSID_THISMAV {params['SYSID_THISMAV']:g})" if "SYSID_THISMAV" in params else "")
    fmt = "dataflash-text" if text else "dataflash-bin"
    return TelemetryLog(str(path), fmt, vehicle, streams, params, clock.segments, counters, notes)


def _primary(tb):
    t, c = tb
    inst = _instance(c, len(t))
    ok = inst == 0
    return t[ok], {k: v[ok] for k, v in c.items()}


def _streams(tables, counters: Counters) -> dict[str, Stream]:
    s: dict[str, Stream] = {}

    def get(name, keys=()):
        """The primary instance of a message type with the columns ``keys``; None without records, or when
        its FMT lacks them (a damaged FMT record: its records counted ``bad_format``)."""
        tb = tables.get(name)
        if tb is None or not len(tb[0]):
            return None
        if not all(k in tb[1] for k in keys):
            counters.drop("bad_format", name, len(tb[0]))
            return None
        return _primary(tb)

    if (tb := get("ATT", ("Roll", "Pitch", "Yaw"))) is not None:
        t, c = tb
        # wrapped into [-pi, pi) by the plausibility rule (service.telemetry._common.check_plausible), which
        # first checks them within +-2 pi: a roll of 180 deg x 100 (a damaged format letter) is not wrapped away
        s["attitude"] = Stream("ATT", t, {"roll": np.radians(c["Roll"]), "pitch": np.radians(c["Pitch"]),
                                          "yaw": np.radians(c["Yaw"])})
    if (tb := get("IMU", ("AccX", "AccY", "AccZ"))) is not None:
        t, c = tb
        s["accel"] = Stream("IMU", t, {"ax": c["AccX"], "ay": c["AccY"], "az": c["AccZ"]})
        if all(k in c for k in ("GyrX", "GyrY", "GyrZ")):
            s["gyro"] = Stream("IMU", t, {"p": c["GyrX"], "q": c["GyrY"], "r": c["GyrZ"]})
    for ekf in ("XKF1", "NKF1", "EKF1"):
        if "VN" in tables.get(ekf, ((), {}))[1] and (tb := get(ekf, ("VN", "VE", "VD"))) is not None:
            t, c = tb
            s["velocity_ned"] = Stream(ekf, t, {"vn": c["VN"], "ve": c["VE"], "vd": c["VD"]})
            if all(k in c for k in ("PN", "PE", "PD")):
                s["position_ned"] = Stream(ekf, t, {"n": c["PN"], "e": c["PE"], "d": c["PD"]})
            break
    if (tb := get("GPS", ("Status", "Lat", "Lng", "Alt"))) is not None:
        t, c = tb
        fix = c["Status"] >= 3
        week = c.get("Week", c.get("GWk"))
        if week is not None:
            fix &= week > 0
        counters.drop("no_gps_fix", "GPS", int((~fix).sum()))
        t, c = t[fix], {k: v[fix] for k, v in c.items()}
        if len(t):
            s["global_position"] = Stream("GPS", t, {"lat": np.radians(c["Lat"]), "lon": np.radians(c["Lng"]),
                                                     "alt": c["Alt"]})
            if "velocity_ned" not in s and "Spd" in c and "GCrs" in c:
                crs = np.radians(c["GCrs"])
                vd = c["VZ"] if "VZ" in c else np.full(len(t), np.nan)  # ArduPilot logs VZ positive down
                s["velocity_ned"] = Stream("GPS", t, {"vn": c["Spd"] * np.cos(crs), "ve": c["Spd"] * np.sin(crs),
                                                      "vd": vd})
    if "velocity_ned" not in s and "VelX" in tables.get("NTUN", ((), {}))[1] and \
            (tb := get("NTUN", ("VelX", "VelY"))) is not None:
        t, c = tb
        s["velocity_ned"] = Stream("NTUN", t, {"vn": c["VelX"] * 0.01, "ve": c["VelY"] * 0.01,
                                               "vd": np.full(len(t), np.nan)})
    if (tb := get("CTUN")) is not None:
        t, c = tb
        crt = c.get("CRt", c.get("CRate"))
        if crt is not None:
            s["climb"] = Stream("CTUN", t, {"climb": crt * 0.01})  # cm/s in ArduCopter's CTUN
        if "ThrIn" in c and "ThrOut" in c:
            scale = 1e-3 if max(np.nanmax(np.abs(c["ThrIn"]), initial=0), np.nanmax(np.abs(c["ThrOut"]),
                                                                                     initial=0)) > 1.5 else 1.0
            s["collective"] = Stream("CTUN", t, {"thr_in": c["ThrIn"] * scale, "thr_out": c["ThrOut"] * scale})
    if "Press" in tables.get("BARO", ((), {}))[1] and (tb := get("BARO", ("Press",))) is not None:
        t, c = tb
        ok = c["Press"] > 0
        counters.drop("invalid_value", "BARO", int((~ok).sum()))
        temp = c["Temp"][ok] + 273.15 if "Temp" in c else np.full(int(ok.sum()), np.nan)
        s["pressure"] = Stream("BARO", t[ok], {"pressure": c["Press"][ok], "temperature": temp})
    if "rpm1" in tables.get("RPM", ((), {}))[1] and (tb := get("RPM", ("rpm1",))) is not None:
        t, c = tb
        ok = c["rpm1"] > 0
        counters.drop("invalid_value", "RPM", int((~ok).sum()))
        s["rotor_speed"] = Stream("RPM", t[ok], {"omega": c["rpm1"][ok] * (2 * math.pi / 60.0)})
    if (tb := get("RCOU")) is not None:
        t, c = tb
        s["servo"] = Stream("RCOU", t, {f"ch{k[2:]}": v for k, v in c.items() if k.startswith("C") and
                                        k[2:].isdigit()})
    return s
