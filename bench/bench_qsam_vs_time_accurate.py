"""Q-SAM replay against the time-accurate manoeuvre noise at the same ground microphones (docs/maneuver-noise.md).

One simulated manoeuvre (default the seed's moderate pull-up, configs/maneuvers/pullup-moderate.toml) is

1. radiated time-accurately to the seed's flight-test microphones (tablegen.maneuver_noise: thickness,
   low-frequency loading and the bvi increment of the time-integrated wake, or of ``--wake``; ideal ground
   reflection, or free field with ``--no-ground``), and
2. written as a MAVLink tlog (``tablegen simulate --out``, 2 s trimmed lead) and replayed through
   ``qsam replay`` with the same microphones as ``kind = "ground"`` observers, a hard ground (or none) and
   no atmospheric absorption (the FW-H model is lossless).

Per source revolution of the time-accurate model (heard at the hub's reception of its centre), the Q-SAM
levels are interpolated at the same observer time, unshifted and shifted by the quasi-steady lead (one
revolution, seed §4.4, Fig. 4.56; ``--leads`` for others), and the differences OASPL and BVISPL (Q-SAM minus
time-accurate) are tabulated (mean, RMS, worst) per microphone and plotted over time. It also prints, per
microphone and metric, the shift of the Q-SAM curve that minimises the RMS difference (the lead actually
seen; docs/maneuver-noise.md, "The quasi-steady lead"). ``--exact-every N`` repeats the comparison with the
table point computed at the replay's own state every N-th sample instead of interpolated (the table's
interpolation error removed). The curves go to ``levels-<wake>.csv``.

Usage::

    .venv/bin/python bench/bench_qsam_vs_time_accurate.py --table T.h5 [--maneuver FILE] [--out-dir DIR]
        [--wake W] [--no-ground] [--leads 0,1] [--exact-every N] [--reuse]

``--table`` must cover the manoeuvre's (mu, alpha_TPP, C_T): configs/grids/pullup-moderate.toml and
pullup-fast.toml (docs/maneuver-noise.md).
"""

from __future__ import annotations

import argparse
import csv
import math
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from tablegen.aircraft import load_aircraft  # noqa: E402
from tablegen.atmosphere import isa  # noqa: E402
from tablegen.dynamics import fly_maneuver  # noqa: E402
from tablegen.maneuver import load_maneuver  # noqa: E402
from tablegen.maneuver_noise import (  # noqa: E402
    ManeuverNoiseSettings,
    load_microphones,
    maneuver_noise,
    trajectory_from_simulation,
)
from tablegen.telemetry_out import write_simulation_tlog  # noqa: E402

sys.path.insert(0, str(REPO / "bench"))
from service_toml import shipped, to_toml  # noqa: E402

LEAD_S = 2.0


def service_config(mics, table, aircraft_name, ground="hard") -> str:
    """The shipped service configuration with this table, the microphones as ground observers, a hard
    ground (or ``ground``) at the telemetry origin's level and no atmospheric absorption (the FW-H model is
    lossless)."""
    base = shipped()
    base["table"] = {"path": str(table), "aircraft": aircraft_name}
    base.pop("reference", None)
    base["propagation"].update({"absorption": False, "ground": ground, "ground_altitude_m": 0.0})
    base["output"] = {"rate_hz": 10.0, "sinks": []}
    base["observers"] = [{"name": m.name, "kind": "ground", "ned_m": list(m.ned)} for m in mics]
    return to_toml(base)


def read_replay(path, names):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))

    def col(key):
        return np.array([float(r[key]) if r[key] != "" else np.nan for r in rows])

    out = {k: col(k) for k in ("t_s", "mu", "alpha_tpp_deg", "ct")}
    for n in names:
        for k in ("oaspl_db", "bvispl_db", "lf_db", "t_heard_s", "azimuth_deg", "elevation_deg"):
            out[f"{n}_{k}"] = col(f"{n}_{k}")
    return out


