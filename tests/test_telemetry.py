"""Telemetry readers, the state and the simulated-flight tlog (docs/architecture.md §4, §6).

Real components throughout: the recorded logs of others (a ``shared/flightlogs`` folder next to the
repository, described in its SOURCES.md; the tests skip, naming the path, when it is absent), tlogs written
with pymavlink, and the real ``tablegen simulate --out x.tlog`` program. Expected values come from outside
the code under test: the logs' documented contents (durations, junk lines, dropouts, sequence gaps), the
physics of steady flight (an accelerometer reads -g along the vertical) and the simulator's own time history.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.conftest import REPO, run_cli

pytest.importorskip("pymavlink")

LOGS = REPO.parent / "shared" / "flightlogs"
G = 9.80665
# file -> (format, duration [s] per SOURCES.md)
REAL = {
    "tradheli_brownout.log": ("dataflash-text", 173.0),
    "log171.bin": ("dataflash-bin", 254.0),
    "vtol.tlog": ("tlog", 208.0),
    "sample.ulg": ("ulog", 68.0),
}


def _real(name):
    path = LOGS / name
    if not path.is_file():
        pytest.skip(f"recorded flight logs not found: expected {path} (a shared/flightlogs folder next to the "
                    "repository root)")
    if name.endswith(".ulg"):
        pytest.importorskip("pyulog")
    return path


@pytest.fixture(scope="module")
def real_logs():
    from service.telemetry import read_log

    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = read_log(_real(name))
        return cache[name]

    return get


# ---------------------------------------------------------------------------------------------------------
# recorded logs of others


@pytest.mark.parametrize("name", list(REAL))
def test_real_log_reads_to_the_end_with_plausible_values(real_logs, name):
    log = real_logs(name)
    print(log.summary())
    fmt, duration = REAL[name]
    assert log.format == fmt
    assert log.counters.n_read > 4000
    # the flight's length as SOURCES.md gives it (within 10 %: the logs' first and last records differ by type)
    assert log.duration == pytest.approx(duration, rel=0.10)
    att = log.streams["attitude"]
    assert len(att) > 800
    assert np.all(np.abs(att["roll"]) <= math.pi + 1e-6) and np.all(np.abs(att["pitch"]) <= math.pi / 2 + 1e-6)
    assert np.all(np.abs(att["yaw"]) <= math.pi + 1e-6)
    for s in log.streams.values():  # the timeline never goes back
        assert np.all(np.diff(s.t) >= 0), s.source
    if "accel" in log.streams:  # about g: at rest and, on average, in flight
        a = log.streams["accel"]
        mag = np.sqrt(a["ax"] ** 2 + a["ay"] ** 2 + a["az"] ** 2)
        assert 0.9 * G < np.median(mag) < 1.1 * G
        assert np.median(a["az"]) < -0.8 * G  # z down: the accelerometer reads -g in level attitude
    if "velocity_ned" in log.streams:
        v = log.streams["velocity_ned"]
        speed = np.hypot(v["vn"], v["ve"])
        assert not np.any(speed > 60.0)  # small vehicles: well under 60 m/s (NaN: not estimated)


def test_what_the_real_logs_are_known_to_contain(real_logs):
    """SOURCES.md: five junk lines before the first FMT of the tradheli log, GPS records before the fix in
    log171.bin, a 1.4 s jump back of time_boot_ms and 22 sequence gaps in vtol.tlog, four ULog dropouts."""
    heli = real_logs("tradheli_brownout.log")
    assert heli.counters.by_reason()["junk_lines"] == 5
    assert "GPS time-of-week" in heli.notes[0]
    assert {"attitude", "velocity_ned", "collective"} <= set(heli.streams) and "accel" not in heli.streams
    assert heli.params["H_COL_MAX"] == 1678.0
    b = real_logs("log171.bin")
    assert b.counters.by_reason()["no_gps_fix"] > 0
    alt = b.streams["global_position"]["alt"]
    assert np.ptp(alt) < 50.0  # no bogus pre-fix altitudes left
    p = b.streams["pressure"]
    assert 9.0e4 < np.median(p["pressure"]) < 1.0e5  # Canberra field, about 580 m
    v = real_logs("vtol.tlog")
    assert v.counters.by_reason()["late_packet"] > 0 and len(v.segments) == 1
    assert v.counters.lost["gaps"] == 22
    assert v.vehicle.startswith("system 1 component 1")
    u = real_logs("sample.ulg")
    assert u.counters.by_reason()["dropout"] == 4


@pytest.mark.parametrize("name", list(REAL))
def test_state_from_real_logs_flags_what_it_rests_on(real_logs, name):
    from service.state import SOURCES, build_state
    from tablegen.aircraft import load_aircraft

    log = real_logs(name)
    st = build_state(log, aircraft=load_aircraft())
    assert len(st) > 500 and np.all(np.diff(st.t) > 0)
    assert st.rate_hz <= 50.0
    for k, f in st.fields.items():
        assert f.source in SOURCES and len(f.values) == len(st.t) and f.stale.dtype == bool, k
    assert st.source("theta") == "measured"
    assert st.source("omega") == "default"  # none of them logs a rotor RPM
    dens = st.density[np.isfinite(st.density)]
    assert np.all((dens > 0.9) & (dens < 1.3))
    if name == "tradheli_brownout.log":  # no IMU: pitch rate and specific force come from other data
        assert st.source("q") == "derived" and st.source("fx") == "derived"
        assert st.source("density") == "derived" and "GPS" in st.fields["density"].origin


# ---------------------------------------------------------------------------------------------------------
# the simulated flight, through real MAVLink bytes


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    from tablegen.aircraft import load_aircraft
    from tablegen.atmosphere import isa
    from tablegen.dynamics import fly_maneuver
    from tablegen.maneuver import load_maneuver

    path = tmp_path_factory.mktemp("sim") / "step.tlog"
    man_file = "configs/maneuvers/step-collective.toml"
    p = run_cli("simulate", "--maneuver", man_file, "--out", str(path))
    assert p.returncode == 0, p.stderr
    assert "HIGHRES_IMU" in p.stdout
    man = load_maneuver(REPO / man_file)
    rho = float(isa(man.altitude).density)
    aircraft, _, sim = fly_maneuver(load_aircraft(), man, rho)
    return path, aircraft, rho, sim


def test_simulated_tlog_is_a_helicopter_sending_mavlink2_at_its_rates(simulated):
    from service.telemetry import read_log

    path, *_ = simulated
    data = path.read_bytes()
    assert data[8] == 0xFD  # MAVLink 2 packets after the 8-byte time stamps
    log = read_log(path)
    assert log.format == "tlog" and "MAV_TYPE 4" in log.vehicle and "MAV_AUTOPILOT 3" in log.vehicle
    assert log.counters.n_dropped == 0 and not log.counters.lost
    rates = {k: 1 / log.streams[k].median_interval for k in ("attitude", "accel", "velocity_ned", "pressure",
                                                               "rotor_speed")}
    assert rates == pytest.approx({"attitude": 50, "accel": 50, "velocity_ned": 10, "pressure": 5,
                                   "rotor_speed": 10}, rel=1e-6)


def test_simulated_manoeuvre_round_trip_gives_the_simulators_state(simulated):
    """Pitch, pitch rate, airspeed, flight path and specific force read back from the tlog match the
    simulation (float32 fields: errors of order 1e-6)."""
    from service.state import build_state
    from service.telemetry import read_log
    from tablegen.atmosphere import isa
    from tablegen.telemetry_out import BOOT_TIME_AT_START_S

    path, aircraft, rho, sim = simulated
    st = build_state(read_log(path))
    assert st.rate_hz == pytest.approx(50.0)
    ts = st.t - BOOT_TIME_AT_START_S
    man = ts >= -1e-9
    assert ts[man][-1] == pytest.approx(sim.t[-1])

    def ref(a, sel):
        return np.interp(ts[sel], sim.t, a)

    assert np.abs(st.theta[man] - ref(sim.column("theta_b"), man)).max() < 1e-6
    assert np.abs(st.q[man] - ref(sim.column("q"), man)).max() < 1e-6
    assert np.ptp(st.q[man]) > np.radians(3.0)  # the step does move the pitch rate
    pos = man & (np.abs(ts * 10 - np.round(ts * 10)) < 1e-6)  # the LOCAL_POSITION_NED samples (10 Hz)
    assert pos.sum() == 16
    assert np.abs(st.airspeed[pos] - ref(sim.airspeed, pos)).max() < 1e-4
    assert np.abs(st.flight_path[pos] - ref(sim.flight_path, pos)).max() < 1e-6
    assert np.abs(st.u[pos] - ref(sim.column("u"), pos)).max() < 1e-4
    assert np.abs(st.w[pos] - ref(sim.column("w"), pos)).max() < 1e-4
    # specific force: in the trimmed lead, steady flight: f = (g sin theta, 0, -g cos theta)
    lead = ts < 0
    assert lead.sum() == 100
    assert np.abs(st.fx[lead] - G * np.sin(st.theta[lead])).max() < 1e-5
    assert np.abs(st.fz[lead] + G * np.cos(st.theta[lead])).max() < 1e-5
    # in the manoeuvre: the kinematic f = (du/dt + q w + g sin theta, dw/dt - q u - g cos theta) from the
    # simulated u, w (central differences), away from the collective step (0.1 s) and the ends
    u, w, q, th = (sim.column(c) for c in ("u", "w", "q", "theta_b"))
    fx = np.gradient(u, sim.t) + q * w + G * np.sin(th)
    fz = np.gradient(w, sim.t) - q * u - G * np.cos(th)
    away = man & (np.abs(ts - 0.1) > 0.03) & (ts > 0.02) & (ts < sim.t[-1] - 0.02)
    assert np.abs(st.fx[away] - ref(fx, away)).max() < 0.01
    assert np.abs(st.fz[away] - ref(fz, away)).max() < 0.01
    assert np.ptp(st.fz[man]) > 1.0  # the collective step loads the airframe by more than 0.1 g
    # air data, rotor speed, controls
    assert st.source("density") == "derived" and st.density[0] == pytest.approx(rho, rel=1e-4)
    h = sim.column("h")
    assert np.abs(st.pressure[man] - ref(np.asarray(isa(h).pressure), man)).max() < 2.0
    assert st.source("omega") == "measured" and st.omega == pytest.approx(aircraft.rotor.omega, rel=1e-6)
    assert np.abs(st.theta0[pos] - ref(sim.theta0, pos)).max() < 1e-6
    assert st.d[pos] == pytest.approx(-ref(h, pos), abs=1e-3)
    assert not any(st.stale(k).any() for k in ("theta", "q", "u", "w", "fx", "fz", "density", "omega"))


# ---------------------------------------------------------------------------------------------------------
# hand-written tlogs: senders, time, damage


def _writer(fh, sysid, compid):
    from tablegen.telemetry_out import TlogWriter

    return TlogWriter(fh, sysid, compid)


def test_mixed_senders_are_filtered_to_the_vehicle(tmp_path):
    from service.telemetry import read_log

    path = tmp_path / "mixed.tlog"
    with open(path, "wb") as fh:
        heli, gcs, other = _writer(fh, 1, 1), _writer(fh, 255, 190), _writer(fh, 2, 1)
        for i in range(50):
            t = 1.7e9 + 0.1 * i
            heli.send(t, heli.mav.attitude_encode(1000 + 100 * i, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0))
            other.send(t, other.mav.attitude_encode(5000 + 100 * i, 0.0, -0.5, 0.0, 0.0, 0.0, 0.0))
            if i % 10 == 0:
                heli.send(t, heli.mav.heartbeat_encode(4, 3, 145, 0, 4))
                gcs.send(t, gcs.mav.heartbeat_encode(6, 8, 0, 0, 0))
                gcs.send(t, gcs.mav.heartbeat_encode(6, 8, 0, 0, 0))
            if i % 20 == 0:
                other.send(t, other.mav.heartbeat_encode(2, 3, 145, 0, 4))
    log = read_log(path)
    att = log.streams["attitude"]
    assert len(att) == 50 and np.all(att["pitch"] == np.float32(0.1))
    assert log.counters.other_senders[(255, 190)] == 10 and log.counters.other_senders[(2, 1)] == 53
    picked = read_log(path, system_id=2)
    assert len(picked.streams["attitude"]) == 50 and np.all(picked.streams["attitude"]["pitch"] == np.float32(-0.5))


def test_time_going_back_late_packets_dropped_and_reboot_starts_a_segment(tmp_path):
    from service.telemetry import read_log

    path = tmp_path / "time.tlog"
    boot_ms = [1000 + 100 * i for i in range(100)]  # 10 s of flight
    boot_ms.insert(60, boot_ms[59] - 1400)  # one late packet, 1.4 s old (as in vtol.tlog)
    boot_ms.insert(30, boot_ms[29])  # one duplicate
    boot_ms += [500 + 100 * i for i in range(50)]  # reboot: the clock starts again
    with open(path, "wb") as fh:
        w = _writer(fh, 1, 1)
        w.send(1.7e9, w.mav.heartbeat_encode(4, 3, 145, 0, 4))
        for k, ms in enumerate(boot_ms):
            w.send(1.7e9 + (k // 20) * 2.0, w.mav.attitude_encode(ms, 0.0, 0.01 * (k % 7), 0.0, 0.0, 0.0, 0.0))
    log = read_log(path)
    reasons = log.counters.by_reason()
    # the first HEARTBEAT comes before any vehicle time: it has no clock
    assert reasons == {"late_packet": 1, "duplicate_time": 1, "no_clock": 1}
    assert len(log.segments) == 2
    att = log.streams["attitude"]
    assert len(att) == 150 and np.all(np.diff(att.t) > 0)
    (a0, b0), (a1, b1) = log.segments
    assert (b0 - a0, b1 - a1) == pytest.approx((9.9, 4.9)) and a1 - b0 == pytest.approx(1.0)


def test_truncated_and_junk_damaged_tlogs_are_read_around_the_damage(simulated, tmp_path):
    from service.telemetry import read_log

    path, *_ = simulated
    data = path.read_bytes()
    full = read_log(path).counters.n_read
    starts = [0]  # record boundaries: 8-byte time stamp, 10-byte MAVLink 2 header, payload, 2-byte checksum
    while starts[-1] < len(data):
        starts.append(starts[-1] + 8 + 10 + data[starts[-1] + 9] + 2)
    assert starts[-1] == len(data)
    # cut in the record that starts nearest the middle: in its time stamp, its header, its payload
    start = starts[len(starts) // 2]
    for into in (3, 10, 13, 30):
        (tmp_path / "cut.tlog").write_bytes(data[:start + into])
        log = read_log(tmp_path / "cut.tlog")
        assert log.counters.by_reason()["truncated"] == 1 and "junk_bytes" not in log.counters.by_reason()
        assert log.counters.dropped[("truncated_bytes", "-")] == into
        assert 0.4 * full < log.counters.n_read < 0.6 * full
    # 37 junk bytes between two records: skipped and counted, every packet still read
    at = starts[len(starts) // 3]
    junk = bytes(range(1, 38))
    (tmp_path / "junk.tlog").write_bytes(data[:at] + junk + data[at:])
    log = read_log(tmp_path / "junk.tlog")
    assert log.counters.n_read == full and log.counters.by_reason()["junk_bytes"] == 37
    # a damaged packet (one flipped payload byte): its checksum fails, the rest is read
    bad = bytearray(data)
    bad[at + 8 + 12] ^= 0xFF
    (tmp_path / "bad.tlog").write_bytes(bytes(bad))
    log = read_log(tmp_path / "bad.tlog")
    assert log.counters.by_reason()["bad_packet"] == 1 and log.counters.n_read == full - 1


def test_truncated_dataflash_logs_are_read_up_to_the_damage(tmp_path):
    from service.telemetry import read_log

    b = _real("log171.bin").read_bytes()
    (tmp_path / "half.bin").write_bytes(b[: len(b) // 2 + 7])
    log = read_log(tmp_path / "half.bin")
    assert "truncated" in log.counters.by_reason() or "junk_bytes" in log.counters.by_reason()
    assert 100 < log.duration < 200 and len(log.streams["attitude"]) > 1000
    text = _real("tradheli_brownout.log").read_bytes()
    (tmp_path / "half.log").write_bytes(text[: len(text) // 2 + 11])  # ends in the middle of a line
    log = read_log(tmp_path / "half.log")
    assert log.counters.by_reason().get("truncated", 0) + log.counters.by_reason().get("bad_record", 0) == 1
    assert len(log.streams["attitude"]) > 400


@pytest.mark.parametrize("content, expect", [
    (b"", "empty"),
    (b"\x00\x01\x02\x03 this is not a flight log " * 20, "not a telemetry log"),
    (b"\x89PNG\r\n\x1a\n" + bytes(200), "not a telemetry log"),
])
def test_unknown_or_empty_files_are_refused_naming_the_file(tmp_path, content, expect):
    from service.errors import TelemetryError
    from service.telemetry import read_log
    from tablegen.errors import UserError

    path = tmp_path / "flight.dat"
    path.write_bytes(content)
    with pytest.raises(TelemetryError) as exc:
        read_log(path)
    assert isinstance(exc.value, UserError)
    msg = str(exc.value)
    assert str(path) in msg and expect in msg and ".tlog" in msg and ".ulg" in msg


def test_a_tlog_name_on_garbage_or_a_missing_file_is_refused(tmp_path):
    from service.errors import TelemetryError
    from service.telemetry import read_log

    path = tmp_path / "x.tlog"
    path.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(TelemetryError, match="no MAVLink packet could be decoded"):
        read_log(path)
    with pytest.raises(TelemetryError, match="no such file"):
        read_log(tmp_path / "missing.tlog")


def test_state_without_velocity_flags_the_air_data_missing(tmp_path):
    """A log with attitude alone: the state is built; air velocity is missing and stale, density ISA."""
    from service.state import build_state
    from service.telemetry import read_log

    path = tmp_path / "att.tlog"
    with open(path, "wb") as fh:
        w = _writer(fh, 1, 1)
        w.send(1.7e9, w.mav.heartbeat_encode(4, 3, 145, 0, 4))
        for i in range(200):
            w.send(1.7e9 + 0.02 * i, w.mav.attitude_encode(20 * i, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0))
    st = build_state(read_log(path))
    assert st.rate_hz == pytest.approx(50.0) and len(st) == 200
    assert st.source("u") == "missing" and st.stale("u").all() and np.isnan(st.u).all()
    assert st.source("density") == "default" and st.density == pytest.approx(1.225, rel=1e-3)
    assert st.source("q") == "measured" and st.source("theta") == "measured"


def _attitude_tlog(path, boot_ms):
    with open(path, "wb") as fh:
        w = _writer(fh, 1, 1)
        w.send(1.7e9, w.mav.heartbeat_encode(4, 3, 145, 0, 4))
        for k, ms in enumerate(boot_ms):
            w.send(1.7e9 + 0.1 * k, w.mav.attitude_encode(ms, 0.0, 0.001 * k, 0.0, 0.0, 0.0, 0.0))


def test_a_lone_time_stamp_jump_is_an_outlier_and_a_confirmed_one_a_clock_change(tmp_path):
    """docs/service.md, reading logs: a record whose time the following records do not confirm is dropped as
    ``time_outlier``, never a new time base; a jump they confirm is a gap (kept), or beyond FORWARD_JUMP_S a
    new segment (nothing dropped)."""
    from service.telemetry import read_log
    from service.telemetry._common import FORWARD_JUMP_S

    boot_ms = [1000 + 100 * i for i in range(200)]
    bad = list(boot_ms)
    bad[80] += 20_000  # 20 s ahead, once
    bad[120] += 500  # 0.5 s ahead (within the cross-type tolerance; ahead of its next two ATTITUDEs)
    _attitude_tlog(tmp_path / "lone.tlog", bad)
    log = read_log(tmp_path / "lone.tlog")
    assert log.counters.by_reason() == {"time_outlier": 2, "no_clock": 1}  # no_clock: the first HEARTBEAT
    att = log.streams["attitude"]
    expect = np.delete(np.array(boot_ms) * 1e-3, [80, 120])
    np.testing.assert_array_equal(att.t, expect)
    np.testing.assert_array_equal(att["pitch"], np.delete(np.float32(0.001 * np.arange(200)), [80, 120]))
    assert log.segments == [pytest.approx((1.0, 20.9))]
    # the vehicle stops sending for 10 s: the following records confirm the jump, a gap in one segment
    _attitude_tlog(tmp_path / "gap.tlog", boot_ms[:100] + [ms + 10_000 for ms in boot_ms[100:]])
    log = read_log(tmp_path / "gap.tlog")
    assert log.counters.by_reason() == {"no_clock": 1} and len(log.streams["attitude"]) == 200
    assert log.segments == [pytest.approx((1.0, 30.9))]
    # a confirmed jump beyond FORWARD_JUMP_S (the clock set anew): a second segment, one second on
    jump = int(2 * FORWARD_JUMP_S * 1000)
    _attitude_tlog(tmp_path / "jump.tlog", boot_ms[:100] + [ms + jump for ms in boot_ms[100:]])
    log = read_log(tmp_path / "jump.tlog")
    assert log.counters.by_reason() == {"no_clock": 1} and len(log.streams["attitude"]) == 200
    (a0, b0), (a1, b1) = log.segments
    assert (b0 - a0, a1 - b0, b1 - a1) == pytest.approx((9.9, 1.0, 9.9))


def test_outlier_rule_on_its_own():
    """time_outliers: lone jumps either way, of any size, in any position; a reboot and a gap are not."""
    from service.telemetry._common import time_outliers

    t = np.arange(100) * 0.1
    kind = np.arange(100) % 3  # three message types interleaved
    for i in (0, 1, 50, 98, 99):
        for shift in (-40.0, -2.0, 1.5, 30.0, 1e9):
            if i == 0 and shift < 0:
                continue  # nothing before it: a first record behind the next ones is just early
            bad = t.copy()
            bad[i] += shift
            out = time_outliers(bad, kind)
            assert np.flatnonzero(out).tolist() == [i], (i, shift)
            assert out[i] == (1 if shift > 0 else 2)
    reboot = np.concatenate([t, t[:50]])
    assert not time_outliers(reboot, np.arange(150) % 3).any()
    gap = np.concatenate([t, t + 100.0])
    assert not time_outliers(gap, np.arange(200) % 3).any()
    assert not time_outliers(np.full(5, np.nan), np.zeros(5)).any()
