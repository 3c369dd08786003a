"""The flight of scripts/container-check.sh: the daemon's image run with a table mounted read-only, a MAVLink
flight sent to it from the host over UDP at the flight's recorded rate (pymavlink), and what a ground station
on a host UDP port receives checked:

- HEARTBEATs from component 191 (MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID);
- NAMED_VALUE_FLOAT QS_MU, QS_ATPP, QS_CT, QS_BVI, QS_ADV and QS_STALE; while the flight plays, from its
  first QS_STALE = 0 (the flight's first samples may be stale) to its last packet, every QS_STALE is 0 and
  every QS_BVI finite (at least two of each);
- QS_STALE = 1 after the flight stopped (the vehicle silent for [mavlink] stale_after_s);
- the container stopped with SIGTERM (``podman stop``) exits 0 and the daemon logged ``stopped``.

The daemon's configuration is the shipped configs/service.toml with its zenoh end on a free loopback port (the
container shares the host's network). Prints one JSON line of what it saw; exit 0 only if everything held,
1 otherwise (the reasons on stderr). Usage: see ``--help``; the shell script passes the engine's options.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))
from service_toml import shipped, to_toml  # noqa: E402  (the benches' writer of the shipped configuration)

NAMES = {"QS_MU", "QS_ATPP", "QS_CT", "QS_BVI", "QS_ADV", "QS_STALE"}
COMPONENT, ONBOARD_CONTROLLER, AUTOPILOT_INVALID = 191, 18, 8


def free_ports(n: int) -> list[int]:
    """``n`` loopback ports free for both TCP and UDP now."""
    socks, ports = [], []
    try:
        while len(ports) < n:
            t = socket.socket()
            t.bind(("127.0.0.1", 0))
            u = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            socks += [t, u]
            try:
                u.bind(("127.0.0.1", t.getsockname()[1]))
            except OSError:
                continue
            ports.append(t.getsockname()[1])
        return ports
    finally:
        for s in socks:
            s.close()


def flight_packets(tlog: Path) -> list[tuple[float, bytes]]:
    """The tlog's packets with their recorded times (s), as pymavlink reads them."""
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    out = []
    while (m := log.recv_msg()) is not None:
        if m.get_type() != "BAD_DATA":
            out.append((m._timestamp, bytes(m.get_msgbuf())))
    log.close()
    return out


def log_events(text: str) -> list[str]:
    """The ``event`` of each JSON line of the daemon's log."""
    out = []
    for line in text.splitlines():
        try:
            rec = json.loads(line)
        except ValueError:
            continue
        if isinstance(rec, dict) and isinstance(rec.get("event"), str):
            out.append(rec["event"])
    return out


