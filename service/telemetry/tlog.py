"""MAVLink telemetry logs (``.tlog``): records of an 8-byte big-endian receive time [us] and one packet.

MAVLink 1 and 2 packets of the ardupilotmega dialect are framed here (so that junk bytes, damaged packets
and a truncated end are counted, not fatal) and decoded with pymavlink (extra ``service``). Only the
vehicle's packets are used: by default the most frequent sender of HEARTBEATs that is neither a ground
station (MAV_TYPE_GCS = 6) nor MAV_AUTOPILOT_INVALID (8); ``system_id`` picks one explicitly. The clock is
the vehicle's ``time_boot_ms`` / ``time_usec``; the tlog receive times (coarse and bursty) are not used. A
lone time ahead of its neighbours is a ``time_outlier``, one behind them a ``late_packet`` (the readers' rule,
:func:`service.telemetry._common.time_outliers`).
Messages without a vehicle time (VFR_HUD, RPM, WIND) take the time of the vehicle's latest timed message.
A packet that repeats an earlier one (type, time, values and sequence number: a stretch recorded twice) is
dropped as ``duplicate_record`` (:func:`service.telemetry._common.repeated_records`).

Units (MAVLink common and ardupilotmega message definitions): ATTITUDE rad, rad/s; HIGHRES_IMU m/s^2,
rad/s, hPa, degC; SCALED_IMU* and RAW_IMU (ArduPilot scales RAW_IMU like SCALED_IMU) milli-g and mrad/s;
LOCAL_POSITION_NED m, m/s; GLOBAL_POSITION_INT degE7, mm, cm/s; SCALED_PRESSURE* hPa, cdegC; RPM rev/min;
WIND degrees (the direction the wind comes from), m/s; SERVO_OUTPUT_RAW us.
"""

from __future__ import annotations

import math
import os
from collections import Counter

import numpy as np

from qsam_contract import CONTROL_NAMES
from service.errors import TelemetryError
from service.telemetry._common import Counters, Records, Stream, TelemetryLog
from tablegen.atmosphere import G0

MAV_TYPE_GCS = 6
MAV_AUTOPILOT_INVALID = 8
# CONTROL_NAMES (the NAMED_VALUE_FLOAT names of the blade controls that tablegen simulate records) and
# COMPONENT_ID (the component the service sends as) are the contract's (qsam_contract).

MG = G0 / 1000.0  # one milli-g in m/s^2

# message type -> (time field, time scale to s, value fields)
FIELDS = {
    "ATTITUDE": ("time_boot_ms", 1e-3, ("roll", "pitch", "yaw", "rollspeed", "pitchspeed", "yawspeed")),
    "HIGHRES_IMU": ("time_usec", 1e-6, ("xacc", "yacc", "zacc", "xgyro", "ygyro", "zgyro", "abs_pressure",
                                        "temperature", "fields_updated")),
    "RAW_IMU": ("time_usec", 1e-6, ("xacc", "yacc", "zacc", "xgyro", "ygyro", "zgyro")),
    "SCALED_IMU": ("time_boot_ms", 1e-3, ("xacc", "yacc", "zacc", "xgyro", "ygyro", "zgyro")),
    "SCALED_IMU2": ("time_boot_ms", 1e-3, ("xacc", "yacc", "zacc", "xgyro", "ygyro", "zgyro")),
    "SCALED_IMU3": ("time_boot_ms", 1e-3, ("xacc", "yacc", "zacc", "xgyro", "ygyro", "zgyro")),
    "LOCAL_POSITION_NED": ("time_boot_ms", 1e-3, ("x", "y", "z", "vx", "vy", "vz")),
    "GLOBAL_POSITION_INT": ("time_boot_ms", 1e-3, ("lat", "lon", "alt", "relative_alt", "vx", "vy", "vz")),
    "VFR_HUD": (None, 0.0, ("airspeed", "groundspeed", "heading", "throttle", "alt", "climb")),
    "SCALED_PRESSURE": ("time_boot_ms", 1e-3, ("press_abs", "temperature")),
    "SCALED_PRESSURE2": ("time_boot_ms", 1e-3, ("press_abs", "temperature")),
    "SCALED_PRESSURE3": ("time_boot_ms", 1e-3, ("press_abs", "temperature")),
    "RPM": (None, 0.0, ("rpm1", "rpm2")),
    "WIND": (None, 0.0, ("direction", "speed", "speed_z")),
    "SERVO_OUTPUT_RAW": ("time_usec", 1e-6, ("port", *(f"servo{i}_raw" for i in range(1, 17)))),
    "HEARTBEAT": (None, 0.0, ("type", "autopilot", "base_mode", "custom_mode", "system_status")),
}
IMU_PRIORITY = ("HIGHRES_IMU", "RAW_IMU", "SCALED_IMU", "SCALED_IMU2", "SCALED_IMU3")
#: A time_usec this large is a Unix time, not a time since boot; such records take the carried clock.
EPOCH_USEC = 1e14