def exact_lookups(q, names, table_path, every):
    """The replay's levels with the table's interpolation error removed: at every ``every``-th sample the table
    point of the replay's own (mu, alpha_TPP, C_T) is computed (tablegen.point, the table's point settings) in
    the directions the replay looked up, and the difference exact - interpolated (at the reference sphere, where
    the propagation to the microphone is the same for both) is added to the replay's level; linear in time
    between those samples."""
    from tablegen.commands.plot import _settings
    from tablegen.point import Directions, point_noise
    from tablegen.rotor.tpp import tpp_condition
    from tablegen.table import open_table

    tab = open_table(table_path)
    prov = tab.provenance
    settings = _settings(tab)  # the exact points at the table's own point settings
    aircraft = load_aircraft()
    rho, c = prov["density_kg_m3"], prov["speed_of_sound_m_s"]
    n = q["t_s"].size
    idx = np.arange(0, n, every)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    corr = {f"{nm}_{k}": np.full(idx.size, np.nan) for nm in names for k in ("oaspl_db", "bvispl_db")}
    c0 = time.process_time()
    for j, i in enumerate(idx):
        mu, al, ct = q["mu"][i], math.radians(q["alpha_tpp_deg"][i]), q["ct"][i]
        az = np.radians([q[f"{nm}_azimuth_deg"][i] for nm in names])
        el = np.radians([q[f"{nm}_elevation_deg"][i] for nm in names])
        if not np.all(np.isfinite([mu, al, ct, *az, *el])):
            continue
        res = point_noise(aircraft, tpp_condition(aircraft, mu, al, ct, rho),
                          Directions.of(az, el, prov["reference_radius_m"]), settings, speed_of_sound=c,
                          miss_distance=False)
        for metric in ("oaspl_db", "bvispl_db"):
            ex = np.asarray(getattr(res.levels["total"], metric)).ravel()
            for k, nm in enumerate(names):
                tb = float(np.asarray(tab.level(mu, al, ct, az[k], el[k], metric=metric).values))
                corr[f"{nm}_{metric}"][j] = ex[k] - tb
    print(f"exact table points at {idx.size} replay samples: {time.process_time() - c0:.0f} s CPU")
    out = dict(q)
    for key, v in corr.items():
        ok = np.isfinite(v)
        out[key] = q[key] + np.interp(q["t_s"], q["t_s"][idx][ok], v[ok])
    return out


