"""``qsam run``, the live daemon (service/daemon.py), as a subprocess with real links: a pymavlink sender on a
real UDP socket, a pymavlink receiver as the ground station, a second zenoh session (peer mode, loopback
endpoints, no multicast). One daemon serves the whole module; the last test stops it.
"""

from __future__ import annotations

import json
import os
import random
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request

import numpy as np
import pytest

from service.config import ZenohSettings
from service.links.zenoh_link import session_config
from tests.conftest import REPO, free_ports
from tests.test_replay import CONFIG, qsam, read_csv

zenoh = pytest.importorskip("zenoh")
pytest.importorskip("pymavlink")
os.environ["MAVLINK20"] = "1"


class Live:
    """The daemon under test and the test's own ends of its links."""

    def __init__(self, tmp, table, tlog):
        from pymavlink import mavutil

        from service.telemetry._common import Counters
        from service.telemetry.tlog import frame_packets

        self.zport, self.mport, self.gport, self.pport = free_ports(4)
        self.tlog = tlog
        self.config = tmp / "service.toml"
        self.csv = tmp / "live.csv"
        self.config.write_text(CONFIG + f"""
[output]
sinks = ["zenoh", "mavlink", "csv"]
csv = "{self.csv}"
rate_hz = 100.0

[zenoh]
listen = ["tcp/127.0.0.1:{self.zport}"]
sphere_rate_hz = 2.0

[mavlink]
stale_after_s = 0.5

[health]
prometheus_port = {self.pport}

[daemon]
cpu_latency_us = 0
""")
        self.replay_csv = tmp / "replay.csv"
        # the daemon's default align = "extrapolate" is causal; the replay with the same rule gives its state
        p = qsam("replay", str(self.tlog), "--table", str(table), "--out", str(self.replay_csv), "--config",
                 str(self.config), "--align", "extrapolate", "--quiet")  # fmt: skip
        assert p.returncode == 0, p.stderr
        self.packets = [pkt for _, pkt, _ in frame_packets(self.tlog.read_bytes(), Counters())]
        self.gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{self.gport}", dialect="ardupilotmega")
        self.gcs_msgs = []
        self.err = open(tmp / "daemon.log", "w+")
        self.proc = subprocess.Popen([sys.executable, "-m", "service.cli", "run", "--config", str(self.config),
                                      "--table", str(table), "--mavlink", f"udpin:127.0.0.1:{self.mport}",
                                      "--gcs", f"udpout:127.0.0.1:{self.gport}"],
                                     cwd=REPO, stdout=subprocess.PIPE, stderr=self.err, text=True)  # fmt: skip
        c = session_config(ZenohSettings(listen=(), connect=(f"tcp/127.0.0.1:{self.zport}",)))
        self.preds, self.status, self.alive, self.spheres = [], [], [], []
        self.z = zenoh.open(c)
        self.subs = [
            self.z.declare_subscriber("qsam/prediction", lambda s: self.preds.append(json.loads(s.payload.to_bytes()))),
            self.z.declare_subscriber("qsam/status", lambda s: self.status.append(json.loads(s.payload.to_bytes()))),
            self.z.declare_subscriber("qsam/sphere", lambda s: self.spheres.append(json.loads(s.payload.to_bytes()))),
            self.z.liveliness().declare_subscriber("qsam/alive", lambda s: self.alive.append(str(s.kind)),
                                                   history=True),
        ]  # fmt: skip
        self.pub = self.z.declare_publisher("qsam/state")
        self.udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._stop = threading.Event()
        self._rx = threading.Thread(target=self._gcs_rx, daemon=True)
        self._rx.start()
        self.wait(lambda: self.status and self.alive, 30, "the daemon's first status and liveliness token")

    def _gcs_rx(self):
        while not self._stop.is_set():
            m = self.gcs.recv_match(blocking=True, timeout=0.1)
            if m is not None:
                self.gcs_msgs.append(m)

    def wait(self, cond, timeout, what):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return
            assert self.proc.poll() is None, f"the daemon exited: {self.log()}"
            time.sleep(0.02)
        raise AssertionError(f"timeout waiting for {what}; daemon log: {self.log()[-2000:]}")

    def log(self):
        self.err.flush()
        self.err.seek(0)
        return self.err.read()

    def flight(self, start_s: float) -> list[bytes]:
        """The log's packets with the vehicle's clock moved so that its flight starts at ``start_s`` [s]: the
        vehicle rebooted (a small ``start_s``) or flew on. The log itself sent again is an old recording of the
        vehicle, which the daemon never takes for a reboot (service.live.SenderClock)."""
        from pymavlink.dialects.v20 import ardupilotmega as mav

        parser = mav.MAVLink(None)
        msgs = [parser.decode(bytearray(p)) for p in self.packets]
        t0 = min(m.time_boot_ms for m in msgs if hasattr(m, "time_boot_ms")) * 1e-3
        out = []
        for m in msgs:
            shift = start_s - t0
            if hasattr(m, "time_boot_ms"):
                m.time_boot_ms = round(m.time_boot_ms + 1e3 * shift)
            elif getattr(m, "time_usec", 0) and m.time_usec < 10**14:  # a time since boot, not a Unix time
                m.time_usec = round(m.time_usec + 1e6 * shift)
            sender = mav.MAVLink(None, srcSystem=m.get_srcSystem(), srcComponent=m.get_srcComponent())
            sender.seq = m.get_seq()
            out.append(bytes(m.pack(sender)))
        return out

    def send(self, packets, rate_hz=None):
        for i, pkt in enumerate(packets):
            self.udp.sendto(pkt, ("127.0.0.1", self.mport))
            if rate_hz:
                time.sleep(1.0 / rate_hz)
            elif i % 8 == 7:
                time.sleep(0.001)

    def metrics(self):
        with urllib.request.urlopen(f"http://127.0.0.1:{self.pport}/metrics", timeout=5) as r:
            return r.read().decode()

    def rss_kb(self):
        for line in open(f"/proc/{self.proc.pid}/status"):
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
        return 0

    def close(self):
        self._stop.set()
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(5)
        for s in self.subs:
            s.undeclare()
        self.z.close()
        self.udp.close()
        self.err.close()