def _mavlink():
    os.environ["MAVLINK20"] = "1"
    try:
        from pymavlink.dialects.v20 import ardupilotmega as mav
    except ImportError:
        raise TelemetryError("reading a .tlog needs pymavlink: pip install 'qsam[service]'") from None
    return mav


def frame_packets(data: bytes, counters: Counters):
    """Yield ``(receive_time_us, packet bytes, resynchronising)`` of the tlog records in ``data``; the caller
    sends back False when the packet does not decode (the framing then looks for the next record).

    Damage is counted in ``counters``: ``junk_bytes`` (bytes skipped to find the next record, counted in
    bytes), ``bad_packet`` (a record whose packet does not decode: checksum or length) and ``truncated``
    (an incomplete record at the end, counted once, with ``truncated_bytes``).
    """
    n = len(data)
    pos = 0
    syncing = False  # looking for the next record after junk or a bad packet
    skipped_from = 0
    while pos + 8 < n:
        magic = data[pos + 8]
        total = 0
        if (magic == 0xFE or magic == 0xFD) and pos + 11 > n and not syncing:
            break  # a record cut inside its header: truncated
        if (magic == 0xFE or magic == 0xFD) and pos + 11 <= n:
            plen = data[pos + 9]
            total = 8 + 6 + plen + 2 if magic == 0xFE else 8 + 10 + plen + 2 + (13 if data[pos + 10] & 1 else 0)
            if pos + total > n and not syncing:
                counters.drop("truncated")
                counters.drop("truncated_bytes", n=n - pos)
                return
        if total and pos + total <= n:
            ok = yield int.from_bytes(data[pos:pos + 8], "big"), data[pos + 8:pos + total], syncing
            if ok is not False:
                if syncing:
                    counters.drop("junk_bytes", n=pos - skipped_from)
                    syncing = False
                pos += total
                continue
            if not syncing:
                counters.drop("bad_packet")
        if not syncing:
            syncing, skipped_from = True, pos
        # resynchronise: the next magic byte preceded by eight bytes of time stamp
        nxt = [j for j in (data.find(b"\xfe", pos + 9), data.find(b"\xfd", pos + 9)) if j >= 0]
        if not nxt:
            break
        pos = min(nxt) - 8
    if syncing:
        counters.drop("junk_bytes", n=n - skipped_from)
    elif pos < n:
        counters.drop("truncated")
        counters.drop("truncated_bytes", n=n - pos)


#: The most MAVLink packets a tlog may hold. The reader keeps every decoded packet while it reads (pymavlink's
#: message objects, about 1.3 kB each: 3.75 GB of memory for a 100 MB tlog of 2.8 million small packets, 37
#: times the file), so the bound is on packets, counted by the framing before any is decoded: 2,000,000 is
#: about 2.7 GB, as the replay's 2,000,000 predictions (about 90 MB of tlog; 5.5 h at 100 packets/s).
MAX_TLOG_PACKETS = 2_000_000


def count_packets(data: bytes, stop: int | None = None) -> int:
    """How many tlog records the framing finds in ``data`` (an upper bound of the packets decoded: a record whose
    packet then fails to decode counts here), without decoding any; the count ends at ``stop`` if given."""
    n = 0
    gen = frame_packets(data, Counters())
    try:
        next(gen)
        while True:
            n += 1
            if stop is not None and n >= stop:
                break
            gen.send(True)
    except StopIteration:
        pass
    return n


