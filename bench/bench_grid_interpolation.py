"""Benchmark: interpolation error of a table grid (default: the shipped ``default`` grid) between its nodes.

For a few representative regions of the grid (docs/table-format.md, "Grid spacing and interpolation error"):

1. the grid's own nodes inside the region's (mu, alpha_TPP, C_T) box are built into a small table with the
   real builder (``tablegen.build.build_table``, local processes, one numba thread each), with the grid's
   point settings (the default: the full 5 deg sphere at 20 R) or, with ``--sphere-step``, a coarser sphere
   (the levels at the directions both spheres share are the same: every direction is computed on its own);
2. every half-way point of the region -- the midpoint of each cell edge along each axis, of each cell face
   and each cell centre, i.e. each combination of nodes and midpoints but the nodes themselves -- is
   computed directly with ``tablegen.point.table_point`` (same settings, its own thickness noise) in a
   process pool (one numba thread per process);
3. at those states the table's trilinear interpolation (``tablegen.table.open_table(...).level``) is read
   at the table's own sphere directions (so no interpolation on the sphere enters) and compared with the
   direct levels, per metric (OASPL, BVISPL, LF, dBA of the total source).

Statistics per region and metric: the largest and the 99th-percentile absolute error over the directions
within 30 dB of that point's sphere maximum of the metric ("loud", the directions an advisory is about) and
over all directions; where the largest occurs (state, kind of half-way point, direction). Limits of the
issue: 1.5 dB in BVISPL, 1 dB in OASPL (loud directions). Last line: one JSON object.

    .venv/bin/python bench/bench_grid_interpolation.py [--grid default] [--sphere-step 5] [--regions a,b]
        [--workers 2] [--list]
"""

from __future__ import annotations

import os

for _k in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_k] = "1"  # set before numba starts: this process and the pool's workers use one thread each

import argparse  # noqa: E402
import itertools  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import multiprocessing as mp  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor, as_completed  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

METRICS = ("oaspl_db", "bvispl_db", "lf_db", "oaspl_dba")
SHORT = {"oaspl_db": "oaspl", "bvispl_db": "bvispl", "lf_db": "lf", "oaspl_dba": "dba"}
LIMITS = {"oaspl_db": 1.0, "bvispl_db": 1.5}
LOUD_DB = 30.0


@dataclass(frozen=True)
class Region:
    name: str
    what: str
    mu: tuple  # inclusive box [lo, hi]; the grid's nodes inside it are used
    alpha_deg: tuple
    ct_over_nominal: tuple
    overall: bool = True  # counted in the all-regions summary (hover is a reader matter, reported alone)


REGIONS = (
    Region("bvi-60-75kt", "BVI peak, mu 0.15-0.20 (60-75 kt), alpha 0..+5 deg (0.5 deg steps)",
           (0.15, 0.20), (0.0, 5.0), (1.0, 1.0)),
    Region("bvi-40-60kt", "BVI peak at mu 0.10-0.15 (40-60 kt), alpha +4..+10 deg",
           (0.10, 0.15), (4.0, 10.0), (1.0, 1.0)),
    Region("coarse", "coarse: mu 0.30-0.40, alpha -15..-6 deg (climb, 3 deg steps)",
           (0.30, 0.40), (-15.0, -6.0), (1.0, 1.0)),
    Region("ct-axis", "C_T axis 0.6-1.6 x nominal at mu 0.15, alpha +3..+3.5 deg (BVI)",
           (0.15, 0.15), (3.0, 3.5), (0.6, 1.6)),
    Region("mu-axis", "mu axis 0.05-0.40 at alpha +1 deg (the BVI ridge of mu >= 0.25)",
           (0.05, 0.40), (1.0, 1.0), (1.0, 1.0)),
    Region("hover", "mu 0-0.05 at alpha +1 deg: hover has no harmonics on the rotor axis (-180 dB)",
           (0.0, 0.05), (1.0, 1.0), (1.0, 1.0), overall=False),
)  # fmt: skip


def _inside(axis: np.ndarray, box: tuple, tol: float) -> np.ndarray:
    return axis[(axis >= box[0] - tol) & (axis <= box[1] + tol)]


def _halfway(nodes: np.ndarray) -> list[tuple[float, bool]]:
    """Nodes and midpoints of one axis, in order: (value, is_midpoint)."""
    out = []
    for i, x in enumerate(nodes):
        out.append((float(x), False))
        if i + 1 < nodes.size:
            out.append((0.5 * (float(x) + float(nodes[i + 1])), True))
    return out


