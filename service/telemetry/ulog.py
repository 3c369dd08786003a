"""PX4 ULog files (``.ulg``) through pyulog (extra ``replay``).

Topics (first instance of each): ``vehicle_attitude`` (quaternion ``q`` body to NED, Hamilton, w first;
body rates), ``sensor_combined`` (``gyro_rad``, ``accelerometer_m_s2``; in the 2016 layout also
``baro_alt_meter`` and ``baro_temp_celcius``), ``vehicle_local_position`` (``x y z vx vy vz`` NED),
``vehicle_global_position`` (``lat lon`` degrees, ``alt`` m), ``vehicle_air_data`` / ``sensor_baro``
(pressure), ``airspeed``, ``wind_estimate``, ``rpm``, ``actuator_outputs``. Times are the topics'
``timestamp`` [us since boot]. A baro altitude without a pressure (2016 layout) is turned back into the
static pressure it came from by the ISA (PX4 computes it from the pressure with the standard atmosphere).

pyulog reads a damaged file up to the damage and says so (``file_corruption``): counted as ``corrupt``. A topic
whose format lacks the fields a stream needs (a damaged definition) is counted ``bad_format``, a parameter
whose value is not a number ``bad_parameter``.
Logged dropouts are counted (``dropout``, one per dropout, their total length in the log notes).

Clock: the topics' samples are put back in the order of their messages in the file (as pyulog accepted
them) and go through the readers' shared clock rule (:func:`service.telemetry._common.resolve_clock`): a
time stamp that disagrees with its neighbours (the topic's own and the file's other topics') is an outlier,
dropped and counted (``time_outlier``), not a new time base; a repeated time within a topic is
``duplicate_time``, one going back ``time_backwards``, a zero time stamp (never set) ``no_clock``. Were the
file order not available (another pyulog), the samples are merged by time instead, and the rule has only
each topic's own order to go by (the log notes say so).
"""

from __future__ import annotations

import contextlib
import io
import math

import numpy as np

from service.errors import TelemetryError
from service.telemetry._common import Counters, Stream, TelemetryLog, resolve_clock
from tablegen.atmosphere import H_MAX, isa

MAGIC = b"ULog\x01\x12\x35"
RELATIVE_TIMESTAMP_INVALID = 0x7FFFFFFF
TOPICS = ("vehicle_attitude", "sensor_combined", "vehicle_local_position", "vehicle_global_position",
          "vehicle_air_data", "sensor_baro", "airspeed", "wind_estimate", "rpm", "actuator_outputs")


def _pyulog():
    try:
        from pyulog import ULog
    except ImportError:
        raise TelemetryError("reading a .ulg needs pyulog: pip install 'qsam[replay]'") from None
    return _ordered(ULog)


def _ordered(ULog):
    """pyulog's ULog that also records, in file order, the message id of every data message it accepted
    (``_qsam_order``): the order the clock rule compares neighbours in. Where pyulog's internals differ,
    the plain ULog (no order; :func:`read_ulog` then merges by time)."""
    base = getattr(ULog, "_MessageData", None)
    if base is None or not hasattr(base, "initialize"):
        return ULog

    class _Data(base):
        def initialize(self, data, header, subscriptions, ulog_object, *args, **kwargs):
            bad = super().initialize(data, header, subscriptions, ulog_object, *args, **kwargs)
            if not bad:
                msg_id = int.from_bytes(data[:2], "little")
                if msg_id in subscriptions:
                    ulog_object._qsam_order.append(msg_id)
            return bad

    class _OrderedULog(ULog):
        _MessageData = _Data

        def __init__(self, *args, **kwargs):
            self._qsam_order = []
            super().__init__(*args, **kwargs)

    return _OrderedULog


def quaternion_to_euler(q0, q1, q2, q3):
    """Roll, pitch, yaw [rad] (Z-Y-X Euler angles) of a body-to-NED unit quaternion (w, x, y, z)."""
    roll = np.arctan2(2 * (q0 * q1 + q2 * q3), 1 - 2 * (q1 * q1 + q2 * q2))
    pitch = np.arcsin(np.clip(2 * (q0 * q2 - q3 * q1), -1.0, 1.0))
    yaw = np.arctan2(2 * (q0 * q3 + q1 * q2), 1 - 2 * (q2 * q2 + q3 * q3))
    return roll, pitch, yaw