def _decode_all(data: bytes, counters: Counters):
    mav = _mavlink()
    parser = mav.MAVLink(None)
    parser.robust_parsing = True
    out = []
    gen = frame_packets(data, counters)
    try:
        item = next(gen)
        while True:
            _, pkt, syncing = item
            try:
                msg = parser.decode(bytearray(pkt))
            except (mav.MAVError, IndexError, ValueError, TypeError, UnicodeDecodeError):
                item = gen.send(False)
                continue
            if syncing and isinstance(msg, mav.MAVLink_unknown):
                # an unknown message id has no checksum to verify: not a resynchronisation point
                item = gen.send(False)
                continue
            out.append(msg)
            item = gen.send(True)
    except StopIteration:
        pass
    return out


def is_vehicle_heartbeat(m) -> bool:
    """A HEARTBEAT from a vehicle: neither a ground station nor a component without an autopilot."""
    return m.get_type() == "HEARTBEAT" and m.type != MAV_TYPE_GCS and m.autopilot != MAV_AUTOPILOT_INVALID


def label_text(raw) -> str:
    """A MAVLink char[] field (a NAMED_VALUE_FLOAT name, a PARAM_VALUE id) as text, without its padding."""
    return (raw.decode(errors="replace") if isinstance(raw, bytes | bytearray) else str(raw)).rstrip("\x00")


def message_time(m, tfield, scale) -> float:
    """A message's vehicle time [s] from its ``FIELDS`` time field; NaN without one, or for a Unix-epoch
    microsecond stamp (not a boot time)."""
    if tfield is None:
        return math.nan
    raw = getattr(m, tfield)
    return raw * scale if raw < EPOCH_USEC or scale != 1e-6 else math.nan


def choose_vehicle(msgs, system_id=None):
    """``(sysid, compid or None, description)`` of the vehicle among decoded messages (module docstring)."""
    beats = Counter()
    kinds = {}
    for m in msgs:
        if is_vehicle_heartbeat(m):
            key = (m.get_srcSystem(), m.get_srcComponent())
            beats[key] += 1
            kinds[key] = (m.type, m.autopilot)
    if system_id is not None:
        cands = [(n, k) for k, n in beats.items() if k[0] == system_id]
        if cands:
            key = max(cands)[1]
            return key[0], key[1], f"system {key[0]} component {key[1]} (MAV_TYPE {kinds[key][0]}, " \
                                   f"MAV_AUTOPILOT {kinds[key][1]}; system id given)"
        return system_id, None, f"system {system_id} (given; no vehicle HEARTBEAT from it: all its components)"
    if beats:
        key = beats.most_common(1)[0][0]
        return key[0], key[1], f"system {key[0]} component {key[1]} (MAV_TYPE {kinds[key][0]}, " \
                               f"MAV_AUTOPILOT {kinds[key][1]})"
    att = Counter((m.get_srcSystem(), m.get_srcComponent()) for m in msgs if m.get_type() == "ATTITUDE")
    if att:
        key = att.most_common(1)[0][0]
        return key[0], key[1], f"system {key[0]} component {key[1]} (no vehicle HEARTBEAT: most ATTITUDE)"
    return None, None, "no vehicle"