def _grid_text(name: str, mu, alpha, ct, grid, sphere_step: float | None) -> str:
    def fl(v):
        return "[" + ", ".join(repr(float(x)) for x in v) + "]"

    lines = [
        f'name = "{name}"',
        "[axes]",
        f"mu = {fl(mu)}",
        f"alpha_tpp_deg = {fl(np.degrees(alpha))}",
        f"ct = {fl(ct)}",
        "[atmosphere]",
        f"altitude_m = {grid.altitude_m!r}",
        f"isa_dt = {grid.isa_dt!r}",
    ]
    point = _point_overrides(grid, sphere_step)
    if point:
        lines.append("[point]")
        lines += [f"{k} = {v!r}" for k, v in point.items()]
    return "\n".join(lines) + "\n"


def _point_overrides(grid, sphere_step: float | None) -> dict:
    from tablegen.point import PointSettings

    s, d = grid.settings, PointSettings()
    if s.wake != d.wake:
        raise SystemExit("the grid overrides [point.wake]: not supported by this bench")
    out = {}
    for k, v in s.to_dict().items():
        if k not in ("wake", "sources") and v != d.to_dict()[k]:
            out[k] = v
    if sphere_step is not None:
        out["sphere_step_deg"] = float(sphere_step)
    return out


def _direct(task):
    """One half-way point computed directly (in a pool process): its (n_az, n_el) levels per metric."""
    key, mu, alpha, ct, settings, rho, c = task
    from tablegen.aircraft import load_aircraft
    from tablegen.point import table_point

    t0, c0 = time.perf_counter(), time.process_time()
    res = table_point(load_aircraft(), mu, alpha, ct, rho=rho, speed_of_sound=c, settings=settings, catch=True)
    lv = {m: res.grid(m).astype(np.float64) for m in METRICS} if res.ok else None
    return key, lv, res.state.reason, time.perf_counter() - t0, time.process_time() - c0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", default="default", help="grid file or shipped grid name (default: default)")
    ap.add_argument(
        "--sphere-step", type=float, default=None, help="sphere step [deg] of the check (default: the grid's, 5 deg)"
    )
    ap.add_argument("--regions", default=None, help="comma-separated region names (default: all; --list)")
    ap.add_argument("--workers", type=int, default=2, help="processes of the build and of the direct points")
    ap.add_argument("--list", action="store_true", help="list the regions and their point counts, then exit")
    ap.add_argument("--points", action="store_true", help="print every half-way point's largest errors")
    args = ap.parse_args()

    import tablegen.build as tb
    from tablegen.aircraft import DEFAULT_AIRCRAFT, load_aircraft
    from tablegen.table import LEVEL_FLOOR_DB, open_table

    load0 = os.getloadavg()[0]
    t_all = time.perf_counter()
    ac = load_aircraft()
    grid = tb.load_grid(args.grid, ac)
    regions = REGIONS if not args.regions else tuple(r for r in REGIONS if r.name in args.regions.split(","))
    ct0 = grid.nominal_ct
    plans = []
    for r in regions:
        mu = _inside(grid.mu, r.mu, 1e-9)
        al = _inside(grid.alpha_tpp, np.radians(r.alpha_deg), 1e-9)
        ct = _inside(grid.ct, tuple(x * ct0 for x in r.ct_over_nominal), 1e-9 * ct0)
        if not (mu.size and al.size and ct.size):
            raise SystemExit(f"region {r.name}: no grid node inside its box")
        pts = []
        for (m, fm), (a, fa), (k, fk) in itertools.product(_halfway(mu), _halfway(al), _halfway(ct)):
            if fm or fa or fk:
                kind = "+".join(n for n, f in (("mu", fm), ("alpha", fa), ("ct", fk)) if f)
                pts.append((m, a, k, kind))
        plans.append((r, mu, al, ct, pts))
        print(f"{r.name}: {mu.size} x {al.size} x {ct.size} nodes, {len(pts)} half-way points -- {r.what}")
    if args.list:
        return
    n_nodes = sum(p[1].size * p[2].size * p[3].size for p in plans)
    n_half = sum(len(p[4]) for p in plans)
    step = args.sphere_step if args.sphere_step is not None else grid.settings.sphere_step_deg

    with tempfile.TemporaryDirectory() as tmp:
        tables, build_s, build_cpu = {}, 0.0, 0.0
        for r, mu, al, ct, _ in plans:
            g = Path(tmp) / f"{r.name}.toml"
            g.write_text(_grid_text(r.name, mu, al, ct, grid, args.sphere_step))
            s = tb.build_table(DEFAULT_AIRCRAFT, g, Path(tmp) / f"{r.name}.h5", workers=args.workers,
                               progress=False, log=lambda m: None)  # fmt: skip
            build_s += s.wall_s
            build_cpu += s.cpu_s or 0.0
            tables[r.name] = Path(tmp) / f"{r.name}.h5"
            print(
                f"  built {r.name}: {s.points_ok} ok / {s.points_failed} failed in {s.wall_s:.0f} s, "
                f"{s.cpu_s:.0f} CPU-s",
                flush=True,
            )
        settings = tb.load_grid(g, ac).settings  # the settings of the check (the grid's, or its sphere step)
        tasks = [((r.name, n), m, a, k, settings, grid.density, grid.speed_of_sound)
                 for r, *_, pts in plans for n, (m, a, k, _) in enumerate(pts)]  # fmt: skip
        direct, reasons = {}, {}
        t0 = time.perf_counter()
        cpu_direct = 0.0
        with ProcessPoolExecutor(max_workers=args.workers, mp_context=mp.get_context("spawn")) as ex:
            for f in as_completed([ex.submit(_direct, t) for t in tasks]):
                key, lv, reason, _, cpu = f.result()
                direct[key] = lv
                if reason:
                    reasons[key] = reason
                cpu_direct += cpu
        direct_s = time.perf_counter() - t0
        print(
            f"  {len(tasks)} half-way points computed directly in {direct_s:.0f} s ({cpu_direct:.0f} CPU-s)", flush=True
        )

        result = {"grid": grid.name, "grid_shape": list(grid.shape), "grid_points": grid.n_points,
                  "sphere_step_deg": step, "loud_within_db": LOUD_DB, "regions": {},
                  "not_in_overall": [r.name for r in regions if not r.overall]}  # fmt: skip
        overall = {m: {"err": [], "err_all": [], "max": (-1.0, None)} for m in METRICS}
        print()
        print(
            f"absolute error of the interpolated table at half-way points [dB]; 'loud' = directions within "
            f"{LOUD_DB:g} dB of the point's sphere maximum of the metric; sphere step {step:g} deg"
        )
        hdr = (
            f"{'region':<13s} {'metric':<7s} {'max loud':>8s} {'p99 loud':>8s} {'max all':>8s} "
            f"{'p99 all':>8s}  largest (loud) at"
        )
        print(hdr)
        print("-" * len(hdr))
        for r, mu, al, ct, pts in plans:
            t = open_table(tables[r.name])
            az, el = np.meshgrid(t.azimuth, t.elevation, indexing="ij")
            d = t.directions(az, el)
            reg = {}
            per_point = []
            for m in METRICS:
                errs, errs_all = [], []
                best = (-1.0, None)
                for n, (pm, pa, pk, kind) in enumerate(pts):
                    lv = direct[(r.name, n)]
                    look = t.level(pm, pa, pk, d, metric=m)
                    if lv is None or not np.all(np.isfinite(look.values)):
                        continue
                    # as the reader gives them: floored at LEVEL_FLOOR_DB, the pole rows averaged over azimuth
                    v = np.maximum(lv[m], LEVEL_FLOOR_DB)
                    v[:, 0] = v[:, 0].mean()
                    v[:, -1] = v[:, -1].mean()
                    e = np.abs(look.values - v)
                    loud = v >= np.nanmax(v) - LOUD_DB
                    errs.append(e[loud])
                    errs_all.append(e.ravel())
                    i, j = np.unravel_index(np.argmax(np.where(loud, e, -1.0)), e.shape)
                    where = (float(e[i, j]), (pm, math.degrees(pa), pk / ct0, kind, math.degrees(t.azimuth[i]),
                                              math.degrees(t.elevation[j]), float(v[i, j])))  # fmt: skip
                    best = max(best, where, key=lambda x: x[0])
                    if m in LIMITS:
                        per_point.append((m, pm, math.degrees(pa), pk / ct0, kind, float(e[loud].max()),
                                          float(np.nanmax(v))))  # fmt: skip
                if not errs:
                    continue
                ea, eall = np.concatenate(errs), np.concatenate(errs_all)
                st = {"max": round(float(ea.max()), 3), "p99": round(float(np.percentile(ea, 99)), 3),
                      "max_all_dirs": round(float(eall.max()), 3),
                      "p99_all_dirs": round(float(np.percentile(eall, 99)), 3)}  # fmt: skip
                w = best[1]
                st["at"] = {"mu": round(w[0], 4), "alpha_tpp_deg": round(w[1], 3), "ct_over_nominal": round(w[2], 4),
                            "kind": w[3], "azimuth_deg": round(w[4], 1), "elevation_deg": round(w[5], 1),
                            "level_db": round(w[6], 1)}  # fmt: skip
                reg[SHORT[m]] = st
                print(f"{r.name:<13s} {SHORT[m]:<7s} {st['max']:8.2f} {st['p99']:8.2f} {st['max_all_dirs']:8.2f} "
                      f"{st['p99_all_dirs']:8.2f}  mu {w[0]:.4f} alpha {w[1]:+.2f} deg C_T {w[2]:.3f} "
                      f"({w[3]}), az {w[4]:.0f} el {w[5]:+.0f} deg, {w[6]:.1f} dB")  # fmt: skip
                if not r.overall:  # reported alone (its row above), not in the overall numbers
                    continue
                o = overall[m]
                o["err"].append(ea)
                o["err_all"].append(eall)
                o["max"] = max(o["max"], (best[0], r.name), key=lambda x: x[0])
            t.close()
            failed = sum(1 for n in range(len(pts)) if direct[(r.name, n)] is None)
            reg.update(nodes=[int(mu.size), int(al.size), int(ct.size)], halfway_points=len(pts),
                       halfway_failed=failed, what=r.what,
                       failure_reasons=sorted({v for (name, _), v in reasons.items() if name == r.name}))
            result["regions"][r.name] = reg
            if args.points:
                for m, pm, pa, pk, kind, e, mx in sorted(per_point, key=lambda x: -x[5]):
                    print(
                        f"    {SHORT[m]:<6s} mu {pm:.4f} alpha {pa:+6.2f} C_T {pk:.3f} {kind:<15s} "
                        f"max loud err {e:5.2f} dB (sphere max {mx:.1f} dB)"
                    )
        print()
        for m in METRICS:
            o = overall[m]
            if not o["err"]:
                continue
            ea, eall = np.concatenate(o["err"]), np.concatenate(o["err_all"])
            s = SHORT[m]
            result[f"max_{s}_err_db"] = round(float(ea.max()), 3)
            result[f"p99_{s}_err_db"] = round(float(np.percentile(ea, 99)), 3)
            result[f"max_{s}_err_all_dirs_db"] = round(float(eall.max()), 3)
            result[f"p99_{s}_err_all_dirs_db"] = round(float(np.percentile(eall, 99)), 3)
            result[f"max_{s}_err_region"] = o["max"][1]
            lim = LIMITS.get(m)
            verdict = "" if lim is None else (f" (limit {lim:g} dB: {'ok' if ea.max() < lim else 'EXCEEDED'})")
            print(
                f"all regions but hover {s:<7s} max loud {ea.max():.2f} dB, p99 loud {np.percentile(ea, 99):.2f} dB, "
                f"max all directions {eall.max():.2f} dB{verdict}"
            )
        result["within_limits"] = all(result.get(f"max_{SHORT[m]}_err_db", math.inf) < lim for m, lim in LIMITS.items())
        result.update(table_nodes=n_nodes, halfway_points=n_half, build_wall_s=round(build_s, 1),
                      build_cpu_s=round(build_cpu, 1), direct_wall_s=round(direct_s, 1),
                      direct_cpu_s=round(cpu_direct, 1), wall_s=round(time.perf_counter() - t_all, 1),
                      workers=args.workers,
                      load_average_before_after=[round(load0, 2), round(os.getloadavg()[0], 2)])  # fmt: skip
        print(
            f"{n_nodes} table nodes, {n_half} half-way points; {result['wall_s']:.0f} s wall; load average "
            f"before {load0:.2f}, after {os.getloadavg()[0]:.2f}"
        )
        print(json.dumps(result))


if __name__ == "__main__":
    main()
