"""Benchmark: the online pipeline (mapping + table lookup + observers + propagation + advisories).

On a synthetic table of the default grid's size (9 mu x 25 alpha_TPP x 5 C_T on the 5 deg sphere, written
by bench/bench_table.py's writer, with the shipped Bell 206B-3 as its aircraft) and the shipped service
configuration (six observers: four directions, two ground points):

- **replay**: the simulated seed §5.3 cyclic pull-up (``tablegen simulate --out FILE.tlog``, 50 Hz), its
  state series tiled to ``--samples`` samples, through ``Pipeline.run``: updates per CPU-second (one core)
  and the speed against real time of the 50 Hz log;
- **live**: ``Pipeline.step`` one sample at a time (what the daemon does per state message): p50 / p99
  latency per update (wall clock: on a shared machine p99 includes the other processes' time slices);
- RSS of the process at the end.

The lookup's speed-up against ``scipy.interpolate.RegularGridInterpolator`` is printed by
bench/bench_table.py. The last printed line is a JSON object.

    .venv/bin/python bench/bench_replay.py [--samples 20000]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def tiled_state(state, n):
    """The state series repeated end to end (time continued) to n samples."""
    from service.state import State, StateField

    reps = int(np.ceil(n / len(state)))
    dt = 1.0 / state.rate_hz
    span = state.t[-1] - state.t[0] + dt
    t = np.concatenate([state.t + r * span for r in range(reps)])[:n]
    fields = {k: StateField(np.concatenate([f.values] * reps)[:n], f.source, f.origin,
                            np.concatenate([f.stale] * reps)[:n]) for k, f in state.fields.items()}  # fmt: skip
    return replace(state, t=t, segment=np.zeros(n, int), fields=fields) if isinstance(state, State) else state


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=20000, help="replay samples (default 20000)")
    ap.add_argument("--live", type=int, default=2000, help="live updates timed one by one (default 2000)")
    args = ap.parse_args()

    from bench_table import rss_mb, write_table

    from service.config import load_service_config
    from service.pipeline import Pipeline
    from service.state import build_state
    from service.telemetry import read_log
    from tablegen.aircraft import CONFIG_DIR, DEFAULT_AIRCRAFT, load_aircraft
    from tablegen.dynamics import fly_maneuver
    from tablegen.maneuver import load_maneuver
    from tablegen.table import open_table
    from tablegen.telemetry_out import write_simulation_tlog

    rss0 = rss_mb()
    tmp = Path(tempfile.mkdtemp(prefix="qsam-bench-"))
    table_path = tmp / "default-size.h5"
    t0 = time.perf_counter()
    write_table(table_path, attrs={"aircraft_name": "Bell 206B-3", "aircraft_toml": Path(DEFAULT_AIRCRAFT).read_text()})
    print(f"synthetic default-size table written in {time.perf_counter() - t0:.1f} s "
          f"({table_path.stat().st_size / 1e6:.0f} MB)", flush=True)  # fmt: skip

    aircraft = load_aircraft()
    man = load_maneuver(CONFIG_DIR / "maneuvers" / "cyclic-climb-4425.toml")
    _, _, sim = fly_maneuver(aircraft, man, 1.225, flapping="second-order")
    tlog = tmp / "pullup.tlog"
    write_simulation_tlog(tlog, aircraft, 1.225, sim)
    config = load_service_config(CONFIG_DIR / "service.toml")

    t_open = time.perf_counter()
    table = open_table(table_path)
    pipe = Pipeline(table, config)
    t_open = time.perf_counter() - t_open
    state = build_state(read_log(tlog), aircraft=pipe.aircraft)
    rate = state.rate_hz
    long = tiled_state(state, args.samples)
    pipe.run(tiled_state(state, 500))  # warm the cache
    t0, c0 = time.perf_counter(), time.process_time()
    pred = pipe.run(long)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    ups = len(long) / cpu  # per CPU-second: the machine may be shared
    n_levels = int(np.isfinite(pred.levels["oaspl_db"][:, 0]).sum())
    print(f"replay: {len(long)} samples at {rate:g} Hz in {cpu:.3f} CPU-s ({wall:.3f} s wall): {ups:,.0f} updates per "
          f"CPU-second, {len(long) / rate / cpu:,.0f}x real time ({n_levels} with levels, {len(pred.events)} advisory "
          "changes)")

    # live: one sample at a time, as the daemon does
    pipe.reset()
    lat = []
    s = long
    names = ("density", "u", "w", "q", "fx", "fz", "theta", "omega")
    cols = {k: s.fields[k].values for k in names}
    for i in range(min(args.live, len(s))):
        t1 = time.perf_counter()
        pipe.step(float(s.t[i]), rho=float(cols["density"][i]), u=float(cols["u"][i]), w=float(cols["w"][i]),
                  q=float(cols["q"][i]), fx=float(cols["fx"][i]), fz=float(cols["fz"][i]),
                  theta=float(cols["theta"][i]), omega=float(cols["omega"][i]))  # fmt: skip
        lat.append(time.perf_counter() - t1)
    lat = np.array(lat) * 1e3
    p50, p99 = np.percentile(lat, [50, 99])
    print(f"live step (mapping + lookup + observers + propagation + advisories): p50 {p50:.3f} ms, "
          f"p99 {p99:.3f} ms over {lat.size} updates")  # fmt: skip
    rss = rss_mb()
    print(f"table open {t_open * 1e3:.1f} ms; RSS {rss:.0f} MB (start {rss0:.0f} MB)")
    table.close()
    out = {"replay_updates_per_s": round(ups), "replay_x_realtime_50hz": round(len(long) / rate / cpu),
           "live_p50_ms": round(float(p50), 4), "live_p99_ms": round(float(p99), 4), "rss_mb": round(rss, 1),
           "table_open_ms": round(t_open * 1e3, 2), "samples": len(long), "observers": len(pipe.names)}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
