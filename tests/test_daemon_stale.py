"""Issue 17 §1, safety: the daemon never says "ok" about a vehicle it no longer hears (docs/service.md §6, "When
the daemon says ok").

The real daemon (``qsam run`` in a subprocess, tests/test_daemon.py ``Live``) with real links: a pymavlink sender
on UDP, a pymavlink ground station, a second zenoh session. While the vehicle is silent, other traffic on the
link -- a ground station's heartbeats, another system's full state, garbage -- must not keep ``ok``: status
``stale`` within ``[mavlink] stale_after_s`` (0.5 s here), ``QS_STALE = 1`` and no other QS_* value to the
ground station. The zenoh state's clock is bounded forward and followed when it restarts.
"""

from __future__ import annotations

import json
import os
import socket
import threading
import time

import pytest

from tests.test_daemon import Live

pytest.importorskip("zenoh")
pytest.importorskip("pymavlink")
os.environ["MAVLINK20"] = "1"


@pytest.fixture(scope="module")
def live(replay_table, cyclic_climb_tlog, tmp_path_factory):
    d = Live(tmp_path_factory.mktemp("daemon-stale"), replay_table, cyclic_climb_tlog)
    yield d
    d.close()


def _other_traffic(live, stop: threading.Event):
    """What a shared link carries while the vehicle is silent: a ground station's 1 Hz HEARTBEAT (here 10 Hz),
    another system's whole state (the same flight as system 7, its own vehicle HEARTBEATs included) and garbage
    datagrams, all on the daemon's MAVLink port."""
    from pymavlink.dialects.v20 import ardupilotmega as mav

    gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    hb = gcs.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(gcs)
    other = mav.MAVLink(None, srcSystem=7, srcComponent=1)
    parser = mav.MAVLink(None)
    foreign = [parser.decode(bytearray(p)).pack(other) for p in live.packets]
    udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    k = 0
    while not stop.is_set():
        udp.sendto(hb, ("127.0.0.1", live.mport))
        for _ in range(5):
            udp.sendto(foreign[k % len(foreign)], ("127.0.0.1", live.mport))
            udp.sendto(os.urandom(1 + k % 200), ("127.0.0.1", live.mport))
            k += 1
            time.sleep(0.02)
    udp.close()


def _named(msgs, since):
    return [(m.name, m.value) for m in msgs[since:] if m.get_type() == "NAMED_VALUE_FLOAT"]


def test_a_silent_vehicle_goes_stale_whatever_else_the_link_carries(live):
    """The vehicle flies, then goes silent while the ground station's heartbeats, another system's full state and
    garbage keep coming: ``stale`` (its reason names the vehicle's state), QS_STALE = 1 and no other QS_* value
    from then on; the other traffic is counted (``other_sender``, ``bad_packet``); the vehicle's return is ``ok``
    again."""
    live.send(live.packets, rate_hz=300)
    live.wait(lambda: live.status and live.status[-1]["status"] == "ok", 20, "status ok while the vehicle flies")
    n_status = len(live.status)
    stop = threading.Event()
    noise = threading.Thread(target=_other_traffic, args=(live, stop), daemon=True)
    noise.start()
    try:
        live.wait(lambda: any(s["status"] == "stale" for s in live.status[n_status:]), 10,
                  "status stale with the vehicle silent and other traffic on the link")  # fmt: skip
        n_gcs, n_pred = len(live.gcs_msgs), len(live.preds)
        time.sleep(1.5)  # NAMED_VALUE_FLOATs go at [mavlink] named_value_rate_hz (several per second)
        sent = _named(live.gcs_msgs, n_gcs)
        assert ("QS_STALE", 1.0) in sent, sent
        assert {name for name, _ in sent} == {"QS_STALE"}, sent  # no level re-sent as if current
        assert all(v == 1.0 for _, v in sent)
        assert len(live.preds) == n_pred  # no prediction from anyone else's state
        seen = [s["status"] for s in live.status[n_status:]]
        assert seen[seen.index("stale"):] == ["stale"] * (len(seen) - seen.index("stale")), seen  # and it stays
        assert live.status[-1]["state_age_s"]["mavlink"] > 0.5
    finally:
        stop.set()
        noise.join(5)
    log = [json.loads(ln) for ln in live.log().splitlines() if ln.startswith("{")]
    went = [r for r in log if r["event"] == "status" and r["status"] == "stale"]
    assert went and "no fresh state of the vehicle" in went[-1]["reason"]
    rejected = live.status[-1]["health"]["rejected"]
    assert rejected.get("other_sender", 0) >= 10 and rejected.get("bad_packet", 0) > 0, rejected
    # the vehicle again (its clock started afresh: a reboot): ok, predictions, levels to the ground station
    n_pred = len(live.preds)
    live.send(live.flight(0.5), rate_hz=300)  # the vehicle rebooted
    live.wait(lambda: len(live.preds) > n_pred + 50, 20, "predictions when the vehicle is back")
    live.wait(lambda: live.status[-1]["status"] == "ok", 5, "status ok when the vehicle is back")


