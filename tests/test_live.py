"""The live state (service/live.py) in-process: the state built one message at a time equals the replay's
(service/state.py) on the same real MAVLink bytes; the clock rules; the zenoh JSON state's validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("pymavlink")


@pytest.fixture(scope="module")
def tlog(cyclic_climb_tlog):
    return cyclic_climb_tlog


def _messages(path):
    from service.telemetry._common import Counters
    from service.telemetry.tlog import _decode_all

    return _decode_all(path.read_bytes(), Counters())


def _live(msgs, **kw):
    from service.live import LiveState
    from tablegen.aircraft import load_aircraft

    live = LiveState(aircraft=load_aircraft(), **kw)
    out = []
    for m in msgs:
        out += live.add_message(m)
    return live, out + live.flush()


INPUTS = (("u", "u"), ("w", "w"), ("q", "q"), ("fx", "fx"), ("fz", "fz"), ("theta", "theta"), ("rho", "density"),
          ("omega", "omega"), ("theta0", "theta0"), ("B1", "B1"))


def _assert_same_state(samples, st, skip=0):
    assert len(samples) == len(st)
    np.testing.assert_allclose([s.t for s in samples], st.t, atol=1e-9)
    for key, name in INPUTS:
        np.testing.assert_allclose([s.inputs[key] for s in samples[skip:]], getattr(st, name)[skip:], rtol=1e-9,
                                   atol=1e-9, err_msg=key)  # fmt: skip


def test_live_state_of_a_replayed_log_equals_the_replay_state(tlog):
    """Issue: the live state of a replayed tlog equals the replay's, so that the predictions agree. The replay
    interpolates every input onto the attitude times; align = "interpolate" waits for the next samples."""
    from service.pipeline import _air_velocity_ned
    from service.state import build_state
    from service.telemetry import read_log
    from tablegen.aircraft import load_aircraft

    st = build_state(read_log(tlog), aircraft=load_aircraft())
    live, samples = _live(_messages(tlog), align="interpolate")
    _assert_same_state(samples, st)
    # the velocity through the air the ground observers' geometry uses: the replay's, sideslip included
    np.testing.assert_allclose([s.inputs["air_velocity"] for s in samples], _air_velocity_ned(st), rtol=1e-9,
                               atol=1e-9)  # fmt: skip
    assert not any(s.stale for s in samples)
    assert live.vehicle == (1, 1)


def test_causal_live_state_equals_the_replay_with_the_same_align(tlog):
    """align = "extrapolate" (the daemon's default) uses only what was received before each ATTITUDE, so
    ``build_state(align="extrapolate")`` (``qsam replay --align extrapolate``) reproduces it; it follows the
    10 Hz velocity along its last two samples, far closer to the interpolated state than a hold is."""
    from service.state import build_state
    from service.telemetry import read_log
    from tablegen.aircraft import load_aircraft

    log = read_log(tlog)
    inter = build_state(log, aircraft=load_aircraft())
    errors = {}
    for align in ("extrapolate", "latest"):
        st = build_state(log, aircraft=load_aircraft(), align=align)
        _, samples = _live(_messages(tlog), align=align)
        _assert_same_state(samples, st, skip=1)  # the first ATTITUDE comes before any other input: stale
        assert samples[0].stale and not any(s.stale for s in samples[1:])
        errors[align] = np.nanmax(np.abs(st.w - inter.w))
    # during the pull-up w changes by ~3 m/s per second: a 0.1 s hold errs by ~0.3 m/s, the line by < 0.05
    assert errors["latest"] > 0.1
    assert errors["extrapolate"] < 0.05 and errors["extrapolate"] < errors["latest"] / 8


def test_without_an_accelerometer_the_specific_force_is_derived_from_the_velocity(tlog, tmp_path):
    """The replay's fallback, live: no IMU in the link -> the ground velocity differentiated (backward), minus
    gravity, in body axes; the same numbers as the replay's causal state of the same (filtered) log, and
    close to the measured specific force (about (g sin theta, -g cos theta) in the climb)."""
    from service.state import build_state
    from service.telemetry import read_log
    from tablegen.aircraft import load_aircraft

    # the same tlog without its HIGHRES_IMU (id 105) records: 8-byte time + one MAVLink 2 packet per record
    raw, kept, pos = tlog.read_bytes(), [], 0
    while pos < len(raw):
        assert raw[pos + 8] == 0xFD  # tablegen simulate writes MAVLink 2, unsigned
        end = pos + 8 + 12 + raw[pos + 9]
        if int.from_bytes(raw[pos + 15:pos + 18], "little") != 105:
            kept.append(raw[pos:end])
        pos = end
    noimu = tmp_path / "noimu.tlog"
    noimu.write_bytes(b"".join(kept))
    msgs = _messages(noimu)
    assert msgs and not any(m.get_type() == "HIGHRES_IMU" for m in msgs)
    st = build_state(read_log(noimu), aircraft=load_aircraft(), align="extrapolate")
    assert st.source("fx") == "derived"
    _, samples = _live(msgs, align="extrapolate")
    _assert_same_state(samples, st, skip=2)
    measured = build_state(read_log(tlog), aircraft=load_aircraft())
    good = np.isfinite(st.fz)
    assert good[2:].all()
    assert np.max(np.abs(st.fz[good] - measured.fz[good])) < 1.0  # m/s^2, of about 9.8
    # the daemon's pre-warm peeks at the last sample before each next one: it changes nothing that follows
    from service.live import LiveState

    peeking, peeked = LiveState(aircraft=load_aircraft(), align="extrapolate"), []
    for m in msgs:
        got = peeking.add_message(m)
        peeked += got
        for smp in got:
            again = peeking.peek(smp.t)  # the same sample again, its derived specific force too
            assert again.inputs.keys() == smp.inputs.keys()
            assert again.stale == smp.stale
            np.testing.assert_equal(again.inputs, smp.inputs)
    np.testing.assert_equal([s.inputs for s in peeked], [s.inputs for s in samples[:len(peeked)]])
    assert len(peeked) > 100 and sum(not s.stale for s in peeked) > 100


def test_latest_mode_holds_inputs_without_waiting(tlog):
    """align = "latest": each sample is built at its ATTITUDE, from the latest samples (zero-order hold): the
    10 Hz velocity is then up to 0.1 s old, so u differs from the replay's interpolation during the pull-up."""
    from service.state import build_state
    from service.telemetry import read_log

    st = build_state(read_log(tlog))
    _, samples = _live(_messages(tlog), align="latest")
    assert len(samples) == len(st)
    assert samples[0].stale  # the first ATTITUDE comes before the first velocity of the log
    du = np.abs(np.array([s.inputs["u"] for s in samples]) - st.u)[1:]
    assert du.max() > 1e-3  # the hold is visible ...
    assert du.max() < 1.0  # ... and bounded by what 0.1 s of the manoeuvre changes


def test_time_going_back_is_dropped_and_a_reboot_starts_afresh(tlog):
    msgs = _messages(tlog)
    att = [m for m in msgs if m.get_type() == "ATTITUDE"]
    live, samples = _live(msgs[:400])
    n0 = len(samples)
    before = live.clock
    for m in att[:5]:  # late packets: seconds behind the clock
        assert live.add_message(m) == []
    assert live.counters["late_packet"] == 5 and live.clock == before
    live.add_message(msgs[399])  # the same record again: its time does not advance
    assert live.counters["duplicate_time"] + live.counters["time_backwards"] >= 1
    for m in msgs[:200]:  # the clock stays back: a reboot
        live.add_message(m)
    assert live.counters["reboot"] == 1 and live.clock < before
    assert n0 > 0


def test_nan_fields_are_counted_and_never_used(tlog):
    """A NaN attitude or accelerometer field is skipped field by field (the replay's finite-sample rule)."""
    from service.live import LiveState
    from service.telemetry.tlog import _mavlink

    mav = _mavlink()
    m = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    live = LiveState(align="latest")
    out = []
    for k in range(30):
        ms = 1000 + 20 * k
        pitch = math.nan if k == 10 else 0.05
        for msg in (m.attitude_encode(ms, 0.0, pitch, 0.0, 0.0, 0.0, 0.0),
                    m.highres_imu_encode(ms * 1000, 0.0, 0.0, -9.8, 0, 0, 0, 0, 0, 0, 1000.0, 0, 0, 20.0, 0b111),
                    m.local_position_ned_encode(ms, 0.0, 0.0, -100.0, 40.0, 0.0, 0.0)):  # fmt: skip
            out += live.add_message(mav.MAVLink(None).decode(bytearray(msg.pack(m))))
    assert live.counters["nonfinite_value"] == 1
    assert all(math.isfinite(s.inputs["theta"]) for s in out[1:])


def test_json_state_is_validated_naming_the_key():
    from service.live import sample_from_json

    good = {"t": 1.0, "u": 38.0, "w": 1.0, "q": 0.0, "fx": 0.3, "fz": -9.8, "theta": 0.03}
    s = sample_from_json(good)
    assert not s.stale and s.inputs["u"] == 38.0 and s.inputs["track"] == 0.0
    for bad, key in (({**good, "u": "fast"}, "state.u"), ({k: v for k, v in good.items() if k != "fz"}, "state.fz"),
                     ({**good, "speed": 3}, "unknown"), ({**good, "position": [1, 2]}, "state.position"),
                     ({**good, "t": math.inf}, "state.t"), ([1, 2], "JSON object")):  # fmt: skip
        with pytest.raises(ValueError, match=key):
            sample_from_json(bad)
    assert sample_from_json({**good, "q": math.nan}).stale
    assert sample_from_json({**good, "stale": True}).stale


def test_the_causal_resampling_rules_on_a_ramp():
    """``service.state._resample`` (the rules the live state shares), against what they say: a 10 Hz ramp
    v = 2 t is followed exactly one sample interval ahead by "extrapolate", then held; "latest" holds the last
    sample; both are stale once it is older than the timeout; with ``strict`` a sample stamped at the time
    itself is not used; an angle extrapolated across +-pi stays wrapped."""
    from service.state import _resample

    ts = np.arange(0.0, 1.01, 0.1)
    vs = 2.0 * ts
    grid = np.array([0.55, 1.05, 1.1, 1.2, 1.35])
    v, stale = _resample(ts, vs, grid, timeout=0.3, align="extrapolate")
    np.testing.assert_allclose(v, [1.1, 2.1, 2.2, 2.2, 2.2], atol=1e-12)  # along the line up to 1.1, then held
    np.testing.assert_array_equal(stale, [False, False, False, False, True])
    v, stale = _resample(ts, vs, grid, timeout=0.3, align="latest")
    np.testing.assert_allclose(v, [1.0, 2.0, 2.0, 2.0, 2.0], atol=1e-12)
    np.testing.assert_array_equal(stale, [False, False, False, False, True])
    v, _ = _resample(ts, vs, np.array([0.5]), timeout=0.3, align="latest", strict=True)
    assert v[0] == pytest.approx(0.8)  # the sample at 0.5 itself is left out: the one before
    v, _ = _resample(ts, vs, np.array([0.5]), timeout=0.3, align="latest")
    assert v[0] == pytest.approx(1.0)
    v, _ = _resample(ts, vs, np.array([0.15]), timeout=0.05, align="extrapolate")
    assert v[0] == pytest.approx(0.2)  # samples farther apart than the timeout: held, not extrapolated
    ang = np.array([math.pi - 0.2, math.pi - 0.05])  # heading 171 -> 177 deg: on to 183 deg = -177 deg
    v, _ = _resample(np.array([0.0, 0.1]), ang, np.array([0.2]), timeout=0.3, angle=True, align="extrapolate")
    assert v[0] == pytest.approx(-math.pi + 0.1)


def test_the_sender_clock_drops_a_lone_bad_stamp_and_follows_a_real_change():
    """service.live.SenderClock (docs/service.md §6, "The sender's clock"): a lone far-future or far-past stamp
    costs its own record; a silence of an hour is no jump (the receiver's clock advanced as much); a clock that
    restarted is followed after at most REBOOT_AFTER records, or RESTART_AFTER_S of the receiver's time."""
    from service.live import FORWARD_SLACK_S, REBOOT_AFTER, RESTART_AFTER_S, SenderClock

    c = SenderClock()
    wall = 50.0
    verdicts = []
    for k in range(10):
        verdicts.append(c.check(100.0 + 0.02 * k, wall + 0.02 * k))
    assert verdicts == ["ok"] * 10
    assert c.check(1e12, wall + 0.2) == "time_jump"  # one far-future stamp
    assert c.check(100.2, wall + 0.2) == "ok"  # the next one on the clock
    assert c.check(100.2 + FORWARD_SLACK_S + 1.0, wall + 0.21) == "time_jump"  # ahead of the receiver's clock
    assert c.check(-5.0, wall + 0.22) == "late_packet"  # one far-past stamp
    assert c.check(100.24, wall + 0.24) == "ok"
    assert c.check(100.24 + 3600.0, wall + 0.24 + 3600.0) == "ok"  # an hour of silence, both clocks advanced

    # a restart, at 50 Hz: followed at the 16th record (REBOOT_AFTER), or earlier after RESTART_AFTER_S
    c2 = SenderClock()
    c2.check(500.0, 0.0)
    out = [c2.check(0.02 * k, 0.0 + 0.001 * k) for k in range(1, 40)]  # fast: the count decides
    assert out.index("restart") == REBOOT_AFTER - 1 and out[REBOOT_AFTER:] == ["ok"] * (len(out) - REBOOT_AFTER)
    c3 = SenderClock()
    c3.check(500.0, 0.0)
    out = [c3.check(1.0 * k, 1.0 * k) for k in range(1, 5)]  # 1 Hz: the receiver's time decides
    assert out[:2] == ["late_packet", "restart"] and RESTART_AFTER_S <= 1.0
    # a first stamp far in the future (nothing before it to judge it by): the valid ones after it restart
    c4 = SenderClock()
    assert c4.check(1e12, 0.0) == "ok"
    out = [c4.check(10.0 + 0.02 * k, 0.02 * k) for k in range(20)]
    assert "restart" in out and out.index("restart") < REBOOT_AFTER
    # replayed (no receiver time): the log rule, a jump forward of more than FORWARD_JUMP_S is not believed
    from service.telemetry._common import FORWARD_JUMP_S

    c5 = SenderClock()
    c5.check(0.0)
    assert c5.check(FORWARD_JUMP_S + 1.0) == "time_jump" and c5.check(10.0) == "ok"


def test_live_mavlink_a_far_future_stamp_costs_one_record_and_a_long_silence_nothing(tlog):
    """The live state with the receiver's clock (the daemon's): an ATTITUDE stamped far ahead is dropped
    (``time_jump``) and the flight goes on; the same flight resumed after two hours of silence (both clocks
    advanced) is predicted at once, no reboot."""
    from service.live import LiveState
    from service.telemetry.tlog import _mavlink

    msgs = _messages(tlog)
    mav = _mavlink()
    enc = mav.MAVLink(None, srcSystem=1, srcComponent=1)

    def feed(live, ms, shift_ms=0, wall0=0.0):
        """The messages as received live: each at the receiver's time of its own stamp (a perfect link)."""
        out = []
        wall = wall0
        for m in ms:
            m = mav.MAVLink(None).decode(bytearray(m.pack(enc)))
            for f, k in (("time_boot_ms", 1), ("time_usec", 1000)):
                if hasattr(m, f):
                    setattr(m, f, getattr(m, f) + shift_ms * k)
                    wall = max(wall, wall0 + getattr(m, f) * 1e-3 / k)
            out += live.add_message(m, wall)
        return out

    live = LiveState(align="extrapolate")
    first = feed(live, msgs[:300])
    assert first and live.counters["time_jump"] == 0
    bad = next(m for m in msgs[300:] if m.get_type() == "ATTITUDE")
    bad = mav.MAVLink(None).decode(bytearray(bad.pack(enc)))
    bad.time_boot_ms = 2**31  # about 25 days ahead
    assert live.add_message(bad, 10.0) == []
    assert live.counters["time_jump"] == 1
    rest = feed(live, msgs[300:])
    assert len(rest) > 50 and live.counters["reboot"] == 0
    # two hours of silence, then the flight goes on (its clock and the receiver's both 7200 s later)
    again = feed(live, msgs, shift_ms=7_200_000 + 10_000, wall0=0.0)
    assert len(again) > 200 and live.counters["reboot"] == 0
    assert not again[-1].stale


def test_an_old_recording_a_backward_or_too_fast_clock_is_never_a_restart():
    """service.live.SenderClock, the classes a hostile re-test found: (1) the vehicle's own packets of a few
    seconds before, played back onto the link after a short silence (a ground station's tlog playback), at the
    real rate, were taken for a reboot after 16 records and predicted as current -- a reboot's new clock
    counts from the reboot, after the latest believed record, so it cannot be 100 s after 1.5 s of silence;
    (2) a clock running backwards confirmed itself once an earlier late packet had left its time in the run;
    (3) a clock advancing 10 s per record at 50 Hz restarted every 16 records. None of them is followed; a
    real reboot (a new clock from about zero after the silence) and a bad first stamp still are."""
    from service.live import REBOOT_AFTER, SenderClock

    def feed(c, times, wall0, dt=0.02):
        return [c.check(t, wall0 + dt * k) for k, t in enumerate(times)]

    flight = [100.0 + 0.02 * k for k in range(400)]  # 8 s at 50 Hz, believed
    c = SenderClock()
    assert set(feed(c, flight, 0.0)) == {"ok"}
    old = [102.0 + 0.02 * k for k in range(200)]  # its records of 2-6 s, again, 1.5 s after it went silent
    assert set(feed(c, old, 8.0 + 1.5)) == {"late_packet"}
    # a real reboot after the same silence: its boot clock starts near zero, followed within 16 records
    out = feed(c, [0.8 + 0.02 * k for k in range(40)], 8.0 + 1.5 + 4.0 + 1.0)
    assert "restart" in out and out.index("restart") < REBOOT_AFTER and out[REBOOT_AFTER:] == ["ok"] * 24

    c = SenderClock()
    feed(c, [100.0 + 0.02 * k for k in range(50)], 0.0)
    assert c.check(97.0, 1.0) == "late_packet"  # one late packet: a run of one
    feed(c, [101.0 + 0.02 * k for k in range(50)], 1.02)
    out = feed(c, [101.5 - 0.02 * k for k in range(150)], 2.02)  # then the clock runs backwards
    assert "restart" not in out and c.latest >= 101.98

    c = SenderClock()
    feed(c, [100.0 + 0.02 * k for k in range(50)], 0.0)
    out = feed(c, [110.0 + 10.0 * k for k in range(200)], 1.0)  # 10 s per record, 50 records a second
    assert "restart" not in out

    c = SenderClock()  # a first stamp far in the future, then the real clock: followed
    assert c.check(1e12, 0.0) == "ok"
    out = feed(c, [10.0 + 0.02 * k for k in range(20)], 0.02)
    assert "restart" in out and out.index("restart") < REBOOT_AFTER


def test_a_json_number_beyond_a_float_is_a_bad_state_naming_the_key():
    """A zenoh state whose ``t`` is an integer of 400 digits raised OverflowError (counted internal_error)."""
    from service.live import sample_from_json

    state = {"t": 10**400, "u": 40.0, "w": 1.0, "q": 0.0, "fx": 0.0, "fz": -9.8, "theta": 0.0}
    with pytest.raises(ValueError, match=r"state\.t: an integer of 401 digits"):
        sample_from_json(state)
    with pytest.raises(ValueError, match=r"state\.position"):
        sample_from_json(dict(state, t=1.0, position=[0.0, 10**400, 0.0]))


def test_a_clock_that_runs_back_or_stands_still_never_confirms_a_restart():
    """A sender whose stamps keep going back (0.1 s per record), stand still, or jump about is never followed
    (each record dropped, the input goes stale), while a real restart still is."""
    import random

    from service.live import REBOOT_AFTER, SenderClock

    c = SenderClock()
    c.check(100.0, 0.0)
    back = [c.check(100.0 - 0.1 * k, 0.02 * k) for k in range(1, 400)]  # 8 s at 50 Hz, the clock running back
    assert "restart" not in back
    c = SenderClock()
    c.check(100.0, 0.0)
    assert "restart" not in [c.check(50.0, 0.02 * k) for k in range(1, 400)]  # standing still, far behind
    rng = random.Random(3)
    c = SenderClock()
    c.check(100.0, 0.0)
    assert "restart" not in [c.check(rng.uniform(-1e6, 90.0), 0.02 * k) for k in range(1, 400)]  # jumping about
    c = SenderClock()
    c.check(100.0, 0.0)
    out = [c.check(0.02 * k, 0.02 * k) for k in range(1, 40)]  # a real restart, for comparison
    assert out.index("restart") < REBOOT_AFTER


def test_a_silent_stream_goes_stale_on_the_receivers_clock_whatever_the_vehicle_clock_says(tlog):
    """Live, every other stream silent while only ATTITUDE keeps coming with a vehicle clock that creeps (1 ms per
    20 ms of the receiver's clock): the samples go stale at the latest once the velocity's timeout (1 s; the
    accelerometer's 0.5 s first) plus WALL_SLACK_S has passed on the receiver's clock -- on the vehicle's clock
    alone they would have stayed fresh for 20 s."""
    from service.live import WALL_SLACK_S, LiveState
    from service.state import TIMEOUTS
    from service.telemetry.tlog import _mavlink

    msgs = _messages(tlog)
    mav = _mavlink()
    enc = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    live = LiveState(align="extrapolate")
    wall = 0.0
    out = []
    for m in msgs[:400]:
        t = getattr(m, "time_boot_ms", None)
        if t is None and hasattr(m, "time_usec"):
            t = m.time_usec / 1000
        wall = max(wall, (t or 0.0) * 1e-3)
        out += live.add_message(m, wall)
    assert out and not out[-1].stale
    att = mav.MAVLink(None).decode(bytearray(next(m for m in reversed(msgs[:400]) if m.get_type() == "ATTITUDE")
                                             .pack(enc)))  # fmt: skip
    ms0, wall0 = att.time_boot_ms, wall
    fresh_until = None
    for k in range(1, 200):  # 4 s of the receiver's clock, 0.2 s of the vehicle's
        att.time_boot_ms = ms0 + k
        got = live.add_message(mav.MAVLink(None).decode(bytearray(att.pack(enc))), wall0 + 0.02 * k)
        got = [s for s in got if not s.stale]
        if got:
            fresh_until = 0.02 * k
    limit = TIMEOUTS["velocity_ned"] + WALL_SLACK_S
    assert fresh_until is not None and fresh_until <= limit + 0.02, fresh_until


def test_a_value_is_not_held_beyond_ten_timeouts_in_replay_and_live_alike(tlog, tmp_path):
    """A damaged or silent stretch of a log: a stream's last value is held (stale) at most MAX_HOLD_TIMEOUTS of
    its timeouts, then it is not known (NaN), never carried on as if measured; the live state follows the same
    rule, so it still equals the replay's with the same (causal) align. Here the vehicle's position messages
    are cut out for 3.2 s of the 5 s cyclic climb while the attitude goes on (the velocity's timeout set to
    0.15 s: a 1.5 s hold limit)."""
    import struct

    from service.state import MAX_HOLD_TIMEOUTS, build_state
    from service.telemetry import read_log
    from tablegen.aircraft import load_aircraft

    msgs = _messages(tlog)
    t0 = min(m.time_boot_ms for m in msgs if m.get_type() == "ATTITUDE") * 1e-3
    cut = (t0 + 0.8, t0 + 4.0)
    kept = [m for m in msgs if not (m.get_type() in ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT")
                                    and cut[0] <= m.time_boot_ms * 1e-3 <= cut[1])]  # fmt: skip
    assert len(kept) < len(msgs)
    gapped = tmp_path / "gapped.tlog"
    gapped.write_bytes(b"".join(struct.pack(">Q", 1_000_000 + 1000 * k) + bytes(m.get_msgbuf())
                                for k, m in enumerate(kept)))  # fmt: skip
    tmo = {"velocity_ned": 0.15, "position_ned": 0.15}
    st = build_state(read_log(gapped), aircraft=load_aircraft(), timeouts=tmo)
    hold = MAX_HOLD_TIMEOUTS * 0.15
    inside = (st.t > cut[0] + hold + 0.2) & (st.t < cut[1] - 0.2)
    early = (st.t > cut[0] + 0.4) & (st.t < cut[0] + hold - 0.2)
    assert inside.sum() > 40 and early.sum() > 40
    assert np.isnan(st.u[inside]).all() and np.isnan(st.w[inside]).all()  # not known: nothing held this long
    assert np.isfinite(st.u[early]).all() and st.stale("u")[early].all()  # held, stale, within the hold limit
    assert np.isfinite(st.u[st.t > cut[1] + 0.3]).all()
    for align in ("extrapolate", "latest"):  # live, as the replay with the same align (the first is stale)
        _, samples = _live(kept, align=align, timeouts=tmo)
        causal = build_state(read_log(gapped), aircraft=load_aircraft(), timeouts=tmo, align=align)
        _assert_same_state(samples, causal, skip=1)
        assert np.isnan([s.inputs["u"] for s, i in zip(samples, inside, strict=True) if i]).all()
