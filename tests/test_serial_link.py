"""A serial MAVLink link (``qsam run --mavlink /dev/ttyUSB0,57600``, docs/service.md) on a real pseudo-terminal.

The test opens a pty pair (``os.openpty``): the daemon (``qsam run`` as a subprocess) opens the slave end by its
path as its serial device with a baud rate, through pymavlink and pyserial (extra ``[service]``); the test is
the vehicle's end of the wire, the master: it writes the real MAVLink packets of the simulated cyclic pull-up
(``cyclic_climb_tlog``) into it and reads what the daemon sends back on the same link (its ground-station
messages go back on the input link when no ``--gcs`` is given). Checked: the daemon predicts from the serial
input what ``qsam replay`` predicts from the same log (its CSV sink against the replay's CSV), and it answers
on the serial link with its HEARTBEAT and the NAMED_VALUE_FLOATs of those predictions.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from tests.conftest import REPO
from tests.test_replay import CONFIG, qsam, read_csv

pytest.importorskip("pymavlink")
os.environ["MAVLINK20"] = "1"


class Wire:
    """The master end of the pty: a reader thread that keeps it drained and parses what the daemon sends."""

    def __init__(self, fd):
        from pymavlink import mavutil

        self.fd = fd
        self.parser = mavutil.mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.msgs = []
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._rx, daemon=True)
        self.thread.start()

    def _rx(self):
        while not self._stop.is_set():
            if not select.select([self.fd], [], [], 0.1)[0]:
                continue
            try:
                data = os.read(self.fd, 4096)
            except OSError:  # the slave end closed (the daemon stopped)
                time.sleep(0.05)
                continue
            for m in self.parser.parse_buffer(bytearray(data)) or []:
                if m.get_type() != "BAD_DATA":
                    self.msgs.append(m)

    def send(self, packets, rate_hz):
        for pkt in packets:
            view = memoryview(pkt)
            while view:
                n = os.write(self.fd, view)
                view = view[n:]
            time.sleep(1.0 / rate_hz)

    def of(self, kind):
        return [m for m in list(self.msgs) if m.get_type() == kind]

    def stop(self):
        self._stop.set()
        self.thread.join(2.0)


def _wait(cond, timeout, what, proc, log):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return
        assert proc.poll() is None, f"the daemon exited ({proc.returncode}): {log.read_text()[-2000:]}"
        time.sleep(0.05)
    raise AssertionError(f"timeout waiting for {what}; daemon log: {log.read_text()[-2000:]}")


def _rows(csv):
    """The data rows the daemon's CSV sink has flushed so far."""
    try:
        return max(0, len(csv.read_text().splitlines()) - 1)
    except FileNotFoundError:
        return 0


def _events(log):
    out = []
    for line in log.read_text().splitlines():
        try:
            out.append(json.loads(line)["event"])
        except (ValueError, KeyError, TypeError):
            pass
    return out


def test_serial_link_on_a_pty_predicts_and_answers(replay_table, cyclic_climb_tlog, tmp_path):
    """``qsam run --mavlink <pty>,57600``: the packets written on the wire give the replay's predictions, and the
    daemon's HEARTBEAT and NAMED_VALUE_FLOATs come back on the same wire."""
    from service.telemetry._common import Counters
    from service.telemetry.tlog import frame_packets

    csv = tmp_path / "live.csv"
    config = tmp_path / "service.toml"
    config.write_text(CONFIG + f"""
[output]
sinks = ["mavlink", "csv"]
csv = "{csv}"
rate_hz = 100.0

[zenoh]
enabled = false

[daemon]
cpu_latency_us = 0
""")
    replay_csv = tmp_path / "replay.csv"
    p = qsam("replay", str(cyclic_climb_tlog), "--table", str(replay_table), "--out", str(replay_csv), "--config",
             str(config), "--align", "extrapolate", "--quiet")  # fmt: skip
    assert p.returncode == 0, p.stderr
    rep = read_csv(replay_csv)
    fresh = [i for i, s in enumerate(rep["stale"]) if not s]
    assert fresh
    packets = [pkt for _, pkt, _ in frame_packets(cyclic_climb_tlog.read_bytes(), Counters())]

    master, slave = os.openpty()
    device = os.ttyname(slave)
    log = tmp_path / "daemon.log"
    wire = None
    with open(log, "w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "service.cli", "run", "--config", str(config), "--table",
                                 str(replay_table), "--mavlink", f"{device},57600"],
                                cwd=REPO, stdout=subprocess.DEVNULL, stderr=err)  # fmt: skip
    try:
        wire = Wire(master)
        _wait(lambda: "started" in _events(log), 60, "the daemon's start on the serial link", proc, log)
        wire.send(packets, rate_hz=300)  # the log's 5 s of flight in about 3 s
        # every sample of the log predicted (the csv sink at 100 Hz > the 50 Hz state records each, as the replay)
        _wait(lambda: _rows(csv) == len(rep["t_s"]), 30, "the CSV rows of every sample", proc, log)
        rec = read_csv(csv)
        np.testing.assert_array_equal(rec["stale"], rep["stale"])
        for col in ("mu", "alpha_tpp_deg", "ct", "30_deg_below_ahead_bvispl_db", "horizon_ahead_oaspl_db"):
            np.testing.assert_allclose(rec[col][fresh], rep[col][fresh], rtol=1e-4, atol=2e-3, err_msg=col)
        assert rec["advisory"] == rep["advisory"]
        # the ground-station messages back on the serial link: the companion computer's heartbeat, and named
        # values of the predictions (mu within the replay's)
        _wait(lambda: wire.of("HEARTBEAT") and any(m.name == "QS_MU" for m in wire.of("NAMED_VALUE_FLOAT")), 10,
              "the HEARTBEAT and QS_MU on the serial link", proc, log)  # fmt: skip
        hb = wire.of("HEARTBEAT")
        assert all((m.type, m.autopilot, m.get_srcComponent()) == (18, 8, 191) for m in hb)
        mus = [m.value for m in wire.of("NAMED_VALUE_FLOAT") if m.name == "QS_MU"]
        lo, hi = np.nanmin(rep["mu"][fresh]), np.nanmax(rep["mu"][fresh])
        assert all(lo - 1e-5 <= v <= hi + 1e-5 for v in mus), (mus, lo, hi)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(20) == 0, log.read_text()[-2000:]
        assert "stopped" in _events(log)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
        if wire is not None:
            wire.stop()
        os.close(master)
        os.close(slave)
