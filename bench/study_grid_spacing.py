"""Study: how fine the table grid must be, per axis and interpolant (docs/table-format.md, "Grid spacing and
interpolation error").

1-D sweeps at fine steps along one axis (mu, alpha_TPP or C_T) with the two others fixed, through the BVI
heart (mu 0.10-0.20, alpha_TPP +1..+6 deg, C_T 0.9-1.1 x nominal) and elsewhere, each point computed with
``tablegen.point.table_point`` at the default point settings on a fixed sample of the table's 5 deg sphere
directions (every direction is computed on its own, so a subset gives the same levels as the whole sphere;
the sample is uniform over the sphere, like the random directions of the check). Along C_T the thickness
noise is computed once per sweep (at nominal C_T) and reused, as the build does per column.

For each candidate spacing h (a multiple of the sweep's step) and every offset of the nodes on the fine
lattice, the levels between the nodes are interpolated from the nodes and compared with the computed ones;
interpolants: ``linear`` (the reader today, in dB), ``cr`` (cubic Hermite with three-point slopes,
Catmull-Rom on non-uniform nodes: linear in the data, 4 nodes) and ``pchip`` (monotone cubic, Fritsch-Carlson:
4 nodes, data-dependent). Errors are counted over the loud directions (BVISPL >= 80 dB, OASPL >= 85 dB at
r_ref, by the computed level), per band of the swept axis. The sphere part (bilinear between the 5 deg
directions) is measured by ``--sphere``: at a few states, the full 5 deg sphere against random directions.

Results are cached (``--cache``, one .npz per sweep) so that the analysis can be rerun without computing.

    .venv/bin/python bench/study_grid_spacing.py --compute [--sweeps mu_a3,ct_m15_a3] [--workers 2]
    .venv/bin/python bench/study_grid_spacing.py --analyse [--json]
    .venv/bin/python bench/study_grid_spacing.py --sphere
    .venv/bin/python bench/study_grid_spacing.py --thickness-reuse
    .venv/bin/python bench/study_grid_spacing.py --list
"""

from __future__ import annotations

import os

for _k in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_k] = "1"  # set before numba starts: this process and the pool's workers use one thread each

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import multiprocessing as mp  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor, as_completed  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

METRICS = ("bvispl_db", "oaspl_db")
SHORT = {"bvispl_db": "bvispl", "oaspl_db": "oaspl"}
LOUD = {"bvispl_db": 80.0, "oaspl_db": 85.0}  # loud directions [dB at r_ref], as the issue counts them
N_DIRECTIONS = 192
STEP_DEG = 5.0
DEFAULT_CACHE = Path("out") / "study_grid_spacing"


@dataclass(frozen=True)
class Sweep:
    name: str
    axis: str  # "mu", "alpha" (deg) or "ct" (x nominal)
    mu: float
    alpha_deg: float
    ct_ratio: float
    lo: float
    hi: float
    n: int  # fine samples from lo to hi (uniform; geometric for ct)
    spacings: tuple  # candidate spacings (multiples of the fine step)
    shear: bool = False  # alpha_deg is the offset from the zero-inflow angle alpha0(mu, C_T) (alpha0_deg)

    def values(self) -> np.ndarray:
        if self.axis == "ct":
            return np.geomspace(self.lo, self.hi, self.n)
        return np.linspace(self.lo, self.hi, self.n)

    def states(self) -> list[tuple[float, float, float]]:
        out = []
        for v in self.values():
            m, a, c = self.mu, self.alpha_deg, self.ct_ratio
            if self.axis == "mu":
                m = v
            elif self.axis == "alpha":
                a = v
            else:
                c = v
            if self.shear:
                a = alpha0_deg(m, c) + self.alpha_deg
            out.append((float(m), float(a), float(c)))
        return out


NOMINAL_CT = 0.003318375721115506  # the default aircraft's nominal C_T at ISA sea level (tablegen.build.nominal_ct)


def alpha0_deg(mu: float, ct_over_nominal: float) -> float:
    """TPP angle of zero inflow through the TPP (momentum theory, lambda_i = C_T / (2 mu)): atan(C_T / (2 mu^2)),
    where the wake stays in the rotor plane and the BVI is strongest [deg]."""
    return math.degrees(math.atan(ct_over_nominal * NOMINAL_CT / (2.0 * mu * mu)))


