"""The kernel's CPU latency request of ``[daemon] cpu_latency_us`` (service/realtime.py), on the real device
where this machine lets the test open it."""

from __future__ import annotations

import os
import struct
from pathlib import Path

import pytest

from service.realtime import DEVICE, request_cpu_latency


def _current() -> int:
    """The kernel's current CPU latency target [us] (reading the device gives it)."""
    with open(DEVICE, "rb") as f:
        return struct.unpack("=i", f.read(4))[0]


@pytest.mark.skipif(not os.access(DEVICE, os.R_OK | os.W_OK),
                    reason=f"{DEVICE} cannot be opened here (needs root or a udev rule)")
def test_the_request_holds_while_open_and_ends_with_close():
    before = _current()
    req, why = request_cpu_latency(3)
    assert req is not None and why == ""
    try:
        assert _current() <= 3  # the kernel's target is the smallest request held
    finally:
        req.close()
    assert _current() == before
    req.close()  # twice is harmless


def test_a_missing_or_wrong_device_is_a_reason_not_an_exception(tmp_path):
    req, why = request_cpu_latency(0, str(tmp_path / "no-such-device"))
    assert req is None and "does not exist" in why and "no-such-device" in why
    req, why = request_cpu_latency(0, str(tmp_path))  # a directory
    assert req is None and str(tmp_path) in why
    # a file this user may not write: a read-only one, or for root (who may write those) a read-only sysfs file
    locked = tmp_path / "locked"
    locked.write_bytes(b"")
    locked.chmod(0o400)
    if os.geteuid() == 0:
        locked = Path("/sys/kernel/notes")
        if not locked.exists():
            pytest.skip("no file here that root cannot write (/sys/kernel/notes)")
    req, why = request_cpu_latency(0, str(locked))
    assert req is None and "permission denied" in why and "udev" in why and str(locked) in why


def test_the_daemon_runs_without_the_request_and_says_why(replay_table, tmp_path, monkeypatch, capfd):
    """A daemon whose ``[daemon] cpu_latency_us`` cannot be granted (here: the device made to be missing) logs
    one warning with the reason, reports no request at start-up and runs (in-process, a real zenoh session)."""
    pytest.importorskip("zenoh")
    import json

    import service.realtime
    from service.config import load_service_config
    from service.daemon import Daemon
    from tests.conftest import free_ports
    from tests.test_replay import CONFIG

    monkeypatch.setattr(service.realtime, "DEVICE", str(tmp_path / "cpu_dma_latency"))
    cfg = tmp_path / "service.toml"
    cfg.write_text(CONFIG + f'\n[zenoh]\nlisten = ["tcp/127.0.0.1:{free_ports(1)[0]}"]\n\n'
                   "[daemon]\ncpu_latency_us = 0\n")  # fmt: skip
    import gc
    import sys

    switch = sys.getswitchinterval()
    d = Daemon(load_service_config(str(cfg)), str(replay_table), mavlink_url="")
    d.start()
    try:
        assert d.cpu_latency is None
    finally:
        d.close()
        sys.setswitchinterval(switch)  # what start() set for the daemon's process, back for the test run's
        gc.unfreeze()
    log = [json.loads(line) for line in capfd.readouterr().err.splitlines() if line.startswith("{")]
    refused = [r for r in log if r["event"] == "cpu_latency_not_requested"]
    started = next(r for r in log if r["event"] == "started")
    assert len(refused) == 1 and refused[0]["level"] == "warning" and "does not exist" in refused[0]["reason"]
    assert started["cpu_latency_us"] is None and started["prewarm"] is True
    assert log[-1]["event"] == "stopped"
