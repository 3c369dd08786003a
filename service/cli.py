"""``qsam``: the online cockpit acoustic advisory service (docs/architecture.md §4-6, docs/service.md).

``qsam replay LOG --table FILE --out FILE.csv [--config configs/service.toml] [--plot FILE.png] [--align MODE]
[--realtime]``
runs the online pipeline (service/pipeline.py) over a recorded telemetry log: one CSV row per prediction.
``qsam run --config configs/service.toml [--table FILE] [--mavlink URL] [--gcs URL]`` runs it live
(service/daemon.py): MAVLink and zenoh in, predictions on zenoh and advisories to the ground station out.
Errors a user can fix (a truncated log of an unknown format, a missing or wrong-version table, a table for
another aircraft than the configuration names) print one line and exit with code 2.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import sys
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path


def _version() -> str:
    try:
        return version("qsam")
    except PackageNotFoundError:  # running from a source tree that is not installed
        return "unknown"


def _default_config() -> str:
    from tablegen.aircraft import CONFIG_DIR

    return str(Path(CONFIG_DIR) / "service.toml")


def build_parser() -> argparse.ArgumentParser:
    from service.state import ALIGNS

    parser = argparse.ArgumentParser(
        prog="qsam",
        description="Q-SAM cockpit acoustic advisory service: predicted far-field noise (OASPL, LF, BVISPL, dBA) "
        "toward configured observers from the aircraft's state, and BVI advisories (docs/service.md).",
    )
    parser.add_argument("--version", action="version", version=f"qsam {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    p = sub.add_parser("replay", help="run the online pipeline over a recorded telemetry log (CSV out)",
                       description="Replay a recorded log (.tlog, ArduPilot .bin/.log, PX4 .ulg) through the "
                       "online pipeline: state -> quasi-steady rotor -> table lookup -> observers -> advisories.")
    p.add_argument("log", metavar="LOG", help="telemetry log: .tlog, ArduPilot dataflash .bin/.log or PX4 .ulg")
    p.add_argument("--table", required=True, metavar="FILE.h5", help="Q-SAM table (tablegen build)")
    p.add_argument("--out", required=True, metavar="FILE.csv", help="predictions, one row per sample")
    p.add_argument("--config", default=None, metavar="FILE.toml",
                   help="service configuration: observers, thresholds, propagation (default: the shipped "
                   "configs/service.toml)")  # fmt: skip
    p.add_argument("--plot", metavar="FILE.png", help="levels per observer and alpha_TPP over time (cf. seed "
                   "Fig. 4.18)")
    p.add_argument("--rate", type=float, default=None, metavar="HZ",
                   help="prediction rate [Hz] (default: the log's attitude rate, at most 50 Hz)")
    p.add_argument("--system-id", type=int, default=None, metavar="ID",
                   help="MAVLink system id of the vehicle (default: the most frequent vehicle heartbeat)")
    p.add_argument("--align", choices=ALIGNS, default="interpolate",
                   help="how each input is brought to the state times: 'interpolate' between its samples before "
                   "and after (default; offline only), or causally as 'qsam run' does: 'extrapolate' along its "
                   "last two samples (the daemon's default) or 'latest' (hold); docs/service.md §6")  # fmt: skip
    p.add_argument("--realtime", action="store_true", help="pace the replay at the log's own speed")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_replay)
    r = sub.add_parser("run", help="the live daemon: MAVLink / zenoh in, predictions and advisories out",
                       description="Run the online pipeline live (docs/service.md §6): the vehicle's MAVLink and/or "
                       "a zenoh JSON state in; predictions, advisories, status and sphere snapshots on zenoh; "
                       "HEARTBEAT, NAMED_VALUE_FLOAT and STATUSTEXT to the ground station. Stops on SIGTERM/SIGINT.")
    r.add_argument("--version", action="version", version=f"qsam {_version()}")
    r.add_argument("--config", default=None, metavar="FILE.toml",
                   help="service configuration (default: the shipped configs/service.toml)")
    r.add_argument("--table", default=None, metavar="FILE.h5", help="Q-SAM table (default: [table] path)")
    r.add_argument("--mavlink", default=None, metavar="URL",
                   help="the vehicle's link, a pymavlink connection string (udpin:127.0.0.1:14550, udpout:HOST:PORT, "
                   "tcp:HOST:PORT, /dev/ttyUSB0,57600; '' = none); overrides [mavlink] url")  # fmt: skip
    r.add_argument("--gcs", default=None, metavar="URL",
                   help="the ground station's link for the advisories (pymavlink connection string); overrides "
                   "[mavlink] gcs (default: back on the input link)")  # fmt: skip
    r.set_defaults(func=run_live)
    d = sub.add_parser("demo", help="the main job: build the quick table, simulate a manoeuvre, replay it",
                       description="The main job on the shipped defaults: build (or reuse) the quick table with "
                       "`tablegen build --grid quick`, fly one of the seed's §5.3 manoeuvres with `tablegen simulate "
                       "--out FILE.tlog` (real MAVLink), and replay it with `qsam replay` (CSV and plot) through the "
                       "shipped configs/service.toml.")  # fmt: skip
    d.add_argument("--out-dir", default="out", help="output folder (default out/)")
    d.add_argument("--maneuver", default="cyclic-climb-4425", metavar="NAME",
                   help="manoeuvre file in configs/maneuvers/ (default cyclic-climb-4425, the seed's cyclic "
                   "pull-up with a 4425 N m pitching moment)")  # fmt: skip
    d.add_argument("--table", default=None, metavar="FILE.h5",
                   help="use this table instead of building OUT_DIR/quick.h5")
    d.set_defaults(func=run_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    from tablegen.files import run_command

    # the daemon writes its log to stderr only, so its stdout is not probed
    return run_command(build_parser(), sys.argv[1:] if argv is None else argv, "qsam",
                       probe_stdout=lambda args: args.command != "run")


def _check_output(name: str, path, suffix: str | None = None, inputs=()):
    """An output file checked before any work (tablegen.files.output: writable, none of ``inputs``), with the
    expected ``suffix``; returns the :class:`tablegen.files.Output` (None for no path)."""
    from tablegen.errors import InputRangeError
    from tablegen.files import output

    if path is None:
        return None
    p = Path(path)
    if not p.is_dir() and suffix and p.suffix.lower() != suffix:
        raise InputRangeError(f"{name}: {str(p)!r}; expected a {suffix} file name")
    return output(name, path, inputs=inputs, example="out" + (suffix or ""))


#: The state fields a prediction rests on, named in the replay's summary with where they came from.
REPLAY_INPUTS = ("theta", "q", "u", "w", "fx", "fz")
#: The highest ``qsam replay --rate`` [Hz] (the live daemon's ``[mavlink] max_rate_hz`` limit).
MAX_REPLAY_RATE_HZ = 1000.0
#: The most predictions of one replay: state samples x observers (about 1.5 kB of memory each, so about 3 GB).
MAX_REPLAY_PREDICTIONS = 2_000_000


def check_replay_size(n_samples: float, n_observers: int, rate_hz: float | None, duration_s: float) -> None:
    """Refuse a replay whose predictions (``n_samples`` x ``n_observers``) exceed :data:`MAX_REPLAY_PREDICTIONS`,
    before the arrays are made."""
    from tablegen.errors import InputRangeError

    n = n_samples * n_observers
    if not n <= MAX_REPLAY_PREDICTIONS:
        rate = "the log's rate" if rate_hz is None else f"{rate_hz:g} Hz"
        raise InputRangeError(f"--rate: {rate} over the log's {duration_s:.1f} s gives {n_samples:.4g} samples x "
                              f"{n_observers} observers = {n:.4g} predictions; expected at most "
                              f"{MAX_REPLAY_PREDICTIONS} (a lower --rate, fewer observers or a shorter log)")


def _progress(enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is in the service extra
        return None
    bar = {"b": None}

    def update(i, n):
        if bar["b"] is None:
            bar["b"] = tqdm(total=n, unit="sample", desc="replay", leave=False, file=sys.stderr)
        bar["b"].n = i
        bar["b"].refresh()
        if i >= n:
            bar["b"].close()

    return update


def _log_span(log) -> float:
    """The time a state grid over ``log`` can span [s]: its segments, or else its longest stream."""
    spans = [float(s.t[-1] - s.t[0]) for s in log.streams.values() if len(s)]
    return max(log.duration, *spans, 0.0)


def run_replay(args) -> int:
    from service.config import load_service_config
    from service.pipeline import Pipeline
    from service.state import build_state
    from service.telemetry import read_log
    from tablegen.errors import InputRangeError
    from tablegen.files import distinct
    from tablegen.table import open_table

    if args.rate is not None and not (math.isfinite(args.rate) and 0 < args.rate <= MAX_REPLAY_RATE_HZ):
        raise InputRangeError(f"--rate: {args.rate:g} Hz; expected more than 0 and at most {MAX_REPLAY_RATE_HZ:g} Hz")
    if args.system_id is not None and not 1 <= args.system_id <= 255:
        raise InputRangeError(f"--system-id: {args.system_id}; expected a MAVLink system id 1..255")
    try:  # a log name that cannot even be inspected (too long, a symlink loop, no permission): one line, LOG
        os.stat(args.log)
    except (FileNotFoundError, NotADirectoryError, ValueError):
        pass  # the log reader names these
    except OSError as exc:
        from tablegen.files import path_error_line

        raise InputRangeError(path_error_line(exc, [("LOG", args.log)]) or f"LOG: {exc}") from None
    config_path = args.config or _default_config()
    inputs = [("LOG", args.log), ("--table", args.table), ("--config", config_path)]
    out = _check_output("--out", args.out, ".csv", inputs)
    plot = _check_output("--plot", args.plot, ".png", inputs)
    distinct(out, plot)
    if args.plot:
        from tablegen.plotting import pyplot

        pyplot()  # refuse a missing matplotlib before any work
    config = load_service_config(config_path)
    t0 = time.perf_counter()
    with open_table(args.table) as table:
        pipe = Pipeline(table, config)
        log = read_log(args.log, system_id=args.system_id)
        k = len(pipe.names)
        if args.rate is not None:  # before the state's arrays: 1e6 Hz asked for 9 GB
            span = _log_span(log)
            check_replay_size(math.floor(span * args.rate) + max(1, len(log.segments)), k, args.rate, span)
        state = build_state(log, rate_hz=args.rate, aircraft=pipe.aircraft, align=args.align)
        if len(state) == 0:
            raise InputRangeError(f"{args.log}: no attitude samples to predict from; expected a flight log with "
                                  "attitude and accelerometer records")  # fmt: skip
        check_replay_size(len(state), k, args.rate, log.duration)
        pred = pipe.run(state, progress=_progress(not args.quiet and not args.realtime))
    wall = time.perf_counter() - t0
    rows = write_predictions(out, state, pred, realtime=args.realtime)
    c = log.counters
    n_ok = int(sum(1 for i in range(len(pred)) if math.isfinite(pred.levels["oaspl_db"][i, 0])))
    print(f"{args.log}: {log.format}, {log.vehicle}; messages read {c.n_read}, dropped {c.n_dropped} "
          f"({', '.join(f'{k} {v}' for k, v in sorted(c.by_reason().items())) or 'none'}); "
          f"other senders {sum(c.other_senders.values())}")  # fmt: skip
    # where each input of a prediction came from: a stream the log lacks (or a damaged one, set aside) shows here
    desc = state.describe()
    missing = [f"{k} ({desc[k]['origin']})" for k in REPLAY_INPUTS if k in desc and desc[k]["source"] == "missing"]
    print("inputs: " + "; ".join(f"{k} {desc[k]['origin']}" for k in REPLAY_INPUTS if k in desc
                                 and desc[k]["source"] != "missing")
          + (f"; MISSING: {', '.join(missing)} -- no prediction rests on them" if missing else ""))  # fmt: skip
    print(f"predictions written: {rows} rows to {args.out} ({n_ok} with levels; stale {int(pred.stale.sum())}, "
          f"outside the model {int(pred.outside_model.sum())}, outside the table {int(pred.outside_envelope.sum())}); "
          f"{len(pred.events)} advisory change(s); {wall:.2f} s for {log.duration:.1f} s of flight "
          f"({log.duration / max(wall, 1e-9):.0f}x real time)")  # fmt: skip
    for ev in pred.events:
        print(f"  t = {ev.time:8.2f} s  {ev.kind:7s} {ev.message}")
    if plot is not None:
        with plot.writing() as path:
            plot_replay(pred, path, title=f"{Path(args.log).name} through {Path(args.table).name}")
        print(f"plot written to {args.plot}")
    return 0


def run_live(args) -> int:
    """``qsam run``: the live daemon (service/daemon.py). SIGTERM, SIGINT and SIGHUP are taken from here on: one
    during the start-up (the imports, the configuration, the table) stops the daemon cleanly once it has
    started, instead of killing it or printing a traceback."""
    import signal
    import threading

    stop, early = threading.Event(), []

    def on_signal(signum, _frame):
        early.append(signal.Signals(signum).name)
        stop.set()

    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, on_signal)
    from service.config import load_service_config
    from service.daemon import run_daemon

    config = load_service_config(args.config or _default_config())
    return run_daemon(config, args.table, args.mavlink, args.gcs, stop_event=stop, early_signals=early)


def run_demo(args) -> int:
    """``qsam demo``: tablegen build (quick grid) -> tablegen simulate (.tlog) -> qsam replay (CSV + plot)."""
    import subprocess

    from tablegen.aircraft import CONFIG_DIR
    from tablegen.errors import InputRangeError
    from tablegen.files import distinct, output, output_dir

    man = Path(CONFIG_DIR) / "maneuvers" / f"{args.maneuver}.toml"
    if not man.is_file():
        names = ", ".join(sorted(p.stem for p in (Path(CONFIG_DIR) / "maneuvers").glob("*.toml")))
        raise InputRangeError(f"--maneuver: {args.maneuver!r} is not a shipped manoeuvre; expected one of {names}")
    inputs = [("--table", args.table)]
    out = output_dir("--out-dir", args.out_dir, inputs=inputs)
    # every file the demo writes, checked before the build: none may be the --table it reads
    planned = [output("--out-dir", out / name, inputs=inputs) for name in (
        f"{args.maneuver}.tlog", f"{args.maneuver}-replay.csv", f"{args.maneuver}-replay.png")]
    if args.table is None:
        planned.append(output("--out-dir", out / "quick.h5"))
    distinct(*planned)

    def tablegen(*cmd):
        p = subprocess.run([sys.executable, "-m", "tablegen.cli", *cmd])
        if p.returncode != 0:
            raise InputRangeError(f"demo: 'tablegen {' '.join(cmd)}' failed with exit code {p.returncode}")

    table = Path(args.table) if args.table else out / "quick.h5"
    if args.table is None and not table.exists():
        from tablegen.files import read_toml

        axes = read_toml("grid", Path(CONFIG_DIR) / "grids" / "quick.toml")[0].get("axes", {})
        n = math.prod(len(v) for v in axes.values())  # the service's layer does not import the builder
        print(f"[1/3] building the quick table {table} ({n} points; resumable: run the demo again if stopped)",
              flush=True)  # fmt: skip
        tablegen("build", "--grid", "quick", "--out", str(table))
    else:
        print(f"[1/3] table: {table}", flush=True)
    tlog = out / f"{args.maneuver}.tlog"
    print(f"[2/3] simulating {args.maneuver} as a MAVLink telemetry log {tlog}", flush=True)
    tablegen("simulate", "--maneuver", str(man), "--out", str(tlog))
    print(f"[3/3] qsam replay {tlog} through {table}", flush=True)
    replay = argparse.Namespace(log=str(tlog), table=str(table), out=str(out / f"{args.maneuver}-replay.csv"),
                                config=None, plot=str(out / f"{args.maneuver}-replay.png"), rate=None, system_id=None,
                                align="interpolate", realtime=False, quiet=True)  # fmt: skip
    return run_replay(replay)


def write_predictions(path, state, pred, realtime: bool = False) -> int:
    """The predictions CSV (one row per sample; columns of service/outputs/csv_sink.py, docs/service.md).

    ``path``: a :class:`tablegen.files.Output` (written whole or not at all) or a plain path."""
    from service.outputs.csv_sink import header, row
    from service.qsam import describe_reasons
    from tablegen.files import Output, output

    target = path if isinstance(path, Output) else output("--out", path)
    start = time.perf_counter()
    k = len(pred.observers)
    with target.open("w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(header(pred.observers))
        for i in range(len(pred)):
            if realtime:
                lag = (pred.t[i] - pred.t[0]) - (time.perf_counter() - start)
                if lag > 0:
                    time.sleep(lag)
            obs = [(pred.levels["oaspl_db"][i, j], pred.levels["lf_db"][i, j], pred.levels["bvispl_db"][i, j],
                    pred.levels["oaspl_dba"][i, j], pred.azimuth[i, j], pred.elevation[i, j], pred.distance[i, j],
                    pred.t_heard[i, j]) for j in range(k)]  # fmt: skip
            wr.writerow(row(t=pred.t[i], airspeed=state.airspeed[i], flight_path=state.flight_path[i],
                            pitch=state.theta[i], q=state.q[i], mu=pred.mu[i], alpha_tpp=pred.alpha_tpp[i],
                            ct=pred.ct[i], theta0=pred.theta0[i], B1=pred.B1[i], a1=pred.a1[i], stale=pred.stale[i],
                            outside_model=pred.outside_model[i], outside_envelope=pred.outside_envelope[i],
                            outside_reason=describe_reasons(int(pred.outside_reason[i])), observers=obs,
                            advisory=pred.advisory[i]))  # fmt: skip
    return len(pred)


def plot_replay(pred, path, title: str = "") -> None:
    """OASPL, LF and BVISPL per observer and alpha_TPP over time (cf. seed Fig. 4.18, bottom panels)."""
    import numpy as np

    from tablegen.plotting import pyplot

    plt = pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    for ax, m, label in zip(axes[:3], ("oaspl_db", "lf_db", "bvispl_db"),
                            ("OASPL [dB]", "LF, BPF 1-6 [dB]", "BVISPL, BPF 6-40 [dB]"), strict=True):
        for j, name in enumerate(pred.observers):
            ax.plot(pred.t, pred.levels[m][:, j], lw=1.2, label=name)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ev in pred.events:
        axes[2].axvline(ev.time, color="tab:red" if ev.kind == "raised" else "tab:green", lw=0.8, ls="--")
    axes[0].legend(fontsize=8, ncol=3, loc="upper left")
    ax = axes[3]
    ax.plot(pred.t, np.degrees(pred.alpha_tpp), color="k", lw=1.2, label="alpha_TPP")
    out = pred.outside_envelope | pred.outside_model
    if np.any(out):
        ax.plot(pred.t[out], np.degrees(pred.alpha_tpp[out]), "o", ms=2, color="tab:orange",
                label="outside the table or the model")  # fmt: skip
    ax.set_ylabel("alpha_TPP [deg]")
    ax.set_xlabel("time [s]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