class GroundStation:
    """A pymavlink receiver on a host UDP port; every message with its monotonic receive time."""

    def __init__(self, port: int):
        from pymavlink import mavutil

        self.link = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", dialect="ardupilotmega")
        self.msgs: list[tuple[float, object]] = []
        self._stop = threading.Event()
        self._rx = threading.Thread(target=self._run, daemon=True)
        self._rx.start()

    def _run(self):
        while not self._stop.is_set():
            m = self.link.recv_match(blocking=True, timeout=0.1)
            if m is not None and m.get_type() != "BAD_DATA":
                self.msgs.append((time.monotonic(), m))

    def named(self, name: str, t0: float = -math.inf, t1: float = math.inf) -> list[float]:
        return [m.value for t, m in list(self.msgs) if m.get_type() == "NAMED_VALUE_FLOAT" and m.name == name
                and t0 <= t <= t1]  # fmt: skip

    def close(self):
        self._stop.set()
        self._rx.join(2)
        self.link.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False)
    ap.add_argument("--engine", required=True, help="the container engine's command, e.g. 'podman --runtime X'")
    ap.add_argument("--run-opts", default="", help="options of its 'run' (e.g. ulimits)")
    ap.add_argument("--image", required=True)
    ap.add_argument("--table", type=Path, required=True, help="the table, mounted at /tables/bell206b3.h5")
    ap.add_argument("--flight", type=Path, required=True, help="the MAVLink flight (.tlog) to send")
    ap.add_argument("--work", type=Path, required=True, help="a folder for the configuration")
    ap.add_argument("--start-timeout-s", type=float, default=180.0)
    a = ap.parse_args(argv)
    engine = shlex.split(a.engine)
    zport, mport, gport = free_ports(3)
    cfg = shipped()
    cfg["zenoh"]["listen"] = [f"tcp/127.0.0.1:{zport}"]
    cfg["health"]["prometheus_port"] = 0
    stale_after = float(cfg["mavlink"].get("stale_after_s", 1.0))
    named_rate = float(cfg["mavlink"].get("named_value_rate_hz", 2.0))
    conf = a.work / "service.toml"
    conf.write_text(to_toml(cfg), encoding="utf-8")
    conf.chmod(0o644)  # read by the image's non-root user
    packets = flight_packets(a.flight)
    name = f"qsam-check-{int(time.time())}-{id(a) % 10000}"
    gcs = GroundStation(gport)
    problems: list[str] = []
    seen: dict = {"packets_sent": 0}
    run = [*engine, "run", "-d", "--name", name, "--network=host", *shlex.split(a.run_opts),
           "-v", f"{a.table.resolve()}:/tables/bell206b3.h5:ro", "-v", f"{conf.resolve()}:/app/check.toml:ro",
           a.image, "--config", "/app/check.toml", "--mavlink", f"udpin:127.0.0.1:{mport}",
           "--gcs", f"udpout:127.0.0.1:{gport}"]  # fmt: skip
    started = subprocess.run(run, capture_output=True, text=True)
    if started.returncode != 0:
        gcs.close()
        print(f"container-check: the container did not start: {started.stderr.strip()}", file=sys.stderr)
        return 1
    try:
        # ready when the daemon logged "started" (its HEARTBEATs wait for the vehicle's)
        end = time.monotonic() + a.start_timeout_s
        hb = lambda: [m for _, m in list(gcs.msgs) if m.get_type() == "HEARTBEAT"]  # noqa: E731
        ready = False
        while not ready and time.monotonic() < end:
            out = subprocess.run([*engine, "logs", name], capture_output=True, text=True)
            ready = "started" in log_events(out.stdout + out.stderr)
            state = subprocess.run([*engine, "inspect", "--format", "{{.State.Running}}", name],
                                   capture_output=True, text=True).stdout.strip()  # fmt: skip
            if not ready and state != "true":
                problems.append("the daemon's container stopped before it started")
                break
            time.sleep(0.3)
        if not ready:
            if not problems:
                problems.append(f"the daemon did not log 'started' within {a.start_timeout_s:.0f} s")
        else:
            # the flight at its recorded rate
            udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            t_start = time.monotonic()
            for t, pkt in packets:
                delay = t_start + (t - packets[0][0]) - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                udp.sendto(pkt, ("127.0.0.1", mport))
                seen["packets_sent"] += 1
            t_end = time.monotonic()
            udp.close()
            # the vehicle silent: QS_STALE = 1 within stale_after_s and the next NAMED_VALUE_FLOAT (plus margin)
            wait = stale_after + 2.0 / named_rate + 5.0
            while time.monotonic() < t_end + wait and 1.0 not in gcs.named("QS_STALE", t_end):
                time.sleep(0.05)
            seen["flight_s"] = round(t_end - t_start, 2)
            hbs = hb()
            seen["heartbeats"] = len(hbs)
            if not hbs:
                problems.append("no HEARTBEAT on the ground station's port")
            bad = {(m.type, m.autopilot, m.get_srcComponent()) for m in hbs} - {
                (ONBOARD_CONTROLLER, AUTOPILOT_INVALID, COMPONENT)}
            if bad:
                problems.append(f"HEARTBEATs other than (type, autopilot, component) = (18, 8, 191): {sorted(bad)}")
            names = {m.name for _, m in list(gcs.msgs) if m.get_type() == "NAMED_VALUE_FLOAT"}
            seen["named_values"] = sorted(names)
            if not NAMES <= names:
                problems.append(f"NAMED_VALUE_FLOAT names missing: {sorted(NAMES - names)}")
            stale_in = [(t, m.value) for t, m in list(gcs.msgs) if m.get_type() == "NAMED_VALUE_FLOAT"
                        and m.name == "QS_STALE" and t_start <= t <= t_end]  # fmt: skip
            first_ok = next((t for t, v in stale_in if v == 0.0), None)
            during = [v for t, v in stale_in if first_ok is not None and t >= first_ok]
            bvi = gcs.named("QS_BVI", first_ok, t_end) if first_ok is not None else []
            seen["qs_stale_during_flight"] = [v for _, v in stale_in]
            seen["qs_bvi_during_flight"] = [round(v, 2) for v in bvi]
            if len(during) < 2 or any(v != 0.0 for v in during):
                problems.append(f"QS_STALE while the flight played: {[v for _, v in stale_in]}; expected 0 from "
                                "its first 0 on (at least two)")  # fmt: skip
            if len(bvi) < 2 or not all(math.isfinite(v) for v in bvi):
                problems.append(f"QS_BVI while the flight played: {bvi}; expected finite (at least two)")
            after = gcs.named("QS_STALE", t_end)
            seen["qs_stale_after_flight"] = after
            if 1.0 not in after:
                problems.append(f"QS_STALE after the flight stopped: {after}; expected a 1 within {wait:.1f} s")
            seen["statustext"] = [m.text for _, m in list(gcs.msgs) if m.get_type() == "STATUSTEXT"][:3]
    finally:
        stop = subprocess.run([*engine, "stop", "-t", "10", name], capture_output=True, text=True)
        code = subprocess.run([*engine, "inspect", "--format", "{{.State.ExitCode}}", name], capture_output=True,
                              text=True).stdout.strip()  # fmt: skip
        logs = subprocess.run([*engine, "logs", name], capture_output=True, text=True)
        subprocess.run([*engine, "rm", "-f", "-v", name], capture_output=True, text=True)
        gcs.close()
    log = logs.stdout + logs.stderr
    events = log_events(log)
    seen["exit_code"] = code
    seen["log_events"] = sorted({e for e in events if e})
    if stop.returncode != 0:
        problems.append(f"podman stop failed: {stop.stderr.strip()}")
    if code != "0":
        problems.append(f"the daemon's container exited with {code!r} after SIGTERM, expected 0")
    if "stopped" not in events:
        problems.append("the daemon did not log 'stopped'")
    if "Traceback" in log:
        problems.append("a traceback in the daemon's log")
    print(json.dumps(seen))
    if problems:
        print("container-check: the daemon's log (last 3000 characters):\n" + log[-3000:], file=sys.stderr)
        for p in problems:
            print(f"container-check: FAILED: {p}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