def read_tlog(path, data: bytes, *, system_id=None) -> TelemetryLog:
    """Read a MAVLink telemetry log (module docstring); ``data`` is the file's content."""
    counters = Counters()
    if count_packets(data, stop=MAX_TLOG_PACKETS + 1) > MAX_TLOG_PACKETS:
        raise TelemetryError(f"{path}: more than {MAX_TLOG_PACKETS} MAVLink packets, the most a tlog may hold "
                             f"(each about 1.3 kB of memory while it is read); split the log")
    msgs = _decode_all(data, counters)
    if not msgs:
        raise TelemetryError(f"{path}: no MAVLink packet could be decoded ({len(data)} bytes); expected a MAVLink "
                             "telemetry log (.tlog: 8-byte time stamps, each followed by a MAVLink 1 or 2 packet)")
    sysid, compid, vehicle = choose_vehicle(msgs, system_id)
    if sysid is None:
        raise TelemetryError(f"{path}: {len(msgs)} MAVLink packets but no vehicle (no HEARTBEAT of a vehicle and no "
                             "ATTITUDE); expected the telemetry of a vehicle")
    rec = Records()
    params: dict[str, float] = {}
    last_seq = None
    for m in msgs:
        src = (m.get_srcSystem(), m.get_srcComponent())
        if src[0] != sysid or (compid is not None and src[1] != compid):
            counters.other_senders[src] += 1
            continue
        name = m.get_type()
        counters.read[name] += 1
        seq = m.get_seq()
        if last_seq is not None and (gap := (seq - last_seq - 1) % 256) and gap != 255:  # 255: a repeat
            counters.lost["gaps"] += 1
            counters.lost["packets"] += gap
        last_seq = seq
        if name.startswith("UNKNOWN"):
            counters.drop("unknown_message", name)
            continue
        if name == "PARAM_VALUE":
            params[label_text(m.param_id)] = float(m.param_value)
            continue
        if name == "NAMED_VALUE_FLOAT":
            label = label_text(m.name)
            if label in CONTROL_NAMES:
                rec.add("NVF:" + label, m.time_boot_ms * 1e-3, (m.value,), ("value",), number=seq)
            continue
        spec = FIELDS.get(name)
        if spec is None:
            continue
        tfield, scale, fields = spec
        t = message_time(m, tfield, scale)
        row = tuple(getattr(m, f, 0) for f in fields)
        rec.add(name, t, row, fields, number=seq)  # a repeated packet has the sequence number of its original
    tables, segments = rec.finish(counters, strict=True)
    streams = _streams(tables, counters)
    return TelemetryLog(str(path), "tlog", vehicle, streams, params, segments, counters)


def convert(name: str, c: dict) -> list[tuple[str, np.ndarray, dict]]:
    """The SI samples of one message type: ``[(stream, ok, fields), ...]`` (module docstring for the units).

    ``c`` maps the message's field names (:data:`FIELDS`) to values: whole columns of a log (numpy arrays,
    the replay) or one message's numbers (the live daemon, :mod:`service.live`); ``ok`` says which samples
    are valid (same shape). One conversion for both, so that a live state equals the replay's. The priority
    between messages that give the same stream (IMUs, pressure sources) is the caller's: :data:`IMU_PRIORITY`,
    :data:`PRESSURE_PRIORITY`.
    """
    if name == "ATTITUDE":
        return [("attitude", np.ones(np.shape(c["roll"]), bool), {
            "roll": c["roll"], "pitch": c["pitch"], "yaw": c["yaw"], "p": c["rollspeed"], "q": c["pitchspeed"],
            "r": c["yawspeed"]})]
    if name in IMU_PRIORITY:
        if name == "HIGHRES_IMU":
            acc, gyr = 1.0, 1.0
            ok = (np.asarray(c["fields_updated"]).astype(np.int64) & 0b111) == 0b111
        else:
            acc, gyr = MG, 1e-3
            ok = np.ones(np.shape(c["xacc"]), bool)
        return [("accel", ok, {"ax": c["xacc"] * acc, "ay": c["yacc"] * acc, "az": c["zacc"] * acc}),
                ("gyro", ok, {"p": c["xgyro"] * gyr, "q": c["ygyro"] * gyr, "r": c["zgyro"] * gyr})]
    if name == "LOCAL_POSITION_NED":
        ok = np.ones(np.shape(c["x"]), bool)
        return [("velocity_ned", ok, {"vn": c["vx"], "ve": c["vy"], "vd": c["vz"]}),
                ("position_ned", ok, {"n": c["x"], "e": c["y"], "d": c["z"]})]
    if name == "GLOBAL_POSITION_INT":
        ok = (np.asarray(c["lat"]) != 0) | (np.asarray(c["lon"]) != 0)
        return [("global_position", ok, {"lat": np.radians(c["lat"] * 1e-7), "lon": np.radians(c["lon"] * 1e-7),
                                         "alt": c["alt"] * 1e-3}),
                ("velocity_ned", np.ones(np.shape(ok), bool), {"vn": c["vx"] * 0.01, "ve": c["vy"] * 0.01,
                                                               "vd": c["vz"] * 0.01})]
    if name == "VFR_HUD":
        ok = np.ones(np.shape(c["airspeed"]), bool)
        return [("airspeed", ok, {"airspeed": c["airspeed"]}), ("climb", ok, {"climb": c["climb"]})]
    if name in ("SCALED_PRESSURE", "SCALED_PRESSURE2", "SCALED_PRESSURE3"):
        return [("pressure", np.asarray(c["press_abs"]) > 0, {"pressure": c["press_abs"] * 100.0,
                                                              "temperature": c["temperature"] * 0.01 + 273.15})]
    if name == "HIGHRES_IMU:pressure":
        bits = np.asarray(c["fields_updated"]).astype(np.int64)
        ok = ((bits & (1 << 9)) != 0) & (np.asarray(c["abs_pressure"]) > 0)
        temp = np.where((bits & (1 << 12)) != 0, c["temperature"] + 273.15, np.nan)
        return [("pressure", ok, {"pressure": c["abs_pressure"] * 100.0, "temperature": temp})]
    if name == "RPM":
        return [("rotor_speed", np.asarray(c["rpm1"]) > 0, {"omega": c["rpm1"] * (2 * math.pi / 60.0)})]
    if name == "WIND":
        d = np.radians(c["direction"])  # where the wind comes from
        return [("wind", np.ones(np.shape(d), bool), {"wn": -c["speed"] * np.cos(d), "we": -c["speed"] * np.sin(d),
                                                       "wd": c["speed_z"]})]
    if name == "SERVO_OUTPUT_RAW":
        return [("servo", np.asarray(c["port"]) == 0, {f"ch{i}": c[f"servo{i}_raw"] for i in range(1, 17)})]
    return []


