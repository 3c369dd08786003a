"""Issue 17 §6, the daemon's edges: links a user will actually give, SIGHUP, and the datagrams the kernel dropped.

Every refused start-up is one line on stderr and exit code 2, before anything is published; SIGHUP (the
terminal closed) stops the daemon as SIGTERM does; the kernel's drop counter of the MAVLink UDP socket is in the
health (docs/service.md §6).
"""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time

import pytest

from tests.conftest import REPO, free_ports
from tests.test_replay import CONFIG, qsam

pytest.importorskip("zenoh")
pytest.importorskip("pymavlink")


def _config(tmp_path, extra=""):
    zport = free_ports(1)[0]
    cfg = tmp_path / "service.toml"
    cfg.write_text(CONFIG + f'\n[zenoh]\nlisten = ["tcp/127.0.0.1:{zport}"]\n' + extra)
    return cfg


def _one_line(p, *words):
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


@pytest.mark.parametrize(("url", "words"), [
    ("udpin:127.0.0.1:99999", ["99999", "0-65535"]),
    ("udpout:127.0.0.1:70000", ["70000", "1-65535"]),
    ("tcp:127.0.0.1:0", ["port 0", "1-65535"]),
    ("udpin:127.0.0.1:abc", ["'127.0.0.1:abc'", "HOST:PORT"]),
    ("udpin:127.0.0.1", ["HOST:PORT"]),
    ("/dev/ttyNOSUCHDEVICE,57600", ["does not exist"]),
    ("/dev/ttyS0,fast", ["baud rate", "'fast'"]),
])  # fmt: skip
def test_a_link_that_cannot_work_is_refused_in_one_line(replay_table, tmp_path, url, words):
    p = qsam("run", "--config", str(_config(tmp_path)), "--table", str(replay_table), "--mavlink", url, timeout=60)
    line = _one_line(p, *words)
    assert url in line


def test_a_regular_file_as_the_serial_device_is_refused(replay_table, tmp_path):
    f = tmp_path / "not-a-tty"
    f.write_text("")
    p = qsam("run", "--config", str(_config(tmp_path)), "--table", str(replay_table), "--mavlink", f"{f},57600",
             timeout=60)  # fmt: skip
    _one_line(p, "not a serial device")


def test_a_busy_prometheus_port_is_refused_in_one_line(replay_table, tmp_path):
    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen(1)
    port = busy.getsockname()[1]
    try:
        cfg = _config(tmp_path, f"\n[health]\nprometheus_port = {port}\n")
        p = qsam("run", "--config", str(cfg), "--table", str(replay_table), "--mavlink", "", timeout=60)
        _one_line(p, "prometheus_port", str(port))
    finally:
        busy.close()


def _start(replay_table, tmp_path, mport):
    err = open(tmp_path / "daemon.log", "w+")
    proc = subprocess.Popen([sys.executable, "-m", "service.cli", "run", "--config", str(_config(tmp_path)),
                             "--table", str(replay_table), "--mavlink", f"udpin:127.0.0.1:{mport}"],
                            cwd=REPO, stdout=subprocess.DEVNULL, stderr=err, text=True)  # fmt: skip
    return proc, err


def _log(err):
    err.flush()
    err.seek(0)
    return [json.loads(ln) for ln in err.read().splitlines() if ln.startswith("{")]


def _wait_event(proc, err, event, timeout=60):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        recs = [r for r in _log(err) if r["event"] == event]
        if recs:
            return recs
        assert proc.poll() is None, _log(err)
        time.sleep(0.05)
    raise AssertionError(f"no {event!r} in the daemon's log: {_log(err)}")


def test_sighup_stops_the_daemon_cleanly(replay_table, tmp_path):
    proc, err = _start(replay_table, tmp_path, free_ports(1)[0])
    try:
        _wait_event(proc, err, "started")
        proc.send_signal(signal.SIGHUP)
        assert proc.wait(10) == 0
        log = _log(err)
        assert any(r["event"] == "signal" and r["signal"] == "SIGHUP" for r in log)
        assert log[-1]["event"] == "stopped" and "zenoh_closed" in [r["event"] for r in log]
    finally:
        if proc.poll() is None:
            proc.kill()
        err.close()


def test_the_kernels_dropped_datagrams_are_counted():
    """service.links.mavlink_link.udp_drops reads the kernel's drop counter of a real UDP socket: a socket with
    a small receive buffer that nobody reads drops most of a burst, and the counter says how many."""
    from service.links.mavlink_link import udp_drops

    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    rx.bind(("127.0.0.1", 0))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        before = udp_drops(rx)
        if before is None:
            pytest.skip("this OS gives no UDP drop counter (/proc/net/udp)")
        assert before == 0
        for _ in range(2000):
            tx.sendto(b"x" * 100, rx.getsockname())
        rx.setblocking(False)
        got = 0
        try:
            while True:
                rx.recv(2048)
                got += 1
        except BlockingIOError:
            pass
        dropped = udp_drops(rx)
        assert dropped > 0 and got + dropped == 2000, (got, dropped)
    finally:
        rx.close()
        tx.close()
    assert udp_drops(rx) is None  # closed
    assert udp_drops(None) is None