def read_ulog(path, data: bytes) -> TelemetryLog:
    """Read a PX4 ULog (module docstring); ``data`` is the file's content."""
    ULog = _pyulog()
    counters = Counters()
    notes: list[str] = []
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            ulog = ULog(io.BytesIO(data), list(TOPICS))
    except Exception as exc:  # pyulog raises assorted errors on a file it cannot parse at all
        raise TelemetryError(f"{path}: not a readable PX4 ULog ({type(exc).__name__}: {exc}); expected a .ulg "
                             "file with its definitions section") from None
    if ulog.file_corruption:
        counters.drop("corrupt")
        notes.append("pyulog detected a damaged section and read around it")
    if ulog.dropouts:
        counters.drop("dropout", n=len(ulog.dropouts))
        notes.append(f"{len(ulog.dropouts)} logged dropouts, {sum(d.duration for d in ulog.dropouts)} ms in all")
    topics = _clocked_topics(ulog, counters, notes)
    if not topics:
        raise TelemetryError(f"{path}: a PX4 ULog without any of the topics {', '.join(TOPICS[:4])}, ...; expected "
                             "a flight log with the vehicle's attitude and sensors")
    s: dict[str, Stream] = {}

    def get(name, keys):
        """The topic's ``(t, columns)`` when it has the fields ``keys``; else None (a damaged format
        definition: its samples counted ``bad_format``)."""
        tb = topics.get(name)
        if tb is None:
            return None
        if not all(k in tb[1] for k in keys):
            counters.drop("bad_format", name, len(tb[0]))
            return None
        return tb

    if (tb := get("vehicle_attitude", [f"q[{i}]" for i in range(4)])) is not None:
        t, c = tb
        roll, pitch, yaw = quaternion_to_euler(*(c[f"q[{i}]"].astype(float) for i in range(4)))
        f = {"roll": roll, "pitch": pitch, "yaw": yaw}
        if all(k in c for k in ("rollspeed", "pitchspeed", "yawspeed")):
            f |= {"p": c["rollspeed"].astype(float), "q": c["pitchspeed"].astype(float),
                  "r": c["yawspeed"].astype(float)}
        s["attitude"] = Stream("vehicle_attitude", t, f)
    if (tb := get("sensor_combined", [f"{v}[{i}]" for v in ("accelerometer_m_s2", "gyro_rad")
                                        for i in range(3)])) is not None:
        t, c = tb
        s["accel"] = Stream("sensor_combined", t, {k: c[f"accelerometer_m_s2[{i}]"].astype(float)
                                                   for i, k in enumerate(("ax", "ay", "az"))})
        s["gyro"] = Stream("sensor_combined", t, {k: c[f"gyro_rad[{i}]"].astype(float)
                                                  for i, k in enumerate(("p", "q", "r"))})
    if (tb := get("vehicle_local_position", ("x", "y", "z", "vx", "vy", "vz"))) is not None:
        t, c = tb
        def valid(key, flag):  # NaN where the estimator flags the value invalid
            v = c[key].astype(float)
            return np.where(c[flag] != 0, v, np.nan) if flag in c else v

        vel = {"vn": valid("vx", "v_xy_valid"), "ve": valid("vy", "v_xy_valid"), "vd": valid("vz", "v_z_valid")}
        pos = {"n": valid("x", "xy_valid"), "e": valid("y", "xy_valid"), "d": valid("z", "z_valid")}
        for what, f in (("velocity_ned", vel), ("position_ned", pos)):
            bad = ~np.isfinite(f["vn" if what == "velocity_ned" else "n"])
            counters.drop("invalid_value", f"vehicle_local_position.{what}", int(bad.sum()))
            s[what] = Stream("vehicle_local_position", t, f)
    if (tb := get("vehicle_global_position", ("lat", "lon", "alt"))) is not None:
        t, c = tb
        s["global_position"] = Stream("vehicle_global_position", t, {
            "lat": np.radians(c["lat"].astype(float)), "lon": np.radians(c["lon"].astype(float)),
            "alt": c["alt"].astype(float)})
    pressure = _pressure(topics, counters)
    if pressure is not None:
        s["pressure"] = pressure
    if (tb := topics.get("airspeed")) is not None:
        t, c = tb
        key = next((k for k in ("true_airspeed_m_s", "indicated_airspeed_m_s") if k in c), None)
        if key:
            s["airspeed"] = Stream("airspeed", t, {"airspeed": c[key].astype(float)})
    if (tb := get("wind_estimate", ("windspeed_north", "windspeed_east"))) is not None:
        t, c = tb
        s["wind"] = Stream("wind_estimate", t, {"wn": c["windspeed_north"].astype(float),
                                                "we": c["windspeed_east"].astype(float), "wd": np.zeros(len(t))})
    if (tb := topics.get("rpm")) is not None:
        t, c = tb
        key = next((k for k in ("indicated_frequency_rpm", "estimated_rpm", "rpm_estimate") if k in c), None)
        if key:
            v = c[key].astype(float)
            ok = v > 0
            counters.drop("invalid_value", "rpm", int((~ok).sum()))
            s["rotor_speed"] = Stream("rpm", t[ok], {"omega": v[ok] * (2 * math.pi / 60.0)})
    if (tb := topics.get("actuator_outputs")) is not None:
        t, c = tb
        s["servo"] = Stream("actuator_outputs", t, {f"ch{i + 1}": c[f"output[{i}]"].astype(float)
                                                    for i in range(16) if f"output[{i}]" in c})
    params = {}
    for k, v in ulog.initial_parameters.items():
        try:
            params[str(k)] = float(v)
        except (TypeError, ValueError):  # a damaged parameter message: its value is not a number
            counters.drop("bad_parameter")
    spans = topics.pop(None)
    vehicle = "PX4" + (f" ({ulog.msg_info_dict['ver_hw']})" if "ver_hw" in ulog.msg_info_dict else "")
    return TelemetryLog(str(path), "ulog", vehicle, s, params, spans, counters, notes)