#: Pressure sources, best first (HIGHRES_IMU's pressure only when no SCALED_PRESSURE* is logged).
PRESSURE_PRIORITY = ("SCALED_PRESSURE", "SCALED_PRESSURE2", "SCALED_PRESSURE3", "HIGHRES_IMU:pressure")
#: Reasons a converted sample is not valid, per stream (the counters' names).
INVALID_REASON = {"accel": "not_updated", "gyro": None, "global_position": "no_position", "pressure": "invalid_value",
                  "rotor_speed": "invalid_value"}


def _streams(tables, counters: Counters) -> dict[str, Stream]:
    s: dict[str, Stream] = {}

    def get(name):
        tb = tables.get(name)
        return tb if tb is not None and len(tb[0]) else None

    def put(name, t, counted=()):
        for stream, ok, f in convert(name, tables[name][2]):
            if stream in counted:
                reason = INVALID_REASON.get(stream)
                if reason:
                    counters.drop(reason, name.split(":")[0], int((~ok).sum()))
            if stream == "velocity_ned" and name == "GLOBAL_POSITION_INT":
                if "velocity_ned" not in s:
                    s[stream] = Stream(name, t, {k: np.asarray(v, float) for k, v in f.items()})
                continue
            s[stream] = Stream(name.split(":")[0], t[ok], {k: np.asarray(v, float)[ok] for k, v in f.items()})

    if get("ATTITUDE") is not None:
        put("ATTITUDE", tables["ATTITUDE"][0])
    for name in IMU_PRIORITY:
        if get(name) is not None:
            put(name, tables[name][0], counted=("accel",))
            break
    for name in ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "VFR_HUD"):
        if get(name) is not None:
            put(name, tables[name][0], counted=("global_position",))
    for name in PRESSURE_PRIORITY:
        base = name.split(":")[0]
        if get(base) is not None:
            if name != base:
                tables[name] = tables[base]
                if not np.any(convert(name, tables[name][2])[0][1]):
                    break
            put(name, tables[name][0], counted=("pressure",) if name == base else ())
            break
    for name in ("RPM", "WIND", "SERVO_OUTPUT_RAW"):
        if get(name) is not None:
            put(name, tables[name][0], counted=("rotor_speed",))
    ctl = {CONTROL_NAMES[k[4:]]: tb for k, tb in tables.items() if k.startswith("NVF:") and len(tb[0])}
    if "theta0" in ctl:
        t = ctl["theta0"][0]
        s["controls"] = Stream("NAMED_VALUE_FLOAT", t, {
            k: (np.interp(t, ctl[k][0], ctl[k][2]["value"]) if k in ctl else np.full(len(t), np.nan))
            for k in ("theta0", "A1", "B1")})
    return s
