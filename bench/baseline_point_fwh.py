"""FROZEN BASELINE of the table point's Farassat 1A kernel (time domain), for bench/bench_point.py only.

A verbatim copy of ``tablegen/acoustics/fwh.py`` at commit 7ffb245 (the kernel the table point used before
the frequency-domain path of issue 16): source-time-dominant Formulation 1A, cubic interpolation onto the
observer grid. Only the public name changed: ``radiate`` -> ``radiate_baseline_point``. The package never
imports it; do not edit it. ``bench/baseline_point.py`` swaps it in for ``tablegen.acoustics.noise.radiate``
to run the point as it was. The physics and the algorithm are documented in ``tablegen/acoustics/fwh.py``.
"""

from __future__ import annotations

import math

import numpy as np

from tablegen.errors import InputRangeError

try:  # optional compiled kernel (extra "fast")
    import numba
    from numba import prange

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised when numba is absent
    numba = None
    prange = range
    HAVE_NUMBA = False

__all__ = ["HAVE_NUMBA", "radiate_baseline_point"]

_FOUR_PI = 4.0 * np.pi


# --------------------------------------------------------------------------------------------------
# integrand (shared formulas, written once for the numpy path; the numba kernel repeats them inline)
# --------------------------------------------------------------------------------------------------
def _integrand_numpy(tau, y, v, a, q, qd, f, fd, xo, vo, c, split):
    """Reception times and 1A integrand terms; arrays (n_o, n_p, n_tau)."""
    d = xo[:, None, None, :] + vo[:, None, None, :] * tau[None, None, :, None] - y[None]
    b = np.einsum("opki,oi->opk", d, vo)
    d2 = np.einsum("opki,opki->opk", d, d)
    aa = c * c - np.einsum("oi,oi->o", vo, vo)[:, None, None]
    s = np.sqrt(b * b + aa * d2)
    bpos = b >= 0.0
    tt = np.where(bpos, (b + s) / aa, d2 / np.where(bpos, 1.0, s - b))
    rv = d + vo[:, None, None, :] * tt[..., None]
    r = c * tt
    rh = rv / r[..., None]
    m = v / c
    mr = np.einsum("opki,pki->opk", rh, m)
    om = 1.0 - mr
    mdr = np.einsum("opki,pki->opk", rh, a) / c
    m2 = np.einsum("pki,pki->pk", m, m)[None]
    terms = np.zeros((3, *r.shape))
    if q is not None:
        terms[0] += qd[None] / (r * om**2)
        terms[1] += q[None] * mdr / (r * om**3)
        terms[2] += q[None] * c * (mr - m2) / (r * r * om**3)
    if f is not None:
        fr = np.einsum("opki,pki->opk", rh, f)
        fm = np.einsum("pki,pki->pk", f, m)[None]
        fdr = np.einsum("opki,pki->opk", rh, fd)
        terms[0] += fdr / (c * r * om**2)
        terms[1] += fr * mdr / (c * r * om**3)
        terms[2] += (fr - fm) / (r * r * om**2) + fr * (mr - m2) / (r * r * om**3)
    terms /= _FOUR_PI
    if not split:
        terms = terms.sum(axis=0, keepdims=True)
    return tau[None, None, :] + tt, terms, mr.max(axis=(1, 2))


def _lagrange4(t, t0, t1, t2, t3, f0, f1, f2, f3):
    l0 = (t - t1) * (t - t2) * (t - t3) / ((t0 - t1) * (t0 - t2) * (t0 - t3))
    l1 = (t - t0) * (t - t2) * (t - t3) / ((t1 - t0) * (t1 - t2) * (t1 - t3))
    l2 = (t - t0) * (t - t1) * (t - t3) / ((t2 - t0) * (t2 - t1) * (t2 - t3))
    l3 = (t - t0) * (t - t1) * (t - t2) / ((t3 - t0) * (t3 - t1) * (t3 - t2))
    return l0 * f0 + l1 * f1 + l2 * f2 + l3 * f3


