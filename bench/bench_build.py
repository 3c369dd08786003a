"""Benchmark: the table build (tablegen build) -- seconds per grid point by stage, points per hour, the quick
grid's build time, the default grid's estimate and the Dask speed-up with 2 workers over 1.

1. Stages of the real pipeline (tablegen.build.compute_unit -> tablegen.point.table_point) at the default
   point settings (5 deg sphere, 2664 directions), one numba thread, on a few (mu, alpha_TPP) columns of the
   quick grid: the functions that table_point and compute_unit call are wrapped with time.perf_counter
   (rotor state = tpp_condition + rotor_from_condition; wake and loads = condition_loads,
   bvi_acoustic_loads, wake_report; acoustics = the FW-H rotor_noise calls of the loading and bvi sources
   and the spectra; thickness = thickness_field, once per column).
2. Cost of a column of n C_T points = thickness + n x point; the default grid's estimate is its number of
   columns x that cost / workers (ideal scaling, one core per worker).
3. The quick grid built for real with ``--workers 2`` (skip with --no-quick).
4. Dask: a small grid (4 columns of 1 point at the default settings) on a LocalCluster of 1 and of 2 worker
   processes, after a warm-up build that loads the compiled kernels in every worker (skipped when dask is
   not installed).

The machine may be shared: the load average before and after is printed. Last line: one JSON object.

    .venv/bin/python bench/bench_build.py [--columns 2] [--no-quick] [--no-dask]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from collections import defaultdict
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--columns", type=int, default=2, help="quick-grid columns timed by stage (default 2)")
    ap.add_argument("--workers", type=int, default=2, help="workers of the estimate and the quick build (2)")
    ap.add_argument("--no-quick", action="store_true", help="do not build the quick grid")
    ap.add_argument("--no-dask", action="store_true", help="skip the Dask speed-up")
    args = ap.parse_args()

    import numba

    import tablegen.build as tb
    import tablegen.point as tp
    import tablegen.work as tw  # the work units (compute_unit) live here
    from tablegen.aircraft import DEFAULT_AIRCRAFT, load_aircraft

    load0 = os.getloadavg()[0]
    numba.set_num_threads(1)
    ac = load_aircraft()
    quick = tb.load_grid("quick", ac)
    default = tb.load_grid("default", ac)

    # ---- 1. stages
    times: dict[str, float] = defaultdict(float)
    inside_thickness = [False]

    def timed(stage, fn, *, thickness=False):
        def wrapper(*a, **k):
            if inside_thickness[0] and not thickness:
                return fn(*a, **k)
            t0 = time.perf_counter()
            if thickness:
                inside_thickness[0] = True
            try:
                return fn(*a, **k)
            finally:
                inside_thickness[0] = False if thickness else inside_thickness[0]
                times[stage] += time.perf_counter() - t0

        return wrapper

    patches = [
        (tp, "tpp_condition", "rotor state"), (tp, "rotor_from_condition", "rotor state"),
        (tp, "condition_loads", "wake and loads"), (tp, "bvi_acoustic_loads", "wake and loads"),
        (tp, "wake_report", "wake and loads"), (tp, "rotor_noise", "acoustics"),
        (tp, "_amplitudes", "acoustics"), (tp, "_levels", "acoustics"), (tw, "tpp_condition", "rotor state"),
    ]  # fmt: skip
    saved = [(mod, name, getattr(mod, name)) for mod, name, _ in patches]
    saved.append((tw, "thickness_field", tw.thickness_field))
    for mod, name, stage in patches:
        setattr(mod, name, timed(stage, getattr(mod, name)))
    tw.thickness_field = timed("thickness (per column)", tw.thickness_field, thickness=True)
    small = tp.PointSettings(sphere_step_deg=30.0)
    tb.compute_unit(tb.Unit(0, 0, 0.2, 0.0, (quick.ct[1],), ac, small, quick.density, quick.speed_of_sound))  # JIT
    times.clear()
    cols = [(1, j) for j in range(quick.alpha_tpp.size)][: max(1, args.columns)]
    n_pts = 0
    t_all = time.perf_counter()
    cpu0 = time.process_time()
    for i, j in cols:
        u = tb.Unit(i, j, float(quick.mu[i]), float(quick.alpha_tpp[j]), tuple(float(c) for c in quick.ct), ac,
                    quick.settings, quick.density, quick.speed_of_sound)  # fmt: skip
        r = tb.compute_unit(u)
        n_pts += int((r["status"] == 1).sum())
    wall = time.perf_counter() - t_all
    cpu = time.process_time() - cpu0
    for mod, name, fn in saved:
        setattr(mod, name, fn)
    n_cols = len(cols)
    thick = times.pop("thickness (per column)") / n_cols
    per_point = {k: v / n_pts for k, v in times.items()}
    per_point["other"] = (wall - thick * n_cols) / n_pts - sum(per_point.values())
    point_s = sum(per_point.values())
    print(f"default point settings, 1 numba thread, {n_cols} quick-grid columns of {quick.ct.size} C_T "
          f"(mu = {quick.mu[1]:g}), {n_pts} points in {wall:.1f} s wall, {cpu:.1f} s CPU")
    for k, v in per_point.items():
        print(f"  {k:<16s} {v:7.2f} s per point")
    print(f"  {'thickness':<16s} {thick:7.2f} s per (mu, alpha_TPP) column, reused along C_T")

    def column_s(n_ct):
        return thick + n_ct * point_s

    pph_quick = 3600.0 * quick.ct.size / column_s(quick.ct.size)
    pph_default = 3600.0 * default.ct.size / column_s(default.ct.size)
    n_col_default = default.mu.size * default.alpha_tpp.size
    est_default = n_col_default * column_s(default.ct.size) / args.workers
    est_quick = quick.mu.size * quick.alpha_tpp.size * column_s(quick.ct.size) / args.workers
    print(f"points per hour per core: {pph_quick:.0f} (columns of {quick.ct.size}), {pph_default:.0f} "
          f"(columns of {default.ct.size})")
    print(f"default grid {default.shape[0]} x {default.shape[1]} x {default.shape[2]} = {default.n_points} points: "
          f"{n_col_default * column_s(default.ct.size):.0f} CPU-s, estimate {est_default / 60:.1f} min with "
          f"{args.workers} workers on {args.workers} free cores")  # fmt: skip
    print(f"quick grid estimate: {est_quick:.0f} s with {args.workers} workers")

    result = {
        "per_point_s": {k: round(v, 3) for k, v in per_point.items()},
        "point_s": round(point_s, 3),
        "thickness_per_column_s": round(thick, 3),
        "points_per_hour_per_core": round(pph_default),
        "default_grid_points": default.n_points,
        "default_grid_cpu_s": round(n_col_default * column_s(default.ct.size)),
        "default_grid_estimate_min": round(est_default / 60, 1),
        "quick_grid_estimate_s": round(est_quick),
        "workers": args.workers,
    }

    with tempfile.TemporaryDirectory() as tmp:
        # ---- 3. the quick grid, for real
        if not args.no_quick:
            s = tb.build_table(DEFAULT_AIRCRAFT, "quick", Path(tmp) / "quick.h5", workers=args.workers,
                               progress=False, log=lambda m: None)  # fmt: skip
            print(f"quick grid built with {args.workers} local processes: {s.wall_s:.0f} s wall "
                  f"(HDF5 assembly {s.assemble_s:.1f} s), {s.cpu_s:.0f} CPU-s, {s.file_bytes / 1e6:.1f} MB, "
                  f"{s.points_ok} ok / {s.points_failed} failed")
            result.update(quick_grid_s=round(s.wall_s, 1), quick_grid_cpu_s=round(s.cpu_s, 1),
                          quick_assemble_s=round(s.assemble_s, 2),
                          quick_grid_mb=round(s.file_bytes / 1e6, 1),
                          mb_per_point=round(s.file_bytes / 1e6 / quick.n_points, 3),
                          bytes_per_point=round(s.file_bytes / quick.n_points))
            result["default_grid_mb_estimate"] = round(result["mb_per_point"] * default.n_points)
            asm = s.assemble_s / quick.n_points * default.n_points
            result["default_grid_estimate_with_assembly_min"] = round((est_default + asm) / 60, 1)
            print(f"default grid: HDF5 assembly about {asm:.0f} s (scaled from the quick grid's), "
                  f"{result['default_grid_mb_estimate']} MB; estimate with assembly {(est_default + asm) / 60:.1f} min")
        # ---- 4. Dask, 1 vs 2 workers
        if not args.no_dask:
            try:
                from dask.distributed import LocalCluster
            except ImportError:
                print("dask.distributed not installed (extra 'cluster'): Dask speed-up skipped")
            else:
                warm = Path(tmp) / "warm.toml"
                warm.write_text('name = "warm"\n[axes]\nmu = [0.1]\nalpha_tpp_deg = [0.0, 4.0]\nct = [0.004]\n'
                                '[point]\nsphere_step_deg = 30\n')  # fmt: skip
                g = Path(tmp) / "dask.toml"
                g.write_text('name = "dask-bench"\n[axes]\nmu = [0.1, 0.2]\nalpha_tpp_deg = [0.0, 4.0]\n'
                             'ct_over_nominal = [1.0]\n')  # default settings: 4 units of about 8 s  # fmt: skip
                walls, conc = {}, {}
                for n in (1, 2):
                    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None) as lc:
                        # load the compiled kernels in every worker first (numba cache), then time
                        tb.build_table(DEFAULT_AIRCRAFT, warm, Path(tmp) / f"warm{n}.h5",
                                       scheduler=lc.scheduler_address, progress=False, log=lambda m: None)  # fmt: skip
                        s = tb.build_table(DEFAULT_AIRCRAFT, g, Path(tmp) / f"dask{n}.h5",
                                           scheduler=lc.scheduler_address, progress=False, log=lambda m: None)
                    walls[n] = s.wall_s
                    conc[n] = s.unit_wall_s / max(s.wall_s - s.assemble_s, 1e-9)
                    print(f"dask LocalCluster, {n} worker(s): {s.wall_s:.1f} s for {s.points_ok} points "
                          f"(5 deg sphere, 4 columns); {s.cpu_s:.1f} CPU-s; units running at once on average "
                          f"{conc[n]:.2f}")
                result.update(dask_1_worker_s=round(walls[1], 1), dask_2_workers_s=round(walls[2], 1),
                              dask_concurrency_1_2=[round(conc[1], 2), round(conc[2], 2)],
                              dask_speedup_2_vs_1=round(walls[1] / walls[2], 2))  # fmt: skip
                print(f"dask speed-up 2 workers vs 1: {walls[1] / walls[2]:.2f} x")
    result["load_average_before_after"] = [round(load0, 2), round(os.getloadavg()[0], 2)]
    result["cores"] = os.cpu_count()
    print(f"load average before {load0:.2f}, after {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores)")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
