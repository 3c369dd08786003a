"""Benchmark: one table point (thickness + loading + bvi on the 5 deg sphere), today's point vs its baseline.

Runs, in one process, on the same four points (mu 0.15 / alpha_TPP +2.5 deg / C_T 0.0033; the 60 kt 4.5 deg
descent; mu 0.35 / -8 deg / 0.004; mu 0.40 / -10 deg / 0.004, the default grid's fastest; ``--quick``: the
first only, without the reference):

- **baseline**: the point as it was at commit 7ffb245 (``bench/baseline_point.py``, a frozen copy of the point
  chain with its FW-H and Biot-Savart kernels, ``bench/baseline_point_fwh.py`` and
  ``bench/baseline_point_wake.py``) at that commit's settings: time-domain Formulation 1A, thickness and
  loading at 256 source and observer samples per revolution, bvi at 1024/1024, thickness on 14 x 10 flat
  panels, the wake computed twice (bvi loads, miss distance);
- **new**: today's ``point_noise`` at ``PointSettings()`` (the frequency-domain harmonics, docs/acoustics.md
  "Harmonics of the table point");
- **reference** (not with ``--quick``): the converged point. Same loads (the 24-strip load model is not a
  discretisation of the radiation), radiation converged: harmonic method with thickness on 16 x 24 Gauss
  nodes at 256 samples, loading at 512 and bvi at 1024 source samples per revolution. It is itself
  **cross-checked** against the independent time-domain kernel on every 7th direction (thickness on the same
  Gauss nodes at 1024/1024, loading 1024/1024, bvi 2048/4096 source/observer samples): ``reference_check_db``.

CPU seconds are process CPU time with the kernels on one numba thread (``--threads 1``), as in a table build.
Thickness is computed once per (mu, alpha_TPP) column and reused along C_T (``tablegen.point.thickness_field``),
so the cost of a table point is the point with the column's thickness given plus 1/``--column`` of the
column's thickness (default 5, the default grid's C_T count): ``cpu_s``. ``own_thickness_cpu_s`` is the point
computed on its own (with its own thickness), the figure the earlier version of this bench printed.

Accuracy, against the reference, per direction, for every source and the total (``tablegen.point.SOURCES``):
OASPL, LF, BVISPL (``max_abs_db_vs_reference``) and dBA (``max_abs_dba_vs_reference``) where the reference level
is at least 0 dB (below that a level is round-off: e.g. thickness BVISPL near the poles), and the mean square
of each BPF harmonic 1-40 (``max_abs_harmonic_db_vs_reference``) where it is at least 0 dB and within 30 dB of
that source's loudest harmonic in that direction (a harmonic 30 dB down carries 0.1 % of the source's power;
the band levels that sum the weaker ones are checked directly).

    .venv/bin/python bench/bench_point.py [--quick] [--threads N] [--column N]

The last printed line is a JSON object with ``cpu_s``, ``baseline_cpu_s``, ``speedup`` (baseline / new),
``max_abs_db_vs_reference``, ``max_abs_dba_vs_reference``, ``max_abs_harmonic_db_vs_reference``, the same three for
the baseline (``baseline_*``), ``reference_check_db`` (reference vs the time-domain cross-check, worst of the
level and harmonic criteria), ``max_abs_db`` (new vs baseline), ``same_settings_speedup`` /
``same_settings_max_abs_db`` (today's code at the baseline's resolution fields: what the method alone gains),
the split of the CPU time (``point_cpu_s``, ``thickness_cpu_s`` per column, ``wake_loads_cpu_s``) and the
baseline's (``baseline_*``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

POINTS = (("mu 0.15, +2.5 deg, C_T 0.0033", 0.15, 2.5, 0.0033), ("60 kt, 4.5 deg descent", None, None, None),
          ("mu 0.35, -8 deg, C_T 0.004", 0.35, -8.0, 0.004),
          ("mu 0.40, -10 deg, C_T 0.004", 0.40, -10.0, 0.004))  # fmt: skip
LEVELS = ("oaspl_db", "lf_db", "bvispl_db")
FLOOR_DB = 0.0
HARMONIC_WINDOW_DB = 30.0


def _cpu(fn):
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


def compare(a, b, index=None):
    """Largest level differences of result a against result b (module docstring): (levels, dBA, harmonics)."""
    worst = {"levels": 0.0, "dba": 0.0, "harmonics": 0.0}
    for name in b.levels:
        la, lb = a.levels[name], b.levels[name]
        if index is not None:
            la = la.take(index)
        for m in (*LEVELS, "oaspl_dba"):
            x, y = np.asarray(getattr(la, m)), np.asarray(getattr(lb, m))
            sel = y >= FLOOR_DB
            if np.any(sel):
                key = "dba" if m == "oaspl_dba" else "levels"
                worst[key] = max(worst[key], float(np.max(np.abs(x[sel] - y[sel]))))
        ha, hb = la.harmonic_db, lb.harmonic_db
        sel = (hb >= FLOOR_DB) & (hb >= hb.max(axis=1, keepdims=True) - HARMONIC_WINDOW_DB)
        if np.any(sel):
            worst["harmonics"] = max(worst["harmonics"], float(np.max(np.abs(ha[sel] - hb[sel]))))
    return worst


def wake_and_loads(aircraft, cond, settings, baseline):
    """CPU time of the wake and the loads of one point (bvi loads, miss distance, low-frequency loads)."""
    from tablegen.acoustics.condition import condition_loads, rotor_from_condition
    from tablegen.wake.interactions import wake_report
    from tablegen.wake.loads import azimuths, bvi_acoustic_loads, wake_filaments

    rotor = rotor_from_condition(aircraft, cond, settings.n_span_loads)

    def run():
        condition_loads(cond, rotor, settings.n_tau_loading, settings.inflow)
        if baseline:
            bvi_acoustic_loads(cond, rotor, settings.wake)
            wake_report(cond, settings.wake)
        else:
            fil = wake_filaments(cond, azimuths(settings.wake), settings.wake)
            bvi_acoustic_loads(cond, rotor, settings.wake, filaments=fil)
            wake_report(cond, settings.wake, filaments=fil)

    return _cpu(run)[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="first point only, no reference run")
    ap.add_argument("--threads", type=int, default=1, help="numba threads of the kernels (default 1)")
    ap.add_argument("--column", type=int, default=5, help="points per (mu, alpha_TPP) column sharing one "
                    "thickness computation (default 5)")  # fmt: skip
    args = ap.parse_args()
    os.environ["NUMBA_NUM_THREADS"] = str(args.threads)  # before numba is imported

    from baseline_point import SETTINGS as BASE
    from baseline_point import baseline_kernels, point_noise_baseline, thickness_baseline

    from tablegen.aircraft import load_aircraft
    from tablegen.point import Directions, PointSettings, point_noise, thickness_field
    from tablegen.rotor.tpp import tpp_condition
    from tablegen.trim import trim
    from tablegen.units import KT

    ac = load_aircraft()
    rr = ac.rotor.radius
    new_s = PointSettings()
    same_s = PointSettings(**{k: getattr(BASE, k) for k in ("n_tau_thickness", "n_t_thickness", "n_tau_loading",
                                                             "n_t_loading", "n_tau_bvi", "n_t_bvi",
                                                             "n_span_thickness", "n_chord",
                                                             "thickness_quadrature")})  # fmt: skip
    ref_s = PointSettings(n_tau_thickness=256, n_span_thickness=24, n_chord=16, n_tau_loading=512, n_tau_bvi=1024)
    chk_s = replace(ref_s, method="time", n_tau_thickness=1024, n_t_thickness=1024, n_tau_loading=1024,
                    n_t_loading=1024, n_tau_bvi=2048, n_t_bvi=4096)  # fmt: skip
    conds = []
    for label, mu, a, ct in POINTS[: 1 if args.quick else len(POINTS)]:
        if mu is None:
            conds.append((label, trim(ac, 60 * KT, math.radians(-4.5), 1.225).tpp_condition()))
        else:
            conds.append((label, tpp_condition(ac, mu, math.radians(a), ct, 1.225)))
    # compile / load the numba caches of every kernel outside the timings
    few = Directions.of([0.0, 1.0], [0.0, -0.5], 20 * rr)
    for s in (new_s, same_s, ref_s, chk_s):
        point_noise(ac, conds[0][1], few, s)
    with baseline_kernels():
        point_noise_baseline(ac, conds[0][1], few, BASE)

    rows = []
    worst = {}

    def keep(key, value):
        worst[key] = max(worst.get(key, 0.0), value)

    for label, cond in conds:
        with baseline_kernels():
            b_thk, th_b = _cpu(lambda: thickness_baseline(ac, cond, None, BASE))  # noqa: B023
            b_pt, r_base = _cpu(lambda: point_noise_baseline(ac, cond, None, BASE, thickness=th_b))  # noqa: B023
            b_wake = wake_and_loads(ac, cond, BASE, baseline=True)
        n_thk, th_n = _cpu(lambda: thickness_field(ac, cond, None, new_s))  # noqa: B023
        n_pt, r_new = _cpu(lambda: point_noise(ac, cond, None, new_s, thickness=th_n))  # noqa: B023
        n_wake = wake_and_loads(ac, cond, new_s, baseline=False)
        s_thk, th_s = _cpu(lambda: thickness_field(ac, cond, None, same_s))  # noqa: B023
        s_pt, r_same = _cpu(lambda: point_noise(ac, cond, None, same_s, thickness=th_s))  # noqa: B023
        d_nb = compare(r_new, r_base)
        keep("new_vs_baseline", d_nb["levels"])
        keep("same_vs_baseline", compare(r_same, r_base)["levels"])
        row = {"label": label, "b_thk": b_thk, "b_pt": b_pt, "b_wake": b_wake, "n_thk": n_thk, "n_pt": n_pt,
               "n_wake": n_wake, "s_thk": s_thk, "s_pt": s_pt}  # fmt: skip
        line = (f"{label:30s} baseline {b_pt:5.2f} + {b_thk:5.2f}/{args.column} CPU-s (wake+loads {b_wake:4.2f})   "
                f"new {n_pt:5.2f} + {n_thk:5.2f}/{args.column} CPU-s (wake+loads {n_wake:4.2f})")  # fmt: skip
        if not args.quick:
            t_ref = time.process_time()
            r_ref = point_noise(ac, cond, None, ref_s)
            first, _ = r_ref.directions.unique()
            sub = first[::7]
            d = r_ref.directions
            chk = point_noise(ac, cond, Directions.of(d.azimuth[sub], d.elevation[sub], d.radius[sub]), chk_s,
                              miss_distance=False)  # fmt: skip
            t_ref = time.process_time() - t_ref
            d_new, d_base, d_chk = compare(r_new, r_ref), compare(r_base, r_ref), compare(r_ref, chk, sub)
            for k in d_new:
                keep(f"new_{k}", d_new[k])
                keep(f"base_{k}", d_base[k])
            keep("check", max(d_chk["levels"], d_chk["harmonics"]))
            line += (f"   vs reference: new {d_new['levels']:.3f} dB (dBA {d_new['dba']:.3f}, harmonics "
                     f"{d_new['harmonics']:.3f}), baseline {d_base['levels']:.3f} dB (dBA {d_base['dba']:.3f}, "
                     f"harmonics {d_base['harmonics']:.3f}); reference vs time-domain check "
                     f"{max(d_chk['levels'], d_chk['harmonics']):.3f} dB ({t_ref:.0f} CPU-s)")  # fmt: skip
        print(line, flush=True)
        rows.append(row)

    def mean(k):
        return float(np.mean([r[k] for r in rows]))

    col = args.column
    cpu = mean("n_pt") + mean("n_thk") / col
    base = mean("b_pt") + mean("b_thk") / col
    same = mean("s_pt") + mean("s_thk") / col

    def ref_value(key):
        return None if args.quick else round(worst[key], 3)

    out = {
        "cpu_s": round(cpu, 3),
        "baseline_cpu_s": round(base, 3),
        "speedup": round(base / cpu, 2),
        "max_abs_db_vs_reference": ref_value("new_levels"),
        "max_abs_dba_vs_reference": ref_value("new_dba"),
        "max_abs_harmonic_db_vs_reference": ref_value("new_harmonics"),
        "baseline_max_abs_db_vs_reference": ref_value("base_levels"),
        "baseline_max_abs_dba_vs_reference": ref_value("base_dba"),
        "baseline_max_abs_harmonic_db_vs_reference": ref_value("base_harmonics"),
        "reference_check_db": ref_value("check"),
        "max_abs_db": round(worst["new_vs_baseline"], 3),
        "same_settings_speedup": round(base / same, 2),
        "same_settings_max_abs_db": round(worst["same_vs_baseline"], 3),
        "point_cpu_s": round(mean("n_pt"), 3),
        "thickness_cpu_s": round(mean("n_thk"), 3),
        "wake_loads_cpu_s": round(mean("n_wake"), 3),
        "own_thickness_cpu_s": round(mean("n_pt") + mean("n_thk"), 3),
        "baseline_point_cpu_s": round(mean("b_pt"), 3),
        "baseline_thickness_cpu_s": round(mean("b_thk"), 3),
        "baseline_wake_loads_cpu_s": round(mean("b_wake"), 3),
        "baseline_own_thickness_cpu_s": round(mean("b_pt") + mean("b_thk"), 3),
        "column": col,
        "points": len(rows),
        "directions": int(r_new.directions.azimuth.size),
        "threads": args.threads,
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