@pytest.fixture(scope="module")
def live(replay_table, cyclic_climb_tlog, tmp_path_factory):
    d = Live(tmp_path_factory.mktemp("daemon"), replay_table, cyclic_climb_tlog)
    yield d
    d.close()


def test_live_mavlink_gives_the_replay_predictions_and_the_ground_station_messages(live):
    """Issue acceptance: a pymavlink sender replays the simulated cyclic pull-up (5 s) on a real UDP socket, at
    about twice the flight's speed; the predictions on zenoh equal ``qsam replay`` of the same log (to the CSV's
    rounding), and the ground station gets the companion computer's HEARTBEAT, the NAMED_VALUE_FLOATs and the
    STATUSTEXT of the BVI advisory."""
    live.send(live.packets, rate_hz=300)  # the log's 840 packets in 5 s of flight, sent in about 3 s
    rep = read_csv(live.replay_csv)
    fresh = [i for i, s in enumerate(rep["stale"]) if not s]  # the first ATTITUDE comes before any velocity
    assert len(rep["t_s"]) - 2 <= len(fresh) < len(rep["t_s"])
    live.wait(lambda: len(live.preds) >= len(fresh), 30, "every prediction")
    pred = {round(p["t"], 3): p for p in live.preds}
    assert len(pred) == len(fresh)
    for i in fresh:
        t = rep["t_s"][i]
        p = pred[round(t, 3)]
        assert abs(p["alpha_tpp_deg"] - rep["alpha_tpp_deg"][i]) < 2e-3 and abs(p["mu"] - rep["mu"][i]) < 2e-5
        for name, col in (("30 deg below ahead", "30_deg_below_ahead"), ("horizon ahead", "horizon_ahead")):
            for m in ("oaspl_db", "bvispl_db", "lf_db", "oaspl_dba"):
                assert abs(p["observers"][name][m] - rep[f"{col}_{m}"][i]) < 0.011, (t, name, m)
        assert p["advisory"] == rep["advisory"][i]
    # the csv sink (rate_hz 100 > the 50 Hz state) records every sample, the stale first one too, as the replay
    live.wait(lambda: live.csv.exists() and len(read_csv(live.csv)["t_s"]) == len(rep["t_s"]), 5, "the CSV rows")
    rec = read_csv(live.csv)
    assert list(rec) == list(rep)  # the same columns
    np.testing.assert_array_equal(rec["stale"], rep["stale"])
    assert rec["advisory"] == rep["advisory"]
    for col in rep:
        if col.endswith(("_db", "_dba")):
            np.testing.assert_allclose(rec[col], rep[col], atol=0.011, err_msg=col)
        elif col.endswith(("_azimuth_deg", "_elevation_deg", "_distance_m", "_t_heard_s")):  # none when stale
            np.testing.assert_allclose(rec[col][fresh], rep[col][fresh], rtol=1e-4, atol=2e-3, err_msg=col)
        elif col not in ("advisory", "outside_reason"):
            np.testing.assert_allclose(rec[col], rep[col], rtol=1e-4, atol=2e-3, err_msg=col)
    live.wait(lambda: any(m.get_type() == "STATUSTEXT" for m in live.gcs_msgs), 5, "the STATUSTEXT")
    hb = [m for m in live.gcs_msgs if m.get_type() == "HEARTBEAT"]
    assert hb and all((m.type, m.autopilot, m.get_srcSystem(), m.get_srcComponent()) == (18, 8, 1, 191) for m in hb)
    names = {m.name for m in live.gcs_msgs if m.get_type() == "NAMED_VALUE_FLOAT"}
    assert {"QS_MU", "QS_ATPP", "QS_CT", "QS_BVI", "QS_ADV", "QS_STALE"} <= names
    assert all(len(n) <= 10 for n in names)
    texts = [m.text for m in live.gcs_msgs if m.get_type() == "STATUSTEXT"]
    assert len(texts) >= 1 and texts[0].startswith("BVI toward 30 deg below ahead high")
    # the pre-warm ([daemon] prewarm, on by default) rehearsed before most of those ATTITUDEs (about 12 ms apart)
    # and changed none of the predictions above
    live.wait(lambda: live.status[-1]["health"]["rehearsals"].get("mavlink", 0) > len(fresh) // 2, 5,
              "the pre-warm's rehearsals")  # fmt: skip
    assert live.spheres and len(live.spheres[-1]["levels_db"]) == 24  # 15 deg sphere: 24 azimuths