def _clocked_topics(ulog, counters: Counters, notes: list[str]) -> dict:
    """``{topic: (timeline, columns)}`` of the first instance of each topic read, on the clock of
    :func:`resolve_clock` (module docstring), and under the key None the segments."""
    chosen = {}
    for d in ulog.data_list:
        if d.multi_id == 0 and d.name not in chosen:
            if "timestamp" not in d.data:  # a damaged format definition
                counters.read[d.name] += len(next(iter(d.data.values()), ()))
                counters.drop("bad_format", d.name, len(next(iter(d.data.values()), ())))
                continue
            chosen[d.name] = d
    if not chosen:
        return {}
    ids = {d.msg_id: k for k, d in enumerate(chosen.values())}
    lengths = [len(d.data["timestamp"]) for d in chosen.values()]
    order = np.asarray([m for m in getattr(ulog, "_qsam_order", ()) if m in ids], np.int64)
    kind = np.array([ids[m] for m in order.tolist()], np.int64) if order.size else np.zeros(0, np.int64)
    if len(kind) != sum(lengths) or np.any(np.bincount(kind, minlength=len(lengths)) != lengths):
        kind = None  # the file order is not known: merged by time below
    stamps = [d.data["timestamp"].astype(float) * 1e-6 for d in chosen.values()]
    if kind is None:
        kind = np.concatenate([np.full(n, k, np.int64) for k, n in enumerate(lengths)])
        kind = kind[np.argsort(np.concatenate(stamps), kind="stable")]
        notes.append("the file order of the samples is not known (pyulog's internals differ): merged by time")
    # the position of each topic's samples in the log's order (a topic's own samples stay in file order)
    where = [np.flatnonzero(kind == k) for k in range(len(lengths))]
    t = np.empty(len(kind))
    for k, pos in enumerate(where):
        t[pos] = stamps[k]
    unset = t <= 0  # a time stamp never set: no clock (not the carried time of the others)
    names = dict(enumerate(chosen))
    for k, pos in enumerate(where):
        counters.read[names[k]] += len(pos)
        counters.drop("no_clock", names[k], int(unset[pos].sum()))
    timed = np.flatnonzero(~unset)
    clock = resolve_clock(t[timed], kind[timed], counters, names, strict=True, late_reason="time_outlier")
    keep = np.zeros(len(t), bool)
    keep[timed] = clock.keep
    timeline = np.full(len(t), np.nan)
    timeline[timed] = clock.timeline
    out = {}
    for k, (name, d) in enumerate(chosen.items()):
        ok = keep[where[k]]
        out[name] = (timeline[where[k]][ok], {c: v[ok] for c, v in d.data.items()})
    out[None] = clock.segments
    return out


def _pressure(topics, counters: Counters) -> Stream | None:
    for name, pkey, tkey in (("vehicle_air_data", "baro_pressure_pa", "baro_temp_celcius"),
                             ("sensor_baro", "pressure", "temperature")):
        tb = topics.get(name)
        if tb is not None and pkey in tb[1]:
            t, c = tb
            p = c[pkey].astype(float)
            if name == "sensor_baro" and np.nanmedian(p) < 2000:  # old sensor_baro: hPa
                p = p * 100.0
            ok = p > 0
            counters.drop("invalid_value", name, int((~ok).sum()))
            temp = c[tkey].astype(float) + 273.15 if tkey in c else np.full(len(t), np.nan)
            return Stream(name, t[ok], {"pressure": p[ok], "temperature": temp[ok]})
    for name in ("vehicle_air_data", "sensor_combined"):
        tb = topics.get(name)
        if tb is not None and "baro_alt_meter" in tb[1]:
            t, c = tb
            h = c["baro_alt_meter"].astype(float)
            ok = np.isfinite(h) & (h >= -500.0) & (h <= H_MAX)
            if "baro_timestamp_relative" in c:  # PX4's RELATIVE_TIMESTAMP_INVALID: no baro sample
                ok &= c["baro_timestamp_relative"].astype(np.int64) != RELATIVE_TIMESTAMP_INVALID
            if not ok.any():
                counters.drop("not_reported", f"{name}.baro_alt_meter", len(h))
                continue
            counters.drop("invalid_value", name, int((~ok).sum()))
            temp = c["baro_temp_celcius"].astype(float)[ok] + 273.15 if "baro_temp_celcius" in c else \
                np.full(int(ok.sum()), np.nan)
            return Stream(f"{name}.baro_alt_meter (ISA pressure)", t[ok],
                          {"pressure": np.asarray(isa(h[ok]).pressure, float), "temperature": temp})
    return None