MU_H = (0.005, 0.0075, 0.01, 0.0125, 0.015, 0.02, 0.025, 0.05)
AL_H = (0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0)
SWEEPS = (
    Sweep("mu_a3", "mu", 0, 3.0, 1.0, 0.05, 0.40, 141, MU_H),
    Sweep("mu_a1", "mu", 0, 1.0, 1.0, 0.05, 0.40, 141, MU_H),
    Sweep("mu_a5", "mu", 0, 5.0, 1.0, 0.05, 0.40, 141, MU_H),
    Sweep("mu_a3_ct12", "mu", 0, 3.0, 1.2, 0.05, 0.40, 141, MU_H),
    Sweep("mu_am4", "mu", 0, -4.0, 1.0, 0.05, 0.40, 71, MU_H[1:]),
    Sweep("mu_a9", "mu", 0, 9.0, 1.0, 0.05, 0.40, 71, MU_H[1:]),
    Sweep("al_m15", "alpha", 0.15, 0, 1.0, -15.0, 15.0, 121, AL_H),
    Sweep("al_m30", "alpha", 0.30, 0, 1.0, -15.0, 15.0, 121, AL_H),
    Sweep("al_m10", "alpha", 0.10, 0, 1.0, -4.0, 15.0, 77, AL_H),
    Sweep("al_m125", "alpha", 0.125, 0, 1.0, -4.0, 15.0, 77, AL_H),
    Sweep("al_m20", "alpha", 0.20, 0, 1.0, -4.0, 15.0, 77, AL_H),
    # C_T: 41 geometric steps over 0.6..1.6 (ratio 1.0248 a step); spacings in steps: ratio 1.05 .. 1.63
    Sweep("ct_m15_a3", "ct", 0.15, 3.0, 0, 0.6, 1.6, 41, (2, 3, 4, 5, 8, 10, 20)),
    Sweep("ct_m125_a5", "ct", 0.125, 5.0, 0, 0.6, 1.6, 41, (2, 3, 4, 5, 8, 10, 20)),
    Sweep("ct_m20_a2", "ct", 0.20, 2.0, 0, 0.6, 1.6, 41, (2, 3, 4, 5, 8, 10, 20)),
    Sweep("ct_m10_a8", "ct", 0.10, 8.0, 0, 0.6, 1.6, 41, (2, 3, 4, 5, 8, 10, 20)),
    Sweep("ct_m30_a0", "ct", 0.30, 0.0, 0, 0.6, 1.6, 41, (2, 3, 4, 5, 8, 10, 20)),
    Sweep("ct_m15_am3", "ct", 0.15, -3.0, 0, 0.6, 1.6, 41, (2, 3, 4, 5, 8, 10, 20)),
    # along the BVI ridge: alpha = alpha0(mu, C_T) + offset
    Sweep("mus_d0", "mu", 0, 0.0, 1.0, 0.09, 0.30, 85, MU_H, True),
    Sweep("mus_d1", "mu", 0, 1.0, 1.0, 0.09, 0.30, 85, MU_H, True),
    Sweep("cts_m15_d0", "ct", 0.15, 0.0, 0, 0.6, 1.6, 41, (2, 3, 4, 5, 8, 10, 20), True),
    Sweep("cts_m20_d0", "ct", 0.20, 0.0, 0, 0.6, 1.6, 41, (2, 3, 4, 5, 8, 10, 20), True),
    Sweep("cts_m125_dm1", "ct", 0.125, -1.0, 0, 0.6, 1.6, 41, (2, 3, 4, 5, 8, 10, 20), True),
)  # fmt: skip
BANDS = {
    "mu": ((0.05, 0.10), (0.10, 0.15), (0.15, 0.20), (0.20, 0.25), (0.25, 0.30), (0.30, 0.40)),
    "alpha": ((-15.0, -5.0), (-5.0, 0.0), (0.0, 5.0), (5.0, 10.0), (10.0, 15.0)),
    "ct": ((0.6, 1.6),),
}