def test_inputs_gone_publish_stale_and_never_a_prediction(live):
    """The sender stopped (previous test): status ``stale`` within stale_after_s, counted once, and no
    prediction while stale."""
    live.wait(lambda: live.status and live.status[-1]["status"] == "stale", 5, "status stale")
    n = len(live.preds)
    time.sleep(0.3)
    assert len(live.preds) == n
    # once per stale period: every status change is published, so the periods can be counted there (the
    # first ATTITUDE of the log, before any velocity, was one; the sender stopping is the last)
    seen = [x["status"] for x in live.status]
    periods = sum(1 for a, b in zip(["waiting", *seen], seen, strict=False) if b == "stale" and a != "stale")
    assert 1 <= periods <= 2
    assert f"qsam_stale_periods_total {periods:.1f}" in live.metrics()


def test_zenoh_state_in_predictions_out_and_recovery(live):
    """A second zenoh session publishes the JSON state (docs/service.md §6) of the trimmed 75 kt flight at 50 Hz;
    the daemon recovers from ``stale`` and predicts it; the trim levels equal the replay's at the same state.
    From the fourth state on, the pre-warm rehearses before each next one and publishes nothing itself."""
    from service.state import build_state
    from service.telemetry import read_log
    from tablegen.aircraft import load_aircraft

    st = build_state(read_log(live.tlog), aircraft=load_aircraft())
    rep = read_csv(live.replay_csv)
    n0 = len(live.preds)
    h0 = live.status[-1]["health"]["rehearsals"].get("zenoh", 0)
    for n in range(15):  # the trimmed lead's five states, three times over
        i = n % 5
        state = {"t": 1000.0 + n * 0.02, "u": st.u[i], "w": st.w[i], "q": st.q[i], "fx": st.fx[i], "fz": st.fz[i],
                 "theta": st.theta[i], "rho": st.density[i], "omega": st.omega[i], "theta0": st.theta0[i],
                 "B1": st.B1[i]}  # fmt: skip
        live.pub.put(json.dumps({k: float(v) for k, v in state.items()}).encode())
        time.sleep(0.02)
    live.wait(lambda: len(live.preds) >= n0 + 15, 10, "the zenoh predictions")
    got = live.preds[-1]
    assert got["t"] == pytest.approx(1000.28)
    assert got["observers"]["horizon ahead"]["bvispl_db"] == pytest.approx(rep["horizon_ahead_bvispl_db"][4], abs=0.011)
    live.wait(lambda: live.status[-1]["status"] == "ok", 5, "status ok")
    live.wait(lambda: live.status[-1]["health"]["rehearsals"].get("zenoh", 0) >= h0 + 5, 5, "zenoh rehearsals")
    assert len(live.preds) == n0 + 15  # one prediction per state: a rehearsal publishes nothing
    live.pub.put(b"{not json")
    live.pub.put(json.dumps({"t": 1001.0, "u": "fast"}).encode())
    live.wait(lambda: 'qsam_messages_rejected_total{reason="bad_state_json"} 2.0' in live.metrics(), 5,
              "two rejected states")  # fmt: skip