def test_an_old_recording_of_the_vehicle_played_back_stays_stale(live):
    """The vehicle flies and goes silent; then its own packets of a few seconds before are played back onto the
    link at the flight's rate (a ground station's tlog playback): they were taken for a reboot after 16 late
    packets, and the daemon said ``ok`` and sent its QS_* values as current. A reboot's clock counts from the
    reboot, after the latest record believed, so these are late packets: the status stays ``stale``, the ground
    station gets QS_STALE = 1 and nothing else, no prediction is made, and ``late_packet`` counts them."""
    flight = live.flight(1000.0)  # a new flight on the vehicle's clock (t 1000-1005 s)
    n_status = len(live.status)
    live.send(flight, rate_hz=170)  # the flight's own rate: 840 packets in 5 s
    live.wait(lambda: any(s["status"] == "ok" for s in live.status[n_status:]), 20, "status ok in flight")
    live.wait(lambda: live.status[-1]["status"] == "stale", 10, "status stale after the flight")
    late0 = live.status[-1]["health"]["rejected"].get("late_packet", 0)
    n_gcs, n_pred, n_status = len(live.gcs_msgs), len(live.preds), len(live.status)
    live.send(flight[: len(flight) * 3 // 4], rate_hz=170)  # t 1000-1003.7, played back at the same pace
    time.sleep(0.5)
    assert len(live.preds) == n_pred, "a prediction from the played-back recording"
    assert {s["status"] for s in live.status[n_status:]} <= {"stale"}, [s["status"] for s in live.status[n_status:]]
    sent = _named(live.gcs_msgs, n_gcs)
    assert sent and {name for name, _ in sent} == {"QS_STALE"} and all(v == 1.0 for _, v in sent), sent
    assert live.status[-1]["health"]["rejected"].get("late_packet", 0) - late0 > 300


def _state(t, i=2):
    """A zenoh JSON state of the trimmed 75 kt lead of the simulated cyclic climb (values of its tlog)."""
    return json.dumps({"t": t, "u": 38.5, "w": -2.0, "q": 0.0, "fx": 0.0, "fz": -9.81, "theta": -0.05 + 0.001 * i})


def _send_states(live, times, rate_hz=50.0):
    for i, t in enumerate(times):
        live.pub.put(_state(t, i).encode())
        time.sleep(1.0 / rate_hz)


def _predicted_times(live, since):
    return [round(p["t"], 4) for p in live.preds[since:]]


def test_a_far_future_zenoh_state_is_dropped_and_a_restarted_clock_followed(live):
    """One state with ``t = 1e12`` must not kill the zenoh input (every later state was ``time_backwards``):

    1. as the very first zenoh state (no clock to judge it by) it is taken, and the valid states after it are
       predicted again within 16 states (0.32 s of the sender's clock at 50 Hz), counted ``clock_restart``;
    2. in the middle of valid states it is dropped (``time_jump``) and no valid state is lost;
    3. the sender's clock restarting from 0 is followed within 16 states;
    and a zenoh sender gone silent is ``stale`` too, even while garbage keeps arriving on the state key."""
    n0 = len(live.preds)
    _send_states(live, [1e12])
    live.wait(lambda: len(live.preds) > n0, 10, "the first zenoh state")
    n1 = len(live.preds)
    good = [200.0 + 0.02 * k for k in range(60)]
    _send_states(live, good)
    live.wait(lambda: round(good[-1], 4) in _predicted_times(live, n1), 10, "the valid states predicted again")
    got = _predicted_times(live, n1)
    first = [round(t, 4) for t in good].index(got[0])
    assert first <= 16, (first, got[:5])
    assert got == [round(t, 4) for t in good[first:]]  # from then on every one, in order
    rejected = live.status[-1]["health"]["rejected"]
    assert rejected.get("clock_restart", 0) >= 1, rejected

    n2 = len(live.preds)
    more = [good[-1] + 0.02 * (k + 1) for k in range(30)]
    _send_states(live, [*more[:10], 1e12, *more[10:]])
    live.wait(lambda: round(more[-1], 4) in _predicted_times(live, n2), 10, "the states around the far-future one")
    assert _predicted_times(live, n2) == [round(t, 4) for t in more]  # the bad one dropped, none lost
    live.wait(lambda: live.status[-1]["health"]["rejected"].get("time_jump", 0) >= 1, 5, "time_jump counted")

    n3 = len(live.preds)
    again = [0.02 * k for k in range(40)]  # the sender restarted: its clock from 0
    _send_states(live, again)
    live.wait(lambda: round(again[-1], 4) in _predicted_times(live, n3), 10, "the restarted clock followed")
    first = [round(t, 4) for t in again].index(_predicted_times(live, n3)[0])
    assert first <= 16, first

    # silent, but garbage on the state key: stale
    n_status = len(live.status)
    for _ in range(40):
        live.pub.put(b"{not a state")
        time.sleep(0.05)
    assert any(s["status"] == "stale" for s in live.status[n_status:]), [s["status"] for s in live.status[n_status:]]


def test_states_the_model_cannot_take_never_stop_the_daemon(live):
    """Zenoh states the rotor model cannot represent (an air velocity of 1e30 m/s, 1e308, a density of 1e-300)
    give predictions flagged ``outside_model`` and nothing the ground station's float32 fields cannot carry, no
    sphere of a state that is not finite, and the daemon goes on predicting the valid states after them."""
    n0 = len(live.preds)
    t0 = 5000.0
    bad = [{"u": 1e30}, {"u": 1e308}, {"fz": -1e308}, {"rho": 1e-300}]
    for k, b in enumerate(bad * 5):
        state = json.loads(_state(t0 + 0.02 * k))
        state.update(b)
        live.pub.put(json.dumps(state).encode())
        time.sleep(0.05)
    n_gcs = len(live.gcs_msgs)
    time.sleep(1.0)  # the periodic work (NAMED_VALUE_FLOAT, the sphere at 2 Hz) runs with those predictions latest
    assert live.proc.poll() is None, live.log()[-3000:]
    got = live.preds[n0:]
    assert got and all(p["outside_model"] for p in got)
    for m in live.gcs_msgs[n_gcs:]:
        if m.get_type() == "NAMED_VALUE_FLOAT":
            assert abs(m.value) < 3.5e38
    good = [t0 + 1.0 + 0.02 * k for k in range(20)]
    n1 = len(live.preds)
    _send_states(live, good)
    live.wait(lambda: round(good[-1], 4) in _predicted_times(live, n1), 10, "valid states after the bad ones")
    log = [json.loads(ln) for ln in live.log().splitlines() if ln.startswith("{")]
    assert not [r for r in log if r["event"] == "periodic_failed"], [r for r in log if r["event"] == "periodic_failed"]


def test_a_zenoh_clock_running_backwards_is_never_ok(live):
    """States at 50 Hz, each stamped 0.1 s before the last: none is predicted as fresh after the first, and the
    status goes stale and stays so (it stayed ok with a restart every 16 states)."""
    t = 9000.0
    _send_states(live, [t])
    n0, n_status = len(live.preds), len(live.status)
    _send_states(live, [t - 0.1 * k for k in range(1, 150)])  # 3 s
    assert len(live.preds) == n0
    seen = [s["status"] for s in live.status[n_status:]]
    assert "stale" in seen and "ok" not in seen[seen.index("stale"):], seen