def _numpy_path(tau, y, v, a, q, qd, f, fd, xo, vo, c, period, t_start, dt, n_t, split, chunk=3_000_000):
    n_o, n_p, n_k = xo.shape[0], y.shape[0], tau.size
    n_out = 3 if split else 1
    out = np.zeros((n_out, n_o, n_t))
    mr_max = np.full(n_o, -np.inf)
    per_obs = max(1, int(chunk // max(1, n_p * max(n_k, n_t))))
    for o0 in range(0, n_o, per_obs):
        sl = slice(o0, min(n_o, o0 + per_obs))
        tr, terms, mrm = _integrand_numpy(tau, y, v, a, q, qd, f, fd, xo[sl], vo[sl], c, split)
        mr_max[sl] = mrm
        no = tr.shape[0]
        if period is not None:
            # wrap: [t_{N-1} - P, t_0 .. t_{N-1}, t_0 + P, t_1 + P]
            tb = np.concatenate([tr[..., -1:] - period, tr, tr[..., :2] + period], axis=-1)
            fb = np.concatenate([terms[..., -1:], terms, terms[..., :2]], axis=-1)
            j0 = np.ceil(tr[..., 0] / dt)  # (no, np)
            tg = (j0[..., None] + np.arange(n_t)) * dt  # (no, np, n_t)
            jout = (j0[..., None].astype(np.int64) + np.arange(n_t)) % n_t
        else:
            tb, fb = tr, terms
            tg = t_start[sl][:, None, None] + dt * np.arange(n_t)[None, None, :] + np.zeros((no, n_p, 1))
            jout = None
        nb = tb.shape[-1]
        # row-wise searchsorted through offsets (rows are monotone: subsonic sources)
        base = tb[..., :1]
        span = (tb[..., -1:] - base).max() * 2.0 + 1.0
        offs = np.arange(no * n_p).reshape(no, n_p, 1) * span
        flat_b = ((tb - base) + offs).ravel()
        flat_g = ((tg - base) + offs).ravel()
        k = np.searchsorted(flat_b, flat_g, side="right") - 1
        k = k.reshape(no, n_p, n_t) - (np.arange(no * n_p) * nb).reshape(no, n_p, 1)
        k = np.clip(k, 1, nb - 3)
        g = [np.take_along_axis(tb, k + i, axis=-1) for i in (-1, 0, 1, 2)]
        for m in range(n_out):
            fm = fb[m]
            h = [np.take_along_axis(fm, k + i, axis=-1) for i in (-1, 0, 1, 2)]
            val = _lagrange4(tg, *g, *h)
            if jout is None:
                out[m, sl] += val.sum(axis=1)
            else:
                acc = np.zeros((no, n_t))
                rows = np.repeat(np.arange(no)[:, None, None], n_p, 1)
                np.add.at(acc, (np.broadcast_to(rows, jout.shape), jout), val)
                out[m, sl] += acc
    return out, mr_max


# --------------------------------------------------------------------------------------------------
# compiled kernel
# --------------------------------------------------------------------------------------------------
# Packed source arrays, one (n_fields, n_tau) block per source point so that a point's data stay in cache
# while a block of observers is evaluated against it (structure of arrays: contiguous over τ).
_G_Y, _G_M, _G_MD, _G_MSQ, _N_GEO = 0, 3, 6, 9, 10  # y [m], M = v/c, Ṁ = a/c [1/s], M² (geo)
_N_THK = 2  # Q̇/4π, Q/4π
_N_LD = 7  # F/(4πc) (3), Ḟ/(4πc) (3), F·M/(4πc)
_OBS_BLOCK = 8  # observers evaluated per source point while its data are hot


def _geometry_py(k, tau, g, x0, x1, x2, w0, w1, w2, aa, c, cinv):
    """Retarded-time geometry of sample k with one division and one square root (no branches).

    Same quantities as :func:`_integrand_numpy`, rewritten with reciprocals (re-derived here): with
    T = N/D the cancellation-free root (module docstring) and r = c T, 1 − M_r = Z/(c N) where
    Z = (c − V_o·M) N − (D·M) D_en (D_en the denominator D), so that one reciprocal v = 1/(N D_en Z) gives
    1/(N D_en) = Z v, T = N²/(N D_en), 1/T = D_en²/(N D_en) and 1/(1 − M_r) = c N² D_en v.
    Returns T, r̂ (3), M_r, 1/(1 − M_r), Ṁ_r, A = 1/(r (1 − M_r)²), c (M_r − M²)/r, 1/T.
    """
    tk = tau[k]
    d0 = x0 + w0 * tk - g[_G_Y, k]
    d1 = x1 + w1 * tk - g[_G_Y + 1, k]
    d2 = x2 + w2 * tk - g[_G_Y + 2, k]
    m0 = g[_G_M, k]
    m1 = g[_G_M + 1, k]
    m2 = g[_G_M + 2, k]
    b = d0 * w0 + d1 * w1 + d2 * w2
    dd = d0 * d0 + d1 * d1 + d2 * d2
    s = math.sqrt(b * b + aa * dd)
    bpos = b >= 0.0
    num = b + s if bpos else dd
    den = aa if bpos else s - b
    zz = (c - (w0 * m0 + w1 * m1 + w2 * m2)) * num - (d0 * m0 + d1 * m1 + d2 * m2) * den
    nd = num * den
    vv = 1.0 / (nd * zz)
    u = zz * vv
    tt = num * num * u
    tinv = den * den * u
    rinv = tinv * cinv
    oi = c * num * nd * vv
    rh0 = (d0 + w0 * tt) * rinv
    rh1 = (d1 + w1 * tt) * rinv
    rh2 = (d2 + w2 * tt) * rinv
    mr = rh0 * m0 + rh1 * m1 + rh2 * m2
    mdr = rh0 * g[_G_MD, k] + rh1 * g[_G_MD + 1, k] + rh2 * g[_G_MD + 2, k]
    aoi = rinv * oi * oi
    nf = (mr - g[_G_MSQ, k]) * tinv
    return tt, rh0, rh1, rh2, mr, oi, mdr, aoi, nf, tinv


def _thickness_py(tau, g, qq, x0, x1, x2, w0, w1, w2, aa, c, cinv, off, tb, fb, mracc, split):
    """Thickness terms of one source point for one observer: tb[k+off] = τ_k + T_k, fb[m, k+off]."""
    if split:
        for k in range(tau.shape[0]):
            tt, _, _, _, mr, oi, mdr, aoi, nf, _ = _geometry(k, tau, g, x0, x1, x2, w0, w1, w2, aa, c, cinv)
            mracc[k] = mr if mr > mracc[k] else mracc[k]
            tb[k + off] = tau[k] + tt
            fb[0, k + off] = qq[0, k] * aoi
            fb[1, k + off] = qq[1, k] * mdr * aoi * oi
            fb[2, k + off] = qq[1, k] * nf * aoi * oi
    else:
        for k in range(tau.shape[0]):
            tt, _, _, _, mr, oi, mdr, aoi, nf, _ = _geometry(k, tau, g, x0, x1, x2, w0, w1, w2, aa, c, cinv)
            mracc[k] = mr if mr > mracc[k] else mracc[k]
            tb[k + off] = tau[k] + tt
            fb[0, k + off] = (qq[0, k] + qq[1, k] * (mdr + nf) * oi) * aoi


def _loading_py(tau, g, ff, x0, x1, x2, w0, w1, w2, aa, c, cinv, off, tb, fb, mracc, split):
    """Loading terms of one source point for one observer (as :func:`_thickness_py`)."""
    if split:
        for k in range(tau.shape[0]):
            tt, rh0, rh1, rh2, mr, oi, mdr, aoi, nf, tinv = _geometry(k, tau, g, x0, x1, x2, w0, w1, w2, aa, c, cinv)
            mracc[k] = mr if mr > mracc[k] else mracc[k]
            tb[k + off] = tau[k] + tt
            fr = rh0 * ff[0, k] + rh1 * ff[1, k] + rh2 * ff[2, k]
            fb[0, k + off] = (rh0 * ff[3, k] + rh1 * ff[4, k] + rh2 * ff[5, k]) * aoi
            fb[1, k + off] = fr * mdr * aoi * oi
            fb[2, k + off] = ((fr - ff[6, k]) * tinv + fr * nf * oi) * aoi
    else:
        for k in range(tau.shape[0]):
            tt, rh0, rh1, rh2, mr, oi, mdr, aoi, nf, tinv = _geometry(k, tau, g, x0, x1, x2, w0, w1, w2, aa, c, cinv)
            mracc[k] = mr if mr > mracc[k] else mracc[k]
            tb[k + off] = tau[k] + tt
            fr = rh0 * ff[0, k] + rh1 * ff[1, k] + rh2 * ff[2, k]
            fdr = rh0 * ff[3, k] + rh1 * ff[4, k] + rh2 * ff[5, k]
            fb[0, k + off] = (fdr + fr * (mdr + nf) * oi + (fr - ff[6, k]) * tinv) * aoi


def _newton_py(tb, fb, n_out, hh, dv, cf):
    """Cubic through each 4-point stencil [s, s+3] in power form about its first node (loops over s).

    Newton divided differences d1, d2, d3 of (tb, fb[m]) re-expanded in u = t − tb[s]:
    p(u) = cf[m, 0, s] + u (cf[m, 1, s] + u (cf[m, 2, s] + u cf[m, 3, s])), with h_i = tb[s+i] − tb[s]:
    c0 = f_s, c1 = d1 − h1 d2 + h1 h2 d3, c2 = d2 − (h1 + h2) d3, c3 = d3 (the same polynomial as the
    Lagrange form of the numpy path, to round-off).
    """
    nb = tb.shape[0]
    ih = hh[0]
    for s in range(nb - 1):
        ih[s] = 1.0 / (tb[s + 1] - tb[s])
    for m in range(n_out):
        d1 = dv[0]
        f = fb[m]
        for s in range(nb - 1):
            d1[s] = (f[s + 1] - f[s]) * ih[s]
        c0 = cf[m, 0]
        c1 = cf[m, 1]
        c2 = cf[m, 2]
        c3 = cf[m, 3]
        for s in range(nb - 3):  # one pass: d2 at s and s+1, d3 at s, from one division
            h1 = tb[s + 1] - tb[s]
            h2 = tb[s + 2] - tb[s]
            hb = tb[s + 3] - tb[s + 1]
            h3 = tb[s + 3] - tb[s]
            h2b = h2 * hb
            vv = 1.0 / (h2b * h3)
            d2a = (d1[s + 1] - d1[s]) * (hb * h3 * vv)
            d2b = (d1[s + 2] - d1[s + 1]) * (h2 * h3 * vv)
            d3 = (d2b - d2a) * (h2b * vv)
            c0[s] = f[s]
            c1[s] = d1[s] - h1 * d2a + h1 * h2 * d3
            c2[s] = d2a - (h1 + h2) * d3
            c3[s] = d3


def _firsts_py(tb, j0, tg0, dtinv, first):
    """first[k] = index of the first output time t_j = tg0 + (j0 + j) dt at or after tb[k] (vectorizes)."""
    for k in range(first.shape[0]):
        first[k] = int(math.ceil((tb[k] - tg0) * dtinv)) - j0  # noqa: RUF046 (explicit for numba)


def _mark_py(first, n_t, mark):
    """mark[j] = last k whose first output is j (1 where none): the running maximum gives the stencils."""
    for j in range(n_t):
        mark[j] = 1
    for k in range(first.shape[0]):
        fk = first[k]
        fk = fk if fk > 0 else 0
        if fk < n_t:
            mark[fk] = k


def _evaluate_py(tb, cf, mark, kk, smax, tg0, j0, dt, j_lo, j_hi, acc, a_off):
    """acc[a_off + j] += cubic cf[:, s_j] at t_j for j_lo <= j < j_hi; returns the running kk.

    s_j = min(kk_j, smax) − 1 with kk_j = max(kk_{j−1}, mark[j]) = clip(max{k : tb[k] <= t_j}, 1, smax).
    """
    c0 = cf[0]
    c1 = cf[1]
    c2 = cf[2]
    c3 = cf[3]
    for j in range(j_lo, j_hi):
        mk = mark[j]
        kk = mk if mk > kk else kk
        s = (kk if kk < smax else smax) - 1
        u = tg0 + (j0 + j) * dt - tb[s]
        acc[a_off + j] += c0[s] + u * (c1[s] + u * (c2[s] + u * c3[s]))
    return kk


def _kernel_py(tau, geo, src, loading, xo, vo, c, period, periodic, t_start, dt, split, out, mr_max):
    n_o = xo.shape[0]
    n_p = geo.shape[0]
    n_k = tau.shape[0]
    n_t = out.shape[2]
    n_out = out.shape[0]
    nb = n_k + 3 if periodic else n_k
    off = 1 if periodic else 0
    cinv = 1.0 / c
    dtinv = 1.0 / dt
    n_blk = (n_o + _OBS_BLOCK - 1) // _OBS_BLOCK
    for blk in prange(n_blk):
        o_lo = blk * _OBS_BLOCK
        o_hi = min(n_o, o_lo + _OBS_BLOCK)
        tb = np.empty(nb)
        fb = np.empty((n_out, nb))
        hh = np.empty((1, nb))
        dv = np.empty((1, nb))
        cf = np.empty((n_out, 4, nb))
        mark = np.empty(n_t, dtype=np.int64)
        first = np.empty(nb - 2, dtype=np.int64)
        mracc = np.full((_OBS_BLOCK, n_k), -1e300)
        for p in range(n_p):
            g = geo[p]
            ss = src[p]
            for o in range(o_lo, o_hi):
                w0, w1, w2 = vo[o, 0], vo[o, 1], vo[o, 2]
                aa = c * c - (w0 * w0 + w1 * w1 + w2 * w2)
                ma = mracc[o - o_lo]
                if loading:
                    _loading(tau, g, ss, xo[o, 0], xo[o, 1], xo[o, 2], w0, w1, w2, aa, c, cinv, off, tb, fb, ma, split)
                else:
                    _thickness(
                        tau, g, ss, xo[o, 0], xo[o, 1], xo[o, 2], w0, w1, w2, aa, c, cinv, off, tb, fb, ma, split
                    )
                if periodic:
                    tb[0] = tb[n_k] - period
                    tb[n_k + 1] = tb[1] + period
                    tb[n_k + 2] = tb[2] + period
                    for m in range(n_out):
                        fb[m, 0] = fb[m, n_k]
                        fb[m, n_k + 1] = fb[m, 1]
                        fb[m, n_k + 2] = fb[m, 2]
                    j0 = int(math.ceil(tb[1] * dtinv))  # noqa: RUF046 (explicit for numba)
                    tg0 = 0.0
                else:
                    j0 = 0
                    tg0 = t_start[o]
                _newton(tb, fb, n_out, hh, dv, cf)
                _firsts(tb, j0, tg0, dtinv, first)
                _mark(first, n_t, mark)
                for m in range(n_out):
                    acc = out[m, o]
                    if periodic:
                        jw = n_t - j0 % n_t  # output j lands at (j0 + j) mod n_t
                        kk = _evaluate(tb, cf[m], mark, 1, nb - 3, tg0, j0, dt, 0, jw, acc, n_t - jw)
                        _evaluate(tb, cf[m], mark, kk, nb - 3, tg0, j0, dt, jw, n_t, acc, -jw)
                    else:
                        _evaluate(tb, cf[m], mark, 1, nb - 3, tg0, j0, dt, 0, n_t, acc, 0)
        for o in range(o_lo, o_hi):
            mx = -1e300
            for k in range(n_k):
                mx = max(mx, mracc[o - o_lo, k])
            mr_max[o] = mx


if HAVE_NUMBA:
    _JIT = {"fastmath": {"contract"}, "error_model": "numpy", "cache": True}
    _geometry = numba.njit(inline="always", **_JIT)(_geometry_py)
    _thickness = numba.njit(**_JIT)(_thickness_py)
    _loading = numba.njit(**_JIT)(_loading_py)
    _newton = numba.njit(**_JIT)(_newton_py)
    _firsts = numba.njit(**_JIT)(_firsts_py)
    _mark = numba.njit(**_JIT)(_mark_py)
    _evaluate = numba.njit(**_JIT)(_evaluate_py)
    _kernel = numba.njit(parallel=True, **_JIT)(_kernel_py)
else:  # pragma: no cover
    _kernel = None


def _pack(c, v, a, y, q, q_dot, force, force_dot):
    """Structure-of-arrays source blocks for the kernel: geo (n_p, 10, n_τ), thk (n_p, 2, n_τ), ld (n_p, 7, n_τ)."""
    n_p, n_k = y.shape[:2]
    geo = np.empty((n_p, _N_GEO, n_k))
    geo[:, _G_Y : _G_Y + 3] = np.moveaxis(y, 2, 1)
    geo[:, _G_M : _G_M + 3] = np.moveaxis(v, 2, 1) / c
    geo[:, _G_MD : _G_MD + 3] = np.moveaxis(a, 2, 1) / c
    geo[:, _G_MSQ] = np.einsum("pki,pki->pk", v, v) / (c * c)
    thk = ld = None
    if q is not None:
        thk = np.empty((n_p, _N_THK, n_k))
        thk[:, 0] = np.asarray(q_dot, float) / _FOUR_PI
        thk[:, 1] = np.asarray(q, float) / _FOUR_PI
    if force is not None:
        f = np.asarray(force, float) / (_FOUR_PI * c)
        ld = np.empty((n_p, _N_LD, n_k))
        ld[:, 0:3] = np.moveaxis(f, 2, 1)
        ld[:, 3:6] = np.moveaxis(np.asarray(force_dot, float), 2, 1) / (_FOUR_PI * c)
        ld[:, 6] = np.einsum("pki,pki->pk", f, v) / c
    return geo, thk, ld


def radiate_baseline_point(
    tau,
    y,
    v,
    a,
    observers,
    speed_of_sound,
    *,
    q=None,
    q_dot=None,
    force=None,
    force_dot=None,
    period=None,
    t_start=None,
    dt,
    n_t,
    split=False,
    backend="auto",
):
    """Acoustic pressure of a set of moving point sources by Farassat Formulation 1A.

    Parameters
    ----------
    tau : (n_tau,) source times [s], increasing (uniform over one revolution when ``period`` is given).
    y, v, a : (n_p, n_tau, 3) source position [m], velocity [m/s], acceleration [m/s^2] in still-air axes.
    observers : Observers
        Observer positions at t = 0 [m] and constant velocities [m/s].
    speed_of_sound : float
        c [m/s].
    q, q_dot : (n_p, n_tau), optional
        Monopole (thickness) strength ρ0 v·n dS [kg/s] and its source-time derivative [kg/s^2].
    force, force_dot : (n_p, n_tau, 3), optional
        Force exerted ON THE FLUID by each point [N] (the negative of the aerodynamic force on the
        blade) and its source-time derivative [N/s].
    period : float, optional
        If given, the sources and observers are periodic with this period [s] (observers moving with
        the hub) and the result covers one period: observer times j·dt, j = 0..n_t−1, with dt = period/n_t.
    t_start : (n_obs,) array, optional
        Non-periodic case: first observer time per observer [s].
    dt : float
        Observer time step [s].
    n_t : int
        Number of observer times.
    split : bool
        Return the three terms of the module docstring separately (term 1, term 2, near field) instead of
        their sum.
    backend : {"auto", "numba", "numpy"}
        "auto" uses the compiled kernel when numba is installed; both give the same numbers.

    Returns
    -------
    p : (3 or 1, n_obs, n_t) acoustic pressure [Pa]
    mr_max : (n_obs,) largest relative Mach number M_r over all sources and source times
    """
    c = float(speed_of_sound)
    tau = np.ascontiguousarray(tau, dtype=float)
    y = np.ascontiguousarray(y, dtype=float)
    v = np.ascontiguousarray(v, dtype=float)
    a = np.ascontiguousarray(a, dtype=float)
    xo = np.ascontiguousarray(observers.position, dtype=float)
    vo = np.ascontiguousarray(observers.velocity, dtype=float)
    if np.any(np.einsum("oi,oi->o", vo, vo) >= c * c):
        raise InputRangeError("observer velocity: supersonic or sonic; expected |V| < speed of sound")
    mach = np.sqrt(np.einsum("pki,pki->pk", v, v)).max() / c if v.size else 0.0
    if mach >= 1.0:
        raise InputRangeError(
            f"source Mach number: {mach:.3f} >= 1; the Formulation 1A evaluation supports subsonic "
            "sources only (relative Mach number M_r < 1)"
        )
    if period is None and (t_start is None or tau.size < 4):
        raise InputRangeError("radiate: non-periodic sources need t_start and at least 4 source times")
    if backend == "auto":
        backend = "numba" if HAVE_NUMBA else "numpy"
    if backend == "numba" and not HAVE_NUMBA:
        raise InputRangeError("backend: 'numba' requested but numba is not installed (extra 'fast')")
    if backend not in ("numba", "numpy"):
        raise InputRangeError(f"backend: {backend!r}; expected 'auto', 'numba' or 'numpy'")
    has_q = q is not None
    has_f = force is not None
    if backend == "numpy":
        out, mr_max = _numpy_path(
            tau, y, v, a,
            None if not has_q else np.asarray(q, float), None if not has_q else np.asarray(q_dot, float),
            None if not has_f else np.asarray(force, float), None if not has_f else np.asarray(force_dot, float),
            xo, vo, c, period, None if t_start is None else np.asarray(t_start, float), dt, int(n_t), split,
        )  # fmt: skip
    else:
        out = np.zeros((3 if split else 1, xo.shape[0], int(n_t)))
        mr_max = np.full(xo.shape[0], -np.inf)
        geo, thk, ld = _pack(c, v, a, y, q, q_dot, force, force_dot)
        for src in (thk, ld):  # thickness and loading in separate passes (the kernel adds into out)
            if src is None:
                continue
            mr = np.empty(xo.shape[0])
            _kernel(
                tau, geo, src, src is ld, xo, vo, c,
                0.0 if period is None else float(period), period is not None,
                np.zeros(xo.shape[0]) if t_start is None else np.ascontiguousarray(t_start, float),
                float(dt), bool(split), out, mr,
            )  # fmt: skip
            mr_max = np.maximum(mr_max, mr)
    bad = np.nonzero(mr_max >= 1.0)[0]
    if bad.size:
        o = int(bad[0])
        raise InputRangeError(
            f"relative Mach number: M_r = {mr_max[o]:.3f} >= 1 for observer {o} at {xo[o]} m; "
            "expected subsonic sources (M_r < 1): Formulation 1A is singular at M_r = 1"
        )
    return out, mr_max