def _mutate(rng, pkt):
    b = bytearray(pkt)
    kind = rng.randrange(5)
    if kind == 0:
        return bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300)))  # random bytes
    if kind == 1:
        return bytes(b[: rng.randrange(1, len(b))])  # truncated
    if kind == 2:
        b[-1] ^= 1 + rng.randrange(255)  # wrong CRC
        return bytes(b)
    if kind == 3:
        for _ in range(rng.randrange(1, 4)):
            b[rng.randrange(len(b))] = rng.randrange(256)  # flipped bytes (length, ids, payload)
        return bytes(b)
    return bytes(b) * rng.randrange(2, 4)  # several packets in one datagram


def test_bad_input_is_counted_skipped_and_memory_stays_flat(live):
    """Issue acceptance: malformed, truncated and wrong-CRC packets, NaN/inf fields, time going backwards, a
    burst at 10x the nominal rate, and a fuzz of 10,000 random and mutated packets: counted and skipped, the
    daemon keeps running, its memory stays flat (RSS growth over the second half of the fuzz < 3 MB)."""
    from pymavlink.dialects.v20 import ardupilotmega as mav

    m = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    nan_inf = [m.attitude_encode(90_000 + k, float("nan"), float("inf"), 0.0, 0.0, float("-inf"), 0.0).pack(m)
               for k in range(20)]  # fmt: skip
    live.send(nan_inf)
    live.send(live.packets[:300])  # time going backwards (the log again: late packets, never a reboot)
    live.send(live.flight(0.5) * 2)  # a burst: a rebooted flight twice as fast as the socket takes it (> 10x)
    rng = random.Random(7)
    fuzz = [_mutate(rng, rng.choice(live.packets)) for _ in range(10_000)]
    live.send(fuzz[:5000])
    time.sleep(0.5)
    rss0 = live.rss_kb()
    live.send(fuzz[5000:])
    time.sleep(0.5)
    rss1 = live.rss_kb()
    assert live.proc.poll() is None, live.log()
    assert rss1 - rss0 < 3000, (rss0, rss1)
    text = live.metrics()
    assert 'reason="bad_packet"' in text and 'reason="late_packet"' in text
    assert 'reason="nonfinite_value"' in text
    # after all that, a fresh flight (the vehicle rebooted: its clock started afresh) is still predicted
    n0 = len(live.preds)
    time.sleep(1.0)
    live.send(live.flight(0.5), rate_hz=1000)
    live.wait(lambda: len(live.preds) > n0 + 50, 20, "predictions after the fuzz")