def stats(d):
    d = d[np.isfinite(d)]
    if d.size == 0:
        return math.nan, math.nan, math.nan
    return float(np.mean(d)), float(np.sqrt(np.mean(d * d))), float(d[np.argmax(np.abs(d))])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--table", required=True)
    ap.add_argument("--maneuver", default=str(REPO / "configs" / "maneuvers" / "pullup-moderate.toml"))
    ap.add_argument("--microphones", default=str(REPO / "configs" / "microphones" / "seed-flight-test.toml"))
    ap.add_argument("--out-dir", default="qsam-vs-time-accurate")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--wake", default="time-integrated", choices=("time-integrated", "quasi-steady", "table"),
                    help="wake of the time-accurate model's bvi loads (default time-integrated: the full model)")
    ap.add_argument("--reuse", action="store_true", help="reuse the time-accurate levels saved by an earlier run")
    ap.add_argument("--no-ground", action="store_true",
                    help="free field on both sides (no ground reflection in the time-accurate model, ground "
                         "'none' in the service)")
    ap.add_argument("--leads", default="0,1",
                    help="comma-separated shifts of the Q-SAM curve [rev] to tabulate (default 0,1)")
    ap.add_argument("--exact-every", type=int, default=0, metavar="N",
                    help="also compare with the table point computed (tablegen.point) at the replay's own state "
                         "and directions every N-th replay sample instead of interpolated in the table (the "
                         "table's interpolation error removed; about 0.4 s CPU per sample)")
    ap.add_argument("--skip-from-revs", type=float, default=0.0,
                    help="leave out revolutions heard before this many revolutions after the record start")
    args = ap.parse_args(argv)
    leads = [float(v) for v in args.leads.split(",")]
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    man = load_maneuver(args.maneuver)
    mics = load_microphones(args.microphones)
    rho = float(isa(man.altitude).density)
    c = float(isa(man.altitude).speed_of_sound)
    aircraft, _, sim = fly_maneuver(load_aircraft(), man, rho)
    traj = trajectory_from_simulation(aircraft, sim, rho)
    period = traj.period

    tag = args.wake + ("-free-field" if args.no_ground else "")
    cache = out / f"{man.name}-time-accurate-{tag}.npz"
    if args.reuse and cache.is_file():
        z = np.load(cache)
        ta = {m.name: {k: z[f"{m.name}/{k}"] for k in ("t_heard_s", "oaspl_db", "bvispl_db")} for m in mics}
        print(f"time-accurate: reused {cache}")
    else:
        t0 = time.perf_counter()
        c0 = time.process_time()
        res = maneuver_noise(traj, mics, ManeuverNoiseSettings(sources=("thickness", "loading", "bvi"),
                                                               ground=not args.no_ground, workers=args.workers,
                                                               speed_of_sound=c, wake=args.wake))
        cpu = time.process_time() - c0 + res.cpu_s["worker_processes"]
        print(f"time-accurate: {time.perf_counter() - t0:.1f} s wall, {cpu:.1f} s CPU "
              f"(bvi loads {res.cpu_s.get('bvi_loads', 0):.1f} s)")
        ta = {m.name: {"t_heard_s": res.metrics[m.name].t_heard_s,
                       "oaspl_db": res.metrics[m.name].levels["total"]["oaspl_db"],
                       "bvispl_db": res.metrics[m.name].levels["total"]["bvispl_db"]} for m in mics}
        np.savez(cache, **{f"{n}/{k}": v for n, d in ta.items() for k, v in d.items()})

    tlog = out / f"{man.name}.tlog"
    write_simulation_tlog(tlog, aircraft, rho, sim, lead_s=LEAD_S)
    cfg = out / "service.toml"
    cfg.write_text(service_config(mics, Path(args.table).resolve(), aircraft.name,
                                 "none" if args.no_ground else "hard"))
    qcsv = out / f"{man.name}-replay{'-free-field' if args.no_ground else ''}.csv"
    qsam = shutil.which("qsam") or str(Path(sys.executable).with_name("qsam"))
    t1 = time.perf_counter()
    subprocess.run([qsam, "replay", str(tlog), "--table", args.table, "--out", str(qcsv), "--config", str(cfg)],
                   check=True, stdout=subprocess.DEVNULL)
    print(f"qsam replay: {time.perf_counter() - t1:.1f} s wall")
    from service.links.csv_sink import column_name

    names = [column_name(m.name) for m in mics]
    q = read_replay(qcsv, names)
    # the replay's clock: the manoeuvre's t = 0 is the first sample after the lead
    t_q0 = q["t_s"][0] + LEAD_S
    variants = {"table": q}
    if args.exact_every > 0:
        variants["exact"] = exact_lookups(q, names, args.table, args.exact_every)
    rows, series, best = [], {}, []
    for variant, qv in variants.items():
        for m, n in zip(mics, names, strict=True):
            rm = ta[m.name]
            th = qv[f"{n}_t_heard_s"] - t_q0
            ok = np.isfinite(th)
            keep = rm["t_heard_s"] >= rm["t_heard_s"][0] + args.skip_from_revs * period
            res = {}
            for metric in ("oaspl_db", "bvispl_db"):
                lq = qv[f"{n}_{metric}"][ok]
                lt = rm[metric][keep]
                t_rev = rm["t_heard_s"][keep]
                for lead in leads:
                    lq_at = np.interp(t_rev - lead * period, th[ok], lq, left=np.nan, right=np.nan)
                    d = lq_at - lt
                    res[(metric, lead)] = d
                    rows.append((variant, m.name, metric, lead, *stats(d)))
                shifts = np.arange(-1.0, 2.5001, 0.01)
                rms = [stats(np.interp(t_rev - s * period, th[ok], lq, left=np.nan, right=np.nan) - lt)[1]
                       for s in shifts]
                k = int(np.nanargmin(rms))
                best.append((variant, m.name, metric, float(shifts[k]), float(rms[k])))
                series[(variant, m.name, metric)] = (t_rev, lt, np.interp(t_rev, th[ok], lq, left=np.nan,
                                                                          right=np.nan))
            series[(variant, m.name, "diff")] = res
    for variant in variants:
        what = ("the table's interpolated levels" if variant == "table" else
                "the table point computed at the replay's own state instead of interpolated (--exact-every)")
        print(f"\nQ-SAM minus time-accurate, per revolution [dB], {what}; lead: Q-SAM shifted later by that many "
              "revolutions")
        print(f"{'microphone':>12} {'metric':>10} {'lead':>4} {'mean':>7} {'rms':>7} {'worst':>7}")
        for r in rows:
            if r[0] == variant:
                print(f"{r[1]:>12} {r[2]:>10} {r[3]:>4g} {r[4]:7.2f} {r[5]:7.2f} {r[6]:7.2f}")
        print("shift of the Q-SAM curve that minimises the RMS difference [rev] (RMS there [dB])")
        for b in best:
            if b[0] == variant:
                print(f"{b[1]:>12} {b[2]:>10} {b[3]:5.2f} ({b[4]:.2f})")
    with open(out / f"differences-{tag}.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["levels", "microphone", "metric", "lead_revs", "mean_db", "rms_db", "worst_db"])
        for r in rows:
            w.writerow([r[0], r[1], r[2], f"{r[3]:g}", *(f"{v:.3f}" for v in r[4:])])
    with open(out / f"levels-{tag}.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["microphone", "metric", "t_heard_s", "time_accurate_db",
                    *(f"qsam_{v}_db" for v in variants)])
        for m in mics:
            for metric in ("oaspl_db", "bvispl_db"):
                t_rev, lt, _ = series[("table", m.name, metric)]
                cols = [series[(v, m.name, metric)][2] for v in variants]
                for i in range(t_rev.size):
                    w.writerow([m.name, metric, f"{t_rev[i]:.4f}", f"{lt[i]:.3f}", *(f"{c[i]:.3f}" for c in cols)])
    try:
        from tablegen.plotting import pyplot

        plt = pyplot()
    except Exception as exc:  # matplotlib missing
        print(f"no plot: {exc}")
        return 0
    fig, axes = plt.subplots(3, len(mics), figsize=(5.2 * len(mics), 9), sharex=True, squeeze=False)
    for j, m in enumerate(mics):
        for i, metric in enumerate(("oaspl_db", "bvispl_db")):
            t_rev, lt, lq = series[("table", m.name, metric)]
            ax = axes[i, j]
            ax.plot(t_rev, lt, label="time-accurate")
            ax.plot(t_rev, lq, label="Q-SAM replay")
            if "exact" in variants:
                ax.plot(t_rev, series[("exact", m.name, metric)][2], ls="--", label="Q-SAM, exact table point")
            ax.set_ylabel(f"{metric.split('_')[0].upper()} [dB]")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
            if i == 0:
                ax.set_title(f"{m.name} microphone")
        ax = axes[2, j]
        for metric in ("oaspl_db", "bvispl_db"):
            for lead in leads:
                d = series[("table", m.name, "diff")][(metric, lead)]
                t_rev = series[("table", m.name, metric)][0]
                ax.plot(t_rev, d, ls="-" if lead else ":", label=f"{metric.split('_')[0].upper()}, lead {lead:g} rev")
        ax.axhline(3, color="k", lw=0.5)
        ax.axhline(-3, color="k", lw=0.5)
        ax.set_ylabel("Q-SAM - time-accurate [dB]")
        ax.set_xlabel("observer time [s] (manoeuvre t = 0)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"{man.name}: Q-SAM replay vs time-accurate model ({args.wake} wake; ground microphones, "
                 f"{'free field' if args.no_ground else 'hard ground'})")
    fig.tight_layout()
    png = out / f"qsam-vs-time-accurate-{tag}.png"
    fig.savefig(png, dpi=110)
    print(f"\nplot -> {png}, table -> {out / f'differences-{tag}.csv'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
