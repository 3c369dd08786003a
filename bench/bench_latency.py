"""Benchmark: ``qsam run`` latency and sustained rate on loopback (the daemon as a subprocess, real links).

- **zenoh baseline**: a bare zenoh ping-pong between this process and an echo session in the same process
  (publish -> the echo's callback republishes -> received here): zenoh's own loopback cost, measured in the
  same run as the daemon, for the ratio;
- **zenoh**: a JSON state (docs/service.md §6) published here -> the daemon's prediction received here, one at
  a time (no queueing): p50 / p99 round trip, and the daemon's own latency (state received -> prediction
  published, from its status health);
- **MAVLink/UDP**: a simulated flight (``--maneuver``, default the seed's moderate pull-up: 12 s with the trimmed
  lead, 600 states; ``tablegen simulate --out FILE.tlog``) sent on a real UDP socket at the flight's own rate;
  the daemon's own latency (the message that completes a state -> its prediction published) from its status
  health (``latency_by_link``);
- **sustained**: JSON states at ``--rate`` Hz for ``--seconds`` s (``--long``: 600 s at 5 kHz): states sent,
  received by the daemon, predictions out, drops, and the daemon's RSS at the start and the end.

The daemon runs with the latency settings of configs/service.toml (``[daemon] prewarm = true``,
``cpu_latency_us = 0``) unless ``--no-prewarm`` / ``--no-cpu-latency``; ``--baseline`` then repeats the two
latency runs with a second daemon without any of them, in the same process, and prints the ratios
(``*_vs_baseline``).

It needs a table: ``--table FILE`` (e.g. tests' small grid, or ``tablegen build --grid quick``). The last
printed line is a JSON object.

    .venv/bin/python bench/bench_latency.py --table out/quick.h5 [--rate 5000 --seconds 20] [--long]
        [--ping-gap-ms 20] [--busy-poll] [--no-prewarm] [--no-cpu-latency] [--baseline] [--daemon-cpu N]
        [--maneuver NAME] [--observers two|shipped] [--sphere-rate-hz HZ]

The daemon's configuration is configs/service.toml with the bench's links and, by default, two direction
observers (``--observers shipped``: the shipped six).
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from tests.conftest import free_ports  # noqa: E402  (loopback ports free for TCP and UDP)

os.environ["MAVLINK20"] = "1"
sys.path.insert(0, str(REPO / "bench"))
from service_toml import shipped, to_toml  # noqa: E402

#: The bench's default observers (``--observers two``): two directions ahead, as in every run in docs/service.md.
TWO_DIRECTIONS = [
    {"name": "30 deg below ahead", "kind": "direction", "azimuth_deg": 0.0, "elevation_deg": -30.0},
    {"name": "horizon ahead", "kind": "direction", "azimuth_deg": 0.0, "elevation_deg": 0.0},
]


def bench_config(observers, zport, sphere_rate_hz, daemon) -> str:
    """configs/service.toml with the bench's links (zenoh listening on ``zport``, MAVLink given on the command
    line, predictions on zenoh only), its ``[daemon]`` settings and, unless ``observers == "shipped"``, the two
    directions."""
    cfg = shipped()
    cfg["table"] = {**cfg["table"], "path": "unused.h5", "aircraft": "Bell 206B-3"}  # the shipped cache and preload
    cfg["output"] = {"sinks": ["zenoh"]}
    cfg["zenoh"] = {"listen": [f"tcp/127.0.0.1:{zport}"], "sphere_rate_hz": sphere_rate_hz, "ring": 65536}
    cfg["mavlink"] = {"stale_after_s": 2.0}
    cfg["daemon"] = {k: v for k, v in daemon.items() if v is not None}
    cfg.pop("health", None)
    if observers != "shipped":
        cfg["observers"] = TWO_DIRECTIONS
        cfg["advisories"] = {"bvispl_on_db": 88.0}
    return to_toml(cfg)


def zconf(connect=(), listen=()):
    """A peer session on the given loopback endpoints, no multicast scouting (the daemon's own settings)."""
    from service.config import ZenohSettings
    from service.links.zenoh_link import session_config

    return session_config(ZenohSettings(listen=tuple(listen), connect=tuple(connect)))


def pct(x):
    x = np.asarray(x, float) * 1e3
    return {"p50_ms": round(float(np.percentile(x, 50)), 4), "p99_ms": round(float(np.percentile(x, 99)), 4),
            "n": int(x.size)}


def cpu_s(pid):
    """The process's CPU time so far (user + system) [s]."""
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rss_kb(pid):
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--table", required=True)
    ap.add_argument("--pings", type=int, default=500)
    ap.add_argument("--maneuver", default="pullup-moderate", metavar="NAME",
                    help="the simulated flight sent over MAVLink/UDP at its own rate (configs/maneuvers/NAME.toml; "
                    "default the seed's moderate pull-up: 12 s, 600 states at 50 Hz)")
    ap.add_argument("--ping-gap-ms", type=float, default=2.0,
                    help="pause between two zenoh states of the latency run [ms] (20 = the 50 Hz of a flight)")
    ap.add_argument("--rate", type=float, default=5000.0)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--long", action="store_true", help="600 s at 5 kHz")
    ap.add_argument("--observers", choices=("two", "shipped"), default="two",
                    help="two directions ahead (default), or the shipped configuration's six observers (two ground "
                    "points, their thresholds)")
    ap.add_argument("--sphere-rate-hz", type=float, default=0.0,
                    help="the daemon's sphere snapshots [Hz] (configs/service.toml: 1; they run on the work loop)")
    ap.add_argument("--busy-poll", action="store_true", help="the daemon with [daemon] busy_poll = true")
    ap.add_argument("--no-prewarm", action="store_true",
                    help="the daemon with [daemon] prewarm = false (no rehearsal before a periodic state)")
    ap.add_argument("--cpu-latency-us", type=int, default=0, metavar="US",
                    help="[daemon] cpu_latency_us, the kernel's CPU latency request (service/realtime.py; default 0 "
                    "as in configs/service.toml)")
    ap.add_argument("--no-cpu-latency", action="store_true", help="the daemon without [daemon] cpu_latency_us")
    ap.add_argument("--baseline", action="store_true",
                    help="then the zenoh and MAVLink latency runs again with a daemon without the latency settings "
                    "(no pre-warm, no CPU latency request, no polling), for the ratios")
    ap.add_argument("--daemon-cpu", type=int, default=None, metavar="N",
                    help="pin the daemon to CPU N and this process to the others (a dedicated core)")
    args = ap.parse_args(argv)
    if args.long:
        args.rate, args.seconds = 5000.0, 600.0
    import zenoh

    zenoh.init_log_from_env_or("error")
    res = {}
    # zenoh baseline: ping-pong through an echo session
    bport, = free_ports(1)
    echo = zenoh.open(zconf(listen=[f"tcp/127.0.0.1:{bport}"]))
    epub = echo.declare_publisher("bench/pong")
    echo.declare_subscriber("bench/ping", lambda s: epub.put(s.payload.to_bytes()))
    me = zenoh.open(zconf(connect=[f"tcp/127.0.0.1:{bport}"]))
    got = threading.Event()
    me.declare_subscriber("bench/pong", lambda s: got.set())
    ping = me.declare_publisher("bench/ping")
    time.sleep(0.5)
    lat = []
    for _ in range(args.pings):
        got.clear()
        t0 = time.perf_counter()
        ping.put(b'{"t": 1.0}')
        if got.wait(1.0):
            lat.append(time.perf_counter() - t0)
    res["zenoh_baseline_round_trip"] = pct(lat)
    me.close()
    echo.close()

    tmp = Path(tempfile.mkdtemp(prefix="qsam-bench-"))
    tlog = tmp / "cc.tlog"
    subprocess.run([sys.executable, "-m", "tablegen.cli", "simulate", "--maneuver",
                    str(REPO / "configs" / "maneuvers" / f"{args.maneuver}.toml"), "--out", str(tlog)],
                   check=True, capture_output=True, cwd=REPO)  # fmt: skip
    settings = {"busy_poll": args.busy_poll, "prewarm": not args.no_prewarm,
                "cpu_latency_us": None if args.no_cpu_latency else args.cpu_latency_us}
    res.update(daemon_run(args, tmp / "configured", tlog, settings, sustained=True))
    if args.baseline:
        # the same latency runs, the same process, a daemon without the latency settings: the ratios
        base = daemon_run(args, tmp / "baseline", tlog, {"busy_poll": False, "prewarm": False,
                                                          "cpu_latency_us": None}, sustained=False)  # fmt: skip
        res["baseline"] = base
        for k in ("zenoh_daemon_internal", "mavlink_daemon_internal"):
            if res.get(k) and base.get(k):
                res[f"{k}_p99_vs_baseline"] = round(res[k]["p99_ms"] / base[k]["p99_ms"], 3)
                res[f"{k}_p50_vs_baseline"] = round(res[k]["p50_ms"] / base[k]["p50_ms"], 3)
    for k, v in res.items():
        print(f"{k}: {v}")
    print(json.dumps(res))


def daemon_run(args, tmp, tlog, settings, sustained):
    """One daemon (``settings`` its [daemon] table) through the zenoh latency, the MAVLink latency and, with
    ``sustained``, the sustained-rate phases; what it measured and what it ran with."""
    import zenoh

    tmp.mkdir(parents=True)
    res = {}
    zport, mport = free_ports(2)
    cfg = tmp / "service.toml"
    cfg.write_text(bench_config(args.observers, zport, args.sphere_rate_hz, settings))

    pin = None
    if args.daemon_cpu is not None:
        cpu = args.daemon_cpu
        others = os.sched_getaffinity(0) - {cpu}
        if others:
            os.sched_setaffinity(0, others)

        def pin():
            os.sched_setaffinity(0, {cpu})
    proc = subprocess.Popen([sys.executable, "-m", "service.cli", "run", "--config", str(cfg), "--table",
                             args.table, "--mavlink", f"udpin:127.0.0.1:{mport}"], cwd=REPO,
                            stderr=open(tmp / "daemon.log", "w"), preexec_fn=pin)  # fmt: skip
    z = None
    try:
        z = zenoh.open(zconf(connect=[f"tcp/127.0.0.1:{zport}"]))
        status = []
        preds = {"n": 0}
        ev = threading.Event()

        def on_pred(_s):
            preds["n"] += 1
            ev.set()

        z.declare_subscriber("qsam/status", lambda s: status.append(json.loads(s.payload.to_bytes())))
        z.declare_subscriber("qsam/prediction", on_pred)
        pub = z.declare_publisher("qsam/state")
        end = time.monotonic() + 30
        while not status and time.monotonic() < end:
            time.sleep(0.05)
        state = {"u": 38.4, "w": 1.9, "q": 0.0, "fx": 0.32, "fz": -9.8, "theta": 0.033, "rho": 1.225}

        def health():
            n = len(status)
            end = time.monotonic() + 3
            while len(status) == n and time.monotonic() < end:
                time.sleep(0.02)
            return status[-1]["health"]

        t = 1.0
        lat = []
        for _ in range(args.pings):
            t += 0.02
            ev.clear()
            t0 = time.perf_counter()
            pub.put(json.dumps({"t": t, **state}).encode())
            if ev.wait(1.0):
                lat.append(time.perf_counter() - t0)
            time.sleep(args.ping_gap_ms * 1e-3)
        res["zenoh_state_to_prediction_round_trip"] = pct(lat)
        res["zenoh_daemon_internal"] = health()["latency_by_link"].get("zenoh")
        # MAVLink/UDP at the flight's own rate
        from service.telemetry._common import Counters
        from service.telemetry.tlog import frame_packets

        recs = list(frame_packets(tlog.read_bytes(), Counters()))
        udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        n0 = preds["n"]
        cpu0 = cpu_s(proc.pid)
        start = time.perf_counter()
        t_first = recs[0][0]
        for tr, pkt, _ in recs:
            lag = (tr - t_first) * 1e-6 - (time.perf_counter() - start)
            if lag > 0:
                time.sleep(lag)
            udp.sendto(pkt, ("127.0.0.1", mport))
        wall = time.perf_counter() - start
        # the daemon's CPU time over the flight (one core = 100 %): what the pre-warm costs
        res["mavlink_daemon_cpu_percent"] = round(100 * (cpu_s(proc.pid) - cpu0) / wall, 1)
        time.sleep(0.5)
        h = health()
        res["mavlink_predictions"] = preds["n"] - n0
        res["mavlink_daemon_internal"] = h["latency_by_link"].get("mavlink")
        if not sustained:
            return res
        # sustained rate
        h0 = health()
        rss0 = rss_kb(proc.pid)
        n0 = preds["n"]
        sent = 0
        start = time.perf_counter()
        samples_rss = []
        while True:
            el = time.perf_counter() - start
            if el >= args.seconds:
                break
            due = int(el * args.rate)
            while sent < due:
                t += 1e-4
                pub.put(json.dumps({"t": t, **state}).encode())
                sent += 1
            if int(el) > len(samples_rss):
                samples_rss.append(rss_kb(proc.pid))
            time.sleep(0.0005)
        time.sleep(1.0)
        h1 = health()
        rss1 = rss_kb(proc.pid)
        rin = h1["messages_in"].get("zenoh", 0) - h0["messages_in"].get("zenoh", 0)
        out = preds["n"] - n0
        res["sustained"] = {"rate_hz": args.rate, "seconds": args.seconds, "sent": sent, "daemon_received": rin,
                            "predictions": out, "predictions_per_s": round(out / args.seconds, 1),
                            "dropped_before_the_daemon": sent - rin,
                            "dropped_in_the_work_ring": h1["dropped"] - h0["dropped"],
                            "rss_kb_start": rss0, "rss_kb_end": rss1,
                            "rss_kb_second_half_growth": (samples_rss[-1] - samples_rss[len(samples_rss) // 2])
                            if len(samples_rss) > 2 else None,
                            # RSS at tenths of the run (a flat second half: no leak, only the rings filling)
                            "rss_kb_tenths": [samples_rss[min(len(samples_rss) - 1, round(k * len(samples_rss) / 10))]
                                              for k in range(1, 11)] if samples_rss else []}  # fmt: skip
    finally:
        if z is not None:
            z.close()
        proc.terminate()
        proc.wait(10)
        _daemon_log(tmp, res)
    return res


def _daemon_log(tmp, res):
    for line in (tmp / "daemon.log").read_text().splitlines():  # what the daemon ran with (its start-up log)
        try:
            ev = json.loads(line)
        except ValueError:
            continue
        if ev.get("event") == "started":
            res["daemon"] = {k: ev.get(k) for k in ("busy_poll", "prewarm", "cpu_latency_us")}
        elif ev.get("event") == "stopped":
            res["daemon_rehearsals"] = ev.get("health", {}).get("rehearsals")
        elif ev.get("event") == "cpu_latency_not_requested":
            res.setdefault("warnings", []).append(ev.get("reason"))


if __name__ == "__main__":
    main()