def test_the_cpu_latency_request_is_held_or_its_refusal_logged(live):
    """``[daemon] cpu_latency_us = 0`` (service/realtime.py): held while the daemon runs where the device can be
    opened, otherwise one warning with the reason, and the daemon runs either way."""
    log = [json.loads(line) for line in live.log().splitlines() if line.startswith("{")]
    started = next(r for r in log if r["event"] == "started")
    refused = [r for r in log if r["event"] == "cpu_latency_not_requested"]
    from service.realtime import DEVICE

    if os.access(DEVICE, os.R_OK | os.W_OK):
        assert started["cpu_latency_us"] == 0 and not refused
        with open(DEVICE, "rb") as f:
            assert int.from_bytes(f.read(4), sys.byteorder, signed=True) == 0
    else:
        assert started["cpu_latency_us"] is None and len(refused) == 1 and DEVICE in refused[0]["reason"]
    assert live.proc.poll() is None


def test_sigterm_stops_within_2_s_and_the_token_disappears(live):
    assert "Put" in live.alive[0] or "PUT" in live.alive[0].upper()
    t0 = time.monotonic()
    live.proc.send_signal(signal.SIGTERM)
    code = live.proc.wait(5)
    dt = time.monotonic() - t0
    assert code == 0, live.log()
    assert dt < 2.0, dt
    end = time.monotonic() + 3
    while time.monotonic() < end and not any("DELETE" in a.upper() for a in live.alive):
        time.sleep(0.02)
    assert any("DELETE" in a.upper() for a in live.alive), live.alive
    log = [json.loads(line) for line in live.log().splitlines() if line.startswith("{")]
    events = [r["event"] for r in log]
    assert events[0] == "started" and "zenoh_closed" in events and events[-1] == "stopped"
    assert log[-1]["health"]["predictions"] > 250


def test_start_up_refuses_a_table_for_another_aircraft_and_prints_the_version(replay_table, tmp_path):
    other = tmp_path / "other.toml"
    other.write_text(CONFIG.replace('aircraft = "Bell 206B-3"', 'aircraft = "Robinson R44"') +
                     f'\n[zenoh]\nlisten = ["tcp/127.0.0.1:{free_ports(1)[0]}"]\n')  # fmt: skip
    p = qsam("run", "--config", str(other), "--table", str(replay_table), "--mavlink", "", timeout=60)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "Robinson R44" in lines[0], p.stderr
    p = qsam("run", "--config", str(other), "--table", str(tmp_path / "missing.h5"), "--mavlink", "", timeout=60)
    assert p.returncode == 2 and "missing.h5" in p.stderr and "Traceback" not in p.stderr
    p = qsam("run", "--version")
    assert p.returncode == 0 and p.stdout.startswith("qsam ")


def test_dockerfile_runs_the_daemon_as_a_non_root_user(tmp_path):
    """The file, checked without a container engine (tests/test_container.py builds and runs the image where
    podman is): the base defaults to python:3.11-slim, the image's stage (the last) runs as a non-root user, and
    the entrypoint's command line is run as it is written (with a table path that does not exist here: refused
    in one line, exit 2)."""
    text = (REPO / "Dockerfile").read_text()
    lines = [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    assert lines[0] == "ARG BASE=python:3.11-slim"
    froms = [i for i, ln in enumerate(lines) if ln.startswith("FROM ")]
    stages = {lines[i].split()[3] for i in froms if lines[i].split()[2:3] == ["AS"]}
    assert froms and all(lines[i].split()[1] in ("${BASE}", *stages) for i in froms)  # no other image
    assert lines[froms[-1]] == "FROM ${BASE}"
    lines = lines[froms[-1]:]  # the image's stage
    user = [ln.split()[1] for ln in lines if ln.startswith("USER ")]
    assert user and user[-1] not in ("root", "0")
    assert any(ln.startswith("VOLUME") and "/tables" in ln for ln in lines)
    entry = json.loads(next(ln for ln in lines if ln.startswith("ENTRYPOINT")).split(None, 1)[1])
    assert entry[:2] == ["qsam", "run"]
    args = [a.replace("/app/configs/", str(REPO / "configs") + "/") for a in entry[2:]]
    p = qsam("run", *args, timeout=60)
    assert p.returncode == 2 and "/tables/bell206b3.h5" in p.stderr and "Traceback" not in p.stderr, p.stderr