def test_the_daemons_health_carries_the_kernel_drop_counter(replay_table, tmp_path):
    """The daemon's stopped-log health has the MAVLink socket's kernel drops (0 here) while it ran: the
    ``status`` health of the running daemon carries it per link."""
    from service.config import ZenohSettings
    from service.links.zenoh_link import session_config

    zenoh = pytest.importorskip("zenoh")
    zport, mport = free_ports(2)
    cfg = tmp_path / "service.toml"
    cfg.write_text(CONFIG + f'\n[zenoh]\nlisten = ["tcp/127.0.0.1:{zport}"]\n')
    err = open(tmp_path / "daemon.log", "w+")
    proc = subprocess.Popen([sys.executable, "-m", "service.cli", "run", "--config", str(cfg), "--table",
                             str(replay_table), "--mavlink", f"udpin:127.0.0.1:{mport}"], cwd=REPO,
                            stdout=subprocess.DEVNULL, stderr=err, text=True)  # fmt: skip
    status = []
    z = zenoh.open(session_config(ZenohSettings(listen=(), connect=(f"tcp/127.0.0.1:{zport}",))))
    sub = z.declare_subscriber("qsam/status", lambda s: status.append(json.loads(s.payload.to_bytes())))
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and not status:
            assert proc.poll() is None, _log(err)
            time.sleep(0.05)
        assert status, _log(err)
        assert status[-1]["health"]["kernel_dropped"] == {"mavlink": 0}
    finally:
        sub.undeclare()
        z.close()
        proc.terminate()
        proc.wait(10)
        err.close()


def test_a_damaged_sphere_point_is_refused_at_start_up(replay_table, tmp_path):
    """With sphere snapshots on, the OASPL levels they read are preloaded (each point's checksum verified) with
    the harmonics: one changed value there is refused at start-up in one line, not a crash at the first sphere."""
    import shutil

    h5py = pytest.importorskip("h5py")
    bad = tmp_path / "damaged.h5"
    shutil.copy(replay_table, bad)
    with h5py.File(bad, "r+") as f:
        ds = f["levels/total/oaspl_db"]
        v = ds[1, 1, 1]
        v[3, 3] += 6.0
        ds[1, 1, 1] = v
    cfg = _config(tmp_path, "sphere_rate_hz = 2.0\n")  # appended to [zenoh]
    p = qsam("run", "--config", str(cfg), "--table", str(bad), "--mavlink", "", timeout=60)
    _one_line(p, "oaspl_db", "checksum")


def _caught(pid: int, sig) -> bool:
    """Whether process ``pid`` has a handler for ``sig`` (Linux /proc: the SigCgt mask)."""
    with open(f"/proc/{pid}/status") as f:
        mask = next(ln for ln in f if ln.startswith("SigCgt:"))
    return bool(int(mask.split()[1], 16) & (1 << (sig - 1)))


def test_a_signal_during_start_up_stops_the_daemon_cleanly(replay_table, tmp_path):
    """SIGINT / SIGTERM / SIGHUP while the daemon is still starting (the configuration, the table; once
    ``qsam run`` has its handlers, which SIGTERM's bit in /proc shows): no traceback, no death by the signal;
    it stops once started, exit 0, and the log names the signal."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        proc, err = _start(replay_table, tmp_path, free_ports(1)[0])
        try:
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline and proc.poll() is None and not _caught(proc.pid, signal.SIGTERM):
                time.sleep(0.001)
            proc.send_signal(sig)
            assert proc.wait(30) == 0, _log(err)
            err.seek(0)
            text = err.read()
            assert "Traceback" not in text, text
            log = _log(err)
            assert any(r["event"] == "signal" and r["signal"] == sig.name for r in log), log
            assert log[-1]["event"] == "stopped"
        finally:
            if proc.poll() is None:
                proc.kill()
            err.close()


def test_a_zenoh_endpoint_it_cannot_listen_on_is_one_line_without_zenohs_build_paths(replay_table, tmp_path):
    cfg = tmp_path / "service.toml"
    cfg.write_text(CONFIG + '\n[zenoh]\nlisten = ["tcp/10.255.255.1:7447"]\n')  # not an address of this machine
    p = qsam("run", "--config", str(cfg), "--table", str(replay_table), "--mavlink", "", timeout=60)
    line = _one_line(p, "zenoh", "tcp/10.255.255.1:7447")
    assert ".cargo" not in line and ".rs:" not in line, line


def test_a_fifo_as_the_csv_sink_is_refused_not_waited_on(replay_table, tmp_path):
    """``[output] csv`` naming a FIFO: one line at start-up (its open would wait for a reader for ever)."""
    import os

    fifo = tmp_path / "rows.csv"
    os.mkfifo(fifo)
    cfg = _config(tmp_path)
    cfg.write_text(cfg.read_text() + f'\n[output]\nsinks = ["csv"]\ncsv = "{fifo}"\n')
    p = qsam("run", "--config", str(cfg), "--table", str(replay_table), "--mavlink", "", timeout=60)
    _one_line(p, "output.csv", "FIFO")