def sample_directions(n: int = N_DIRECTIONS, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """n distinct nodes of the 5 deg table sphere drawn uniformly over the sphere (probability ~ cos el)."""
    az = np.radians(np.arange(0.0, 360.0, STEP_DEG))
    el = np.radians(np.arange(-90.0 + STEP_DEG, 90.0, STEP_DEG))  # poles left out (single points)
    A, E = np.meshgrid(az, el, indexing="ij")
    w = np.cos(E).ravel()
    pick = np.random.default_rng(seed).choice(A.size, size=n, replace=False, p=w / w.sum())
    return A.ravel()[pick], E.ravel()[pick]


# ------------------------------------------------------------------------------------------ computing
_CTX = {}


def _init():
    from tablegen.aircraft import load_aircraft
    from tablegen.build import load_grid

    ac = load_aircraft()
    _CTX["ac"] = ac
    _CTX["grid"] = load_grid("default", ac)


def _task(job):
    """A chunk of one sweep's states (same mu and alpha along C_T: thickness once, at nominal C_T)."""
    from tablegen.point import Directions, PointSettings, table_point, thickness_field
    from tablegen.rotor.tpp import tpp_condition

    name, states, az, el, share_thickness, i0 = job
    ac, g = _CTX["ac"], _CTX["grid"]
    ct0 = g.nominal_ct
    s = PointSettings()
    d = Directions.of(az, el, s.reference_radius_r * ac.rotor.radius)
    c0 = time.process_time()
    thick = None
    if share_thickness:
        m, a, _ = states[0]
        thick = thickness_field(ac, tpp_condition(ac, m, math.radians(a), ct0, g.density), d, s, g.speed_of_sound)
    out = []
    for m, a, c in states:
        r = table_point(ac, m, math.radians(a), c * ct0, rho=g.density, speed_of_sound=g.speed_of_sound,
                        settings=s, directions=d, thickness=thick, catch=True)  # fmt: skip
        out.append({k: np.asarray(getattr(r.levels["total"], k), float) for k in METRICS})
    return name, states, out, time.process_time() - c0, i0


def compute(sweeps, cache: Path, workers: int) -> None:
    cache.mkdir(parents=True, exist_ok=True)
    az, el = sample_directions()
    jobs, res = [], {}
    for sw in sweeps:
        if (cache / f"{sw.name}.npz").exists():
            print(f"{sw.name}: cached")
            continue
        st = sw.states()
        chunk = 8
        for i in range(0, len(st), chunk):
            part = cache / f"{sw.name}.part{i:04d}.npz"  # a chunk done by an interrupted run
            if part.exists():
                z = np.load(part)
                res.setdefault(sw.name, []).extend(
                    (tuple(map(float, z["states"][q])), {k: z[k][q] for k in METRICS}) for q in range(len(z["states"])))
                continue
            jobs.append((sw.name, st[i:i + chunk], az, el, sw.axis == "ct" and not sw.shear, i))
    t0, cpu = time.perf_counter(), 0.0
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"), initializer=_init) as ex:
        futs = [ex.submit(_task, j) for j in jobs]
        done = 0
        for f in as_completed(futs):
            name, states, out, c, i0 = f.result()
            np.savez(cache / f"{name}.part{i0:04d}.npz", states=np.array(states),
                     **{k: np.array([o[k] for o in out]) for k in METRICS})  # fmt: skip
            cpu += c
            done += 1
            res.setdefault(name, []).extend(zip(states, out, strict=True))
            sw = next(s for s in sweeps if s.name == name)
            if len(res[name]) == sw.n:
                rows = sorted(res[name], key=lambda x: x[0])
                np.savez(cache / f"{name}.npz", states=np.array([r[0] for r in rows]), az=az, el=el,
                         **{k: np.array([r[1][k] for r in rows]) for k in METRICS})  # fmt: skip
                for part in cache.glob(f"{name}.part*.npz"):
                    part.unlink()
                print(f"{name}: {sw.n} points saved ({time.perf_counter() - t0:.0f} s, {cpu:.0f} CPU-s so far)",
                      flush=True)  # fmt: skip


# ------------------------------------------------------------------------------------------ interpolants
def _slopes3(x, y):
    """Three-point (non-uniform) slopes at the nodes; one-sided secants at the ends. y: (n, ...)."""
    h = np.diff(x)
    d = np.diff(y, axis=0) / h.reshape(-1, *([1] * (y.ndim - 1)))
    m = np.empty_like(y)
    hl, hr = h[:-1].reshape(-1, *([1] * (y.ndim - 1))), h[1:].reshape(-1, *([1] * (y.ndim - 1)))
    m[1:-1] = (hr * d[:-1] + hl * d[1:]) / (hl + hr)
    m[0], m[-1] = d[0], d[-1]
    return m, d


def _pchip_slopes(x, y):
    """Fritsch-Carlson monotone slopes (as scipy's PchipInterpolator, one-sided three-point ends)."""
    from scipy.interpolate import PchipInterpolator

    return PchipInterpolator(x, y, axis=0).derivative()(x)


def interpolate(x, y, xq, kind: str):
    """Interpolate nodes (x: (n,), y: (n, ...)) at xq (all inside [x0, x_-1])."""
    i = np.clip(np.searchsorted(x, xq, side="right") - 1, 0, x.size - 2)
    h = x[i + 1] - x[i]
    t = ((xq - x[i]) / h).reshape(-1, *([1] * (y.ndim - 1)))
    y0, y1 = y[i], y[i + 1]
    if kind == "linear":
        return y0 + t * (y1 - y0)
    m = _slopes3(x, y)[0] if kind == "cr" else _pchip_slopes(x, y)
    hh = h.reshape(-1, *([1] * (y.ndim - 1)))
    h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
    return h00 * y0 + h10 * hh * m[i] + h01 * y1 + h11 * hh * m[i + 1]


def spacing_errors(x, y, step_idx: int, kind: str):
    """Errors at the fine samples between nodes every step_idx samples, over every offset: (idx, err)."""
    n = x.size
    idx_all, err_all = [], []
    for off in range(step_idx):
        nodes = np.arange(off, n, step_idx)
        if nodes.size < 2:
            continue
        q = np.setdiff1d(np.arange(nodes[0], nodes[-1] + 1), nodes)
        if not q.size:
            continue
        yi = interpolate(x[nodes], y[nodes], x[q], kind)
        idx_all.append(q)
        err_all.append(np.abs(yi - y[q]))
    return np.concatenate(idx_all), np.concatenate(err_all)


def analyse(cache: Path, sweeps, as_json: bool) -> dict:
    out = {}
    for sw in sweeps:
        f = cache / f"{sw.name}.npz"
        if not f.exists():
            continue
        z = np.load(f)
        st = z["states"]
        col = {"mu": 0, "alpha": 1, "ct": 2}[sw.axis]
        x = st[:, col] if sw.axis != "ct" else np.log(st[:, 2])
        xs = st[:, col]
        fine = xs[1] - xs[0] if sw.axis != "ct" else float(np.exp(x[1] - x[0]))
        rows = []
        for h in sw.spacings:
            k = round(h / (xs[1] - xs[0])) if sw.axis != "ct" else int(h)
            if k < 2:
                continue
            label = f"{h:g}" if sw.axis != "ct" else f"ratio {fine ** k:.3f}"
            for kind in ("linear", "cr", "pchip"):
                row = {"spacing": label, "interp": kind}
                for m in METRICS:
                    y = np.maximum(z[m], 0.0)
                    ok = np.all(np.isfinite(y), axis=1)
                    if not ok.all():
                        y = np.where(np.isfinite(y), y, 0.0)
                    q, e = spacing_errors(x, y, k, kind)
                    loud = (y[q] >= LOUD[m]) & ok[q][:, None]
                    for lo, hi in BANDS[sw.axis]:
                        band = ((xs[q] >= lo - 1e-9) & (xs[q] <= hi + 1e-9))[:, None] & loud
                        if band.sum() == 0:
                            continue
                        eb = e[band]
                        row[f"{SHORT[m]} {lo:g}-{hi:g}"] = (round(float(np.percentile(eb, 99)), 2),
                                                            round(float(eb.max()), 2))  # fmt: skip
                    ea = e[loud]
                    if ea.size:
                        row[SHORT[m]] = (round(float(np.percentile(ea, 99)), 2), round(float(ea.max()), 2))
                rows.append(row)
        at = "alpha0 +" if sw.shear else "alpha"
        out[sw.name] = {"sweep": f"{sw.axis} {sw.lo:g}..{sw.hi:g} ({sw.n} samples) at mu {sw.mu:g} {at} "
                                 f"{sw.alpha_deg:g} C_T {sw.ct_ratio:g}", "rows": rows}  # fmt: skip
        if not as_json:
            print(f"\n{sw.name}: {out[sw.name]['sweep']}   [p99 / max over loud directions, dB]")
            keys = [k for k in rows[0] if k not in ("spacing", "interp")] if rows else []
            print(f"  {'spacing':<12s} {'interp':<7s} " + " ".join(f"{k:>18s}" for k in keys))
            for r in rows:
                print(f"  {r['spacing']:<12s} {r['interp']:<7s} "
                      + " ".join(f"{r[k][0]:8.2f} /{r[k][1]:6.2f}  " if k in r else f"{'-':>18s}" for k in keys))
    if as_json:
        print(json.dumps(out))
    return out


def sphere_check(states, n_random: int, workers: int) -> dict:
    """Bilinear interpolation between the 5 deg sphere directions against random directions, per state."""
    jobs = [(m, a, c, n_random, i) for i, (m, a, c) in enumerate(states)]
    errs = {m: [] for m in METRICS}
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"), initializer=_init) as ex:
        for f in as_completed([ex.submit(_sphere_task, j) for j in jobs]):
            st, e = f.result()
            for m in METRICS:
                errs[m].append(e[m])
                print(f"  state mu {st[0]:.3f} alpha {st[1]:+.1f} C_T {st[2]:.2f}: {SHORT[m]} p99 "
                      f"{np.percentile(e[m], 99) if e[m].size else 0:.2f} max {e[m].max() if e[m].size else 0:.2f}"
                      f" dB ({e[m].size} loud)", flush=True)  # fmt: skip
    res = {}
    for m in METRICS:
        ea = np.concatenate(errs[m])
        res[SHORT[m]] = (round(float(np.percentile(ea, 99)), 2), round(float(ea.max()), 2), int(ea.size))
    print("sphere (bilinear, 5 deg) p99 / max / n loud:", json.dumps(res))
    return res


def _sphere_task(job):
    from tablegen.point import Directions, PointSettings, table_point

    m, a, c, n, seed = job
    ac, g = _CTX["ac"], _CTX["grid"]
    s = PointSettings()
    rr = s.reference_radius_r * ac.rotor.radius
    rng = np.random.default_rng(1000 + seed)
    az = rng.uniform(0, 2 * math.pi, n)
    el = np.arcsin(rng.uniform(-1, 1, n))
    kw = dict(rho=g.density, speed_of_sound=g.speed_of_sound, settings=s, catch=True)
    full = table_point(ac, m, math.radians(a), c * g.nominal_ct, **kw)
    rnd = table_point(ac, m, math.radians(a), c * g.nominal_ct, directions=Directions.of(az, el, rr), **kw)
    step = math.radians(s.sphere_step_deg)
    n_az = round(2 * math.pi / step)
    ia = np.floor(az / step).astype(int) % n_az
    ta = az / step - np.floor(az / step)
    ie = np.clip(np.floor((el + 0.5 * math.pi) / step).astype(int), 0, round(math.pi / step) - 1)
    te = (el + 0.5 * math.pi) / step - ie
    e = {}
    for k in METRICS:
        G = np.maximum(full.grid(k), 0.0)
        G[:, 0], G[:, -1] = G[:, 0].mean(), G[:, -1].mean()
        ia1 = (ia + 1) % n_az
        v = ((1 - ta) * (1 - te) * G[ia, ie] + ta * (1 - te) * G[ia1, ie] + (1 - ta) * te * G[ia, ie + 1]
             + ta * te * G[ia1, ie + 1])  # fmt: skip
        d = np.maximum(np.asarray(getattr(rnd.levels["total"], k)), 0.0)
        loud = d >= LOUD[k]
        e[k] = np.abs(v - d)[loud]
    return (m, a, c), e


REUSE_CASES = ((0.10, -1.0), (0.125, -1.0), (0.15, -1.0), (0.20, 0.0), (0.09, -3.0))  # (mu, offset from alpha0)


def thickness_reuse(cases=REUSE_CASES) -> dict:
    """Along a column (mu, offset) of the ridge-aligned grid alpha_TPP moves with C_T; the error of reusing the
    thickness noise of the column's middle C_T (1.0 x nominal) at C_T 0.6 and 1.6 x nominal, against the
    point's own thickness, over the loud directions of the sample (one process)."""
    from dataclasses import replace

    from tablegen.point import Directions, PointSettings, table_point, thickness_field
    from tablegen.rotor.tpp import tpp_condition

    _init()
    ac, g = _CTX["ac"], _CTX["grid"]
    s = PointSettings()
    az, el = sample_directions()
    d = Directions.of(az, el, s.reference_radius_r * ac.rotor.radius)
    worst = {m: 0.0 for m in METRICS}
    for mu, off in cases:
        a_mid = math.radians(alpha0_deg(mu, 1.0) + off)
        th = thickness_field(ac, tpp_condition(ac, mu, a_mid, g.nominal_ct, g.density), d, s, g.speed_of_sound)
        for c in (0.6, 1.6):
            a = math.radians(alpha0_deg(mu, c) + off)
            kw = dict(rho=g.density, speed_of_sound=g.speed_of_sound, settings=s, directions=d)
            own = table_point(ac, mu, a, c * g.nominal_ct, **kw)
            reu = table_point(ac, mu, a, c * g.nominal_ct, thickness=replace(th, alpha_tpp=a), **kw)
            line = []
            for m in METRICS:
                v0, v1 = (np.asarray(getattr(r.levels["total"], m)) for r in (own, reu))
                loud = v0 >= LOUD[m]
                e = float(np.abs(v1 - v0)[loud].max()) if loud.any() else 0.0
                worst[m] = max(worst[m], e)
                line.append(f"{SHORT[m]} {e:.3f}")
            print(f"  mu {mu:.3f} offset {off:+.1f}: C_T {c:.1f} x nominal, alpha {math.degrees(a):.2f} deg (thickness "
                  f"at {math.degrees(a_mid):.2f}): largest loud difference " + ", ".join(line) + " dB", flush=True)
    print("thickness reuse along a ridge-aligned column, largest loud difference [dB]:", json.dumps(worst))
    return worst


SPHERE_STATES = ((0.13, 2.7, 1.04), (0.15, 3.0, 1.0), (0.12, 5.0, 1.0), (0.18, 2.0, 0.95), (0.20, 1.5, 1.1),
                 (0.10, 8.0, 1.0), (0.25, 1.0, 1.0), (0.35, -3.0, 1.2))  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--compute", action="store_true", help="compute the sweeps not cached yet")
    ap.add_argument("--analyse", action="store_true", help="errors by spacing and interpolant from the cache")
    ap.add_argument("--sphere", action="store_true", help="the sphere's bilinear interpolation error")
    ap.add_argument("--thickness-reuse", action="store_true",
                    help="error of reusing a column's thickness along C_T on the ridge-aligned grid")
    ap.add_argument("--sweeps", default=None, help="comma-separated sweep names (default: all; --list)")
    ap.add_argument("--cache", type=Path, default=DEFAULT_CACHE, help=f"cache folder (default {DEFAULT_CACHE})")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--list", action="store_true")
    args = ap.parse_args()
    by_name = {s.name: s for s in SWEEPS}
    sweeps = SWEEPS if not args.sweeps else tuple(by_name[n] for n in args.sweeps.split(",") if n in by_name)
    if args.list:
        for s in sweeps:
            print(f"{s.name:<12s} {s.axis:<5s} {s.lo:g}..{s.hi:g} n {s.n} at mu {s.mu:g} alpha {s.alpha_deg:g} "
                  f"C_T {s.ct_ratio:g}")  # fmt: skip
        return
    if args.compute:
        compute(sweeps, args.cache, args.workers)
    if args.sphere:
        sphere_check(SPHERE_STATES, 400, args.workers)
    if args.thickness_reuse:
        thickness_reuse()
    if args.analyse or not (args.compute or args.sphere or args.thickness_reuse):
        analyse(args.cache, sweeps, args.json)


if __name__ == "__main__":
    main()
