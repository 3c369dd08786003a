"""Farassat Formulation 1A of the Ffowcs Williams-Hawkings equation, source-time-dominant evaluation.

Reference: F. Farassat, "Derivation of Formulations 1 and 1A of Farassat", NASA/TM-2007-214853 (2007),
eqs. (41)-(42) (thickness) and (46)-(47) (loading); seed eq. (3.55) and its far-field split, seed
eqs. (5.1)-(5.4) = (G.1)-(G.4). The quadrupole is neglected (seed §3.4: no HSI noise).

For a source point at y(τ) with velocity v, acceleration a (Mach vector M = v/c), observed at x(t), with
r = |x − y| = c (t − τ), r̂ the unit radiation vector, M_r = M·r̂, Ṁ_r = r̂·(a/c) and 1 − M_r > 0:

thickness (monopole strength Q = ρ0 v·n dS, Q̇ = ρ0 (a·n dS + v·d(n dS)/dτ))::

    4π p_T = Q̇ / (r (1−M_r)²)                          term 1, "unsteady", seed eq. (5.1)
           + Q r Ṁ_r / (r² (1−M_r)³)                   term 2, "fading", seed eq. (5.2)
           + Q c (M_r − M²) / (r² (1−M_r)³)            near-field part of Farassat's second integral

loading (F = force exerted ON THE FLUID by the source point [N], i.e. minus the aerodynamic force on the
blade; F_r = F·r̂, F_M = F·M, Ḟ_r = Ḟ·r̂)::

    4π p_L = Ḟ_r / (c r (1−M_r)²)                      term 1, "unsteady", seed eq. (5.3)
           + F_r Ṁ_r / (c r (1−M_r)³)                  term 2, "fading", seed eq. (5.4)
           + (F_r − F_M) / (r² (1−M_r)²)
           + F_r (M_r − M²) / (r² (1−M_r)³)            near-field terms of Formulation 1A

The seed's OCR text of (3.56) (the full 1A expression) is lost; the three-term split above is
re-derived from Farassat (2007): terms 1 and 2 are exactly the seed's (5.1)-(5.4) with p cos θ dS = F_r
and ∂p/∂τ cos θ dS = Ḟ_r for a rigid panel.

Retarded time, source-time dominant (Brentner & Farassat 2003, "Modeling aerodynamically generated sound
of helicopter rotors", Prog. Aerosp. Sci. 39): for every source time τ_k the reception time t_k is solved
in closed form for an observer moving at constant velocity V_o, x(t) = x_0 + V_o t. With D = x_0 + V_o τ −
y(τ) and T = t − τ, |D + V_o T| = c T gives

    (c² − V_o²) T² − 2 (D·V_o) T − |D|² = 0,   T = (D·V_o + √((D·V_o)² + (c² − V_o²)|D|²)) / (c² − V_o²)

(exact to round-off; the root is taken in the cancellation-free form). The samples (t_k, p_k) of each
source point are interpolated with 4-point Lagrange polynomials onto the uniform observer grid and summed.
For observers moving with the hub the signal is periodic in one revolution: the samples are wrapped.

Two backends give the same numbers: ``_numpy_path`` is the readable reference (the formulas above
verbatim, Lagrange form of the cubic); the compiled kernel (numba, extra "fast") is written for speed and
agrees with it to round-off (tests/test_acoustics_fwh_kernel.py, 1e-10 of the peak pressure):

- structure of arrays: the sources are packed once per call into one (fields, n_τ) block per point
  (y, M = v/c, Ṁ = a/c, M², and Q/4π, Q̇/4π or F/(4πc), Ḟ/(4πc), F·M/(4πc)), contiguous over τ;
- observer blocks: each thread takes blocks of 8 observers and runs them against one source point while
  its block is in cache; scratch arrays are allocated once per block, not per observer;
- the loop over source times has no branches (selects only) and vectorizes (SIMD); it needs one
  division and one square root per sample: with T = N/D_en the root above, r = cT and
  1 − M_r = Z/(cN), Z = (c − V_o·M) N − (D·M) D_en, one reciprocal of N D_en Z gives 1/T, T and
  1/(1 − M_r) (re-derived here); M_r is kept per τ (element-wise maximum) and reduced once per observer;
- thickness and loading are separate passes (no per-sample test of which source is present);
- interpolation: the cubic through each 4-point stencil is built once per source sample from Newton
  divided differences (one division per sample, vectorized) and stored in power form about the
  stencil's first node, p(u) = c0 + u (c1 + u (c2 + u c3)); the stencil of each observer time comes
  from a branch-free running maximum over "first observer time after τ_k + T_k" marks, fused with the
  Horner evaluation; the periodic wrap is two contiguous output segments (no modulo per sample);
- numba options: ``error_model="numpy"`` (no Python zero-division checks, which block SIMD) and
  ``fastmath={"contract"}`` only (fused multiply-add; no reassociation, no approximate reciprocals,
  NaN/Inf semantics kept). The clamp of 1 − M_r at 1e-300 of the reference is dropped: a source with
  M_r >= 1 makes ``radiate`` raise InputRangeError either way.

``bench/bench_fwh_kernel.py`` measures the kernel against a frozen copy of the previous kernel
(``bench/baseline_fwh.py``) on the table-point sphere.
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

__all__ = ["HAVE_NUMBA", "radiate", "radiate_harmonics"]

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


# --------------------------------------------------------------------------------------------------
# harmonics of a periodic field (frequency domain; the table point)
# --------------------------------------------------------------------------------------------------
def _harm_thickness_py(tau, g, qq, x0, x1, x2, w0, w1, w2, aa, c, cinv, tb, wb, mracc):
    """Thickness samples of one source point for one observer: reception time tb[k] and quadrature weight
    wb[k] = p_k dt/dτ (the summed 1A terms times the Jacobian (1 − M_r)/(1 − M_o,r), module docstring)."""
    for k in range(tau.shape[0]):
        tt, rh0, rh1, rh2, mr, oi, mdr, aoi, nf, _ = _geometry(k, tau, g, x0, x1, x2, w0, w1, w2, aa, c, cinv)
        mracc[k] = mr if mr > mracc[k] else mracc[k]
        tb[k] = tau[k] + tt
        jac = 1.0 / (oi * (1.0 - (rh0 * w0 + rh1 * w1 + rh2 * w2) * cinv))
        wb[k] = (qq[0, k] + qq[1, k] * (mdr + nf) * oi) * aoi * jac


def _harm_loading_py(tau, g, ff, x0, x1, x2, w0, w1, w2, aa, c, cinv, tb, wb, mracc):
    """Loading samples of one source point for one observer (as :func:`_harm_thickness_py`)."""
    for k in range(tau.shape[0]):
        tt, rh0, rh1, rh2, mr, oi, mdr, aoi, nf, tinv = _geometry(k, tau, g, x0, x1, x2, w0, w1, w2, aa, c, cinv)
        mracc[k] = mr if mr > mracc[k] else mracc[k]
        tb[k] = tau[k] + tt
        fr = rh0 * ff[0, k] + rh1 * ff[1, k] + rh2 * ff[2, k]
        fdr = rh0 * ff[3, k] + rh1 * ff[4, k] + rh2 * ff[5, k]
        jac = 1.0 / (oi * (1.0 - (rh0 * w0 + rh1 * w1 + rh2 * w2) * cinv))
        wb[k] = (fdr + fr * (mdr + nf) * oi + (fr - ff[6, k]) * tinv) * aoi * jac


def _spread_py(tb, wb, scale, n_grid, row):
    """row[j] += wb[k] β3(j − u_k) with u_k = tb[k] scale mod n_grid (grid units).

    β3 is the cubic cardinal B-spline (support 4 grid steps); its Fourier transform sinc⁴ is divided out
    after the FFT of the row. ``row`` has n_grid + 3 entries: point j − 1 of the stencil of u_k is
    row[j], the three entries past n_grid are the periodic wrap, folded back by the caller.
    """
    ginv = 1.0 / n_grid
    for k in range(tb.shape[0]):
        u = tb[k] * scale
        u = u - n_grid * math.floor(u * ginv)
        j = int(u)
        j = j if j < n_grid else n_grid - 1  # u = n_grid exactly after rounding
        x = u - j
        om = 1.0 - x
        x2 = x * x
        w = wb[k]
        b0 = om * om * om * (1.0 / 6.0)
        b3 = x2 * x * (1.0 / 6.0)
        b1 = (2.0 / 3.0) - x2 + 0.5 * x2 * x
        b2 = 1.0 - b0 - b1 - b3
        row[j] += w * b0
        row[j + 1] += w * b1
        row[j + 2] += w * b2
        row[j + 3] += w * b3


def _geometry32_py(k, tau, g, x0, x1, x2, w0, w1, w2, aa, c, cinv, one, zero):
    """:func:`_geometry_py` in single precision (``one``, ``zero``: float32 constants, so that no literal
    promotes a sample to double precision)."""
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
    bpos = b >= zero
    num = b + s if bpos else dd
    den = aa if bpos else s - b
    zz = (c - (w0 * m0 + w1 * m1 + w2 * m2)) * num - (d0 * m0 + d1 * m1 + d2 * m2) * den
    nd = num * den
    vv = one / (nd * zz)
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


def _harm_thickness32_py(tau, g, qq, x0, x1, x2, w0, w1, w2, aa, c, cinv, one, zero, tb, wb, mracc):
    """:func:`_harm_thickness_py` in single precision."""
    for k in range(tau.shape[0]):
        tt, rh0, rh1, rh2, mr, oi, mdr, aoi, nf, _ = _geometry32(k, tau, g, x0, x1, x2, w0, w1, w2, aa, c, cinv,
                                                                  one, zero)  # fmt: skip
        mracc[k] = mr if mr > mracc[k] else mracc[k]
        tb[k] = tau[k] + tt
        jac = one / (oi * (one - (rh0 * w0 + rh1 * w1 + rh2 * w2) * cinv))
        wb[k] = (qq[0, k] + qq[1, k] * (mdr + nf) * oi) * aoi * jac


def _harm_loading32_py(tau, g, ff, x0, x1, x2, w0, w1, w2, aa, c, cinv, one, zero, tb, wb, mracc):
    """:func:`_harm_loading_py` in single precision."""
    for k in range(tau.shape[0]):
        tt, rh0, rh1, rh2, mr, oi, mdr, aoi, nf, tinv = _geometry32(k, tau, g, x0, x1, x2, w0, w1, w2, aa, c,
                                                                     cinv, one, zero)  # fmt: skip
        mracc[k] = mr if mr > mracc[k] else mracc[k]
        tb[k] = tau[k] + tt
        fr = rh0 * ff[0, k] + rh1 * ff[1, k] + rh2 * ff[2, k]
        fdr = rh0 * ff[3, k] + rh1 * ff[4, k] + rh2 * ff[5, k]
        jac = one / (oi * (one - (rh0 * w0 + rh1 * w1 + rh2 * w2) * cinv))
        wb[k] = (fdr + fr * (mdr + nf) * oi + (fr - ff[6, k]) * tinv) * aoi * jac


def _harm_kernel32_py(tau, geo, src, loading, xo, vo, c, scale, grid, mr_max):
    """:func:`_harm_kernel_py` with the samples in single precision (float32 inputs, float64 grid)."""
    n_o = xo.shape[0]
    n_p = geo.shape[0]
    n_k = tau.shape[0]
    n_grid = grid.shape[1] - 3
    one = np.float32(1.0)
    zero = np.float32(0.0)
    cinv = one / c
    n_blk = (n_o + _OBS_BLOCK - 1) // _OBS_BLOCK
    for blk in prange(n_blk):
        o_lo = blk * _OBS_BLOCK
        o_hi = min(n_o, o_lo + _OBS_BLOCK)
        tb = np.empty(n_k, dtype=np.float32)
        wb = np.empty(n_k, dtype=np.float32)
        mracc = np.full((_OBS_BLOCK, n_k), np.float32(-1e30))
        for p in range(n_p):
            g = geo[p]
            ss = src[p]
            for o in range(o_lo, o_hi):
                w0, w1, w2 = vo[o, 0], vo[o, 1], vo[o, 2]
                aa = c * c - (w0 * w0 + w1 * w1 + w2 * w2)
                ma = mracc[o - o_lo]
                if loading:
                    _harm_loading32(tau, g, ss, xo[o, 0], xo[o, 1], xo[o, 2], w0, w1, w2, aa, c, cinv, one, zero,
                                    tb, wb, ma)  # fmt: skip
                else:
                    _harm_thickness32(tau, g, ss, xo[o, 0], xo[o, 1], xo[o, 2], w0, w1, w2, aa, c, cinv, one, zero,
                                      tb, wb, ma)  # fmt: skip
                _spread(tb, wb, scale, n_grid, grid[o])
        for o in range(o_lo, o_hi):
            mx = -1e300
            for k in range(n_k):
                mx = max(mx, mracc[o - o_lo, k])
            mr_max[o] = mx


def _harm_kernel_py(tau, geo, src, loading, xo, vo, c, scale, grid, mr_max):
    n_o = xo.shape[0]
    n_p = geo.shape[0]
    n_k = tau.shape[0]
    n_grid = grid.shape[1] - 3
    cinv = 1.0 / c
    n_blk = (n_o + _OBS_BLOCK - 1) // _OBS_BLOCK
    for blk in prange(n_blk):
        o_lo = blk * _OBS_BLOCK
        o_hi = min(n_o, o_lo + _OBS_BLOCK)
        tb = np.empty(n_k)
        wb = np.empty(n_k)
        mracc = np.full((_OBS_BLOCK, n_k), -1e300)
        for p in range(n_p):
            g = geo[p]
            ss = src[p]
            for o in range(o_lo, o_hi):
                w0, w1, w2 = vo[o, 0], vo[o, 1], vo[o, 2]
                aa = c * c - (w0 * w0 + w1 * w1 + w2 * w2)
                ma = mracc[o - o_lo]
                if loading:
                    _harm_loading(tau, g, ss, xo[o, 0], xo[o, 1], xo[o, 2], w0, w1, w2, aa, c, cinv, tb, wb, ma)
                else:
                    _harm_thickness(tau, g, ss, xo[o, 0], xo[o, 1], xo[o, 2], w0, w1, w2, aa, c, cinv, tb, wb, ma)
                _spread(tb, wb, scale, n_grid, grid[o])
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
    _harm_thickness = numba.njit(**_JIT)(_harm_thickness_py)
    _harm_loading = numba.njit(**_JIT)(_harm_loading_py)
    _spread = numba.njit(**_JIT)(_spread_py)
    _harm_kernel = numba.njit(parallel=True, **_JIT)(_harm_kernel_py)
    _geometry32 = numba.njit(inline="always", **_JIT)(_geometry32_py)
    _harm_thickness32 = numba.njit(**_JIT)(_harm_thickness32_py)
    _harm_loading32 = numba.njit(**_JIT)(_harm_loading32_py)
    _harm_kernel32 = numba.njit(parallel=True, **_JIT)(_harm_kernel32_py)
else:  # pragma: no cover
    _kernel = _harm_kernel = _harm_kernel32 = None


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


def radiate(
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


#: Spreading grid of :func:`radiate_harmonics`: at least this many points per harmonic kept (a power of 2).
_GRID_PER_HARMONIC = 12


def _harmonics_numpy(tau, y, v, a, q, qd, f, fd, xo, vo, c, scale_t, n_h, chunk=2_000_000):
    """Reference: the trapezoidal sums Σ_k p_k (dt/dτ)_k e^{−i h θ_k}, θ_k = scale_t t_k, by direct evaluation."""
    n_o, n_p, n_k = xo.shape[0], y.shape[0], tau.size
    out = np.zeros((n_o, n_h + 1), dtype=complex)
    mr_max = np.full(n_o, -np.inf)
    h = np.arange(n_h + 1)
    per_obs = max(1, int(chunk // max(1, n_p * n_k * (n_h + 1) // 8)))
    for o0 in range(0, n_o, per_obs):
        sl = slice(o0, min(n_o, o0 + per_obs))
        tr, terms, mrm = _integrand_numpy(tau, y, v, a, q, qd, f, fd, xo[sl], vo[sl], c, False)
        mr_max[sl] = mrm
        d = xo[sl, None, None, :] + vo[sl, None, None, :] * tau[None, None, :, None] - y[None]
        rv = d + vo[sl, None, None, :] * (tr - tau)[..., None]
        rh = rv / np.linalg.norm(rv, axis=-1, keepdims=True)
        mr = np.einsum("opki,pki->opk", rh, v) / c
        mor = np.einsum("opki,oi->opk", rh, vo[sl]) / c
        w = terms[0] * (1.0 - mr) / (1.0 - mor)
        ph = np.exp(-1j * (scale_t * tr)[..., None] * h)
        out[sl] = np.einsum("opk,opkh->oh", w, ph)
    return out, mr_max


def radiate_harmonics(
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
    period,
    n_harmonics,
    fold=1,
    backend="auto",
    precision="single",
):
    """Fourier coefficients of the periodic Formulation 1A pressure at observers moving with the sources' frame.

    The frequency-domain counterpart of :func:`radiate` in its periodic mode (module docstring,
    "Harmonics"): the same 1A integrand p_k at the same source samples, but instead of interpolating the
    samples onto an observer-time grid, the Fourier integral is taken in source time.

    Parameters
    ----------
    tau, y, v, a, observers, speed_of_sound, q, q_dot, force, force_dot
        As in :func:`radiate`; ``tau`` must be uniform over one period and the motion periodic in the
        observers' frame (observers moving with the hub).
    period : float
        P [s].
    n_harmonics : int
        Harmonics h = 0..n_harmonics of the folded period P / ``fold`` returned.
    fold : int
        Number of copies of the sources spaced P / fold apart in time that are summed (the blade-symmetry
        shortcut: the sources of blade 0 with fold = N_b give the whole rotor's coefficients at the BPF
        harmonics).
    backend : {"auto", "numba", "numpy"}
        "numba": cubic B-spline spreading onto a uniform grid and an FFT (relative error ~1e-5, tests);
        "numpy": the same sums evaluated directly (the reference).
    precision : {"single", "double"}
        Arithmetic of the compiled kernel's samples (the spreading grid and the FFT are double precision
        either way; module docstring, "Harmonics").

    Returns
    -------
    coef : (n_obs, n_harmonics + 1) complex
        c_h = (1/P) ∫_0^P p_fold(t) e^{−2πi fold h t / P} dt [Pa], p_fold(t) = Σ_{b<fold} p(t + bP/fold): the
        bin-amplitude convention of an FFT of one revolution divided by its sample count (bin fold h).
    mr_max : (n_obs,) largest relative Mach number M_r over all sources and source times
    """
    c = float(speed_of_sound)
    tau = np.ascontiguousarray(tau, dtype=float)
    y = np.ascontiguousarray(y, dtype=float)
    v = np.ascontiguousarray(v, dtype=float)
    a = np.ascontiguousarray(a, dtype=float)
    xo = np.ascontiguousarray(observers.position, dtype=float)
    vo = np.ascontiguousarray(observers.velocity, dtype=float)
    n_h = int(n_harmonics)
    fold = int(fold)
    if n_h < 0 or fold < 1:
        raise InputRangeError(f"radiate_harmonics: n_harmonics {n_harmonics!r}, fold {fold!r}; expected >= 0 and >= 1")
    if np.any(np.einsum("oi,oi->o", vo, vo) >= c * c):
        raise InputRangeError("observer velocity: supersonic or sonic; expected |V| < speed of sound")
    mach = np.sqrt(np.einsum("pki,pki->pk", v, v)).max() / c if v.size else 0.0
    if mach >= 1.0:
        raise InputRangeError(
            f"source Mach number: {mach:.3f} >= 1; the Formulation 1A evaluation supports subsonic "
            "sources only (relative Mach number M_r < 1)"
        )
    if backend == "auto":
        backend = "numba" if HAVE_NUMBA else "numpy"
    if backend == "numba" and not HAVE_NUMBA:
        raise InputRangeError("backend: 'numba' requested but numba is not installed (extra 'fast')")
    if backend not in ("numba", "numpy"):
        raise InputRangeError(f"backend: {backend!r}; expected 'auto', 'numba' or 'numpy'")
    n_k = tau.size
    scale_t = 2.0 * np.pi * fold / float(period)  # phase θ = scale_t t of the folded period's first harmonic
    if backend == "numpy":
        coef, mr_max = _harmonics_numpy(
            tau, y, v, a,
            None if q is None else np.asarray(q, float), None if q is None else np.asarray(q_dot, float),
            None if force is None else np.asarray(force, float),
            None if force is None else np.asarray(force_dot, float), xo, vo, c, scale_t, n_h,
        )  # fmt: skip
    else:
        # grid: a multiple of the samples per folded period L = n_tau / fold (when the sample phases are
        # uniform the trapezoidal sums are L-periodic in h, and the spline's aliases h + n n_grid then fall
        # on h itself instead of on another, maybe much louder, harmonic) with >= 12 points per harmonic
        per = n_k // fold if n_k % fold == 0 else n_k
        n_grid = per * max(1, math.ceil(_GRID_PER_HARMONIC * (n_h + 1) / per))
        grid = np.zeros((xo.shape[0], n_grid + 3))
        mr_max = np.full(xo.shape[0], -np.inf)
        if precision not in ("single", "double"):
            raise InputRangeError(f"precision: {precision!r}; expected 'single' or 'double'")
        geo, thk, ld = _pack(c, v, a, y, q, q_dot, force, force_dot)
        dtype, kernel = (np.float32, _harm_kernel32) if precision == "single" else (np.float64, _harm_kernel)
        for src in (thk, ld):
            if src is None:
                continue
            mr = np.empty(xo.shape[0])
            kernel(tau.astype(dtype), geo.astype(dtype), src.astype(dtype), src is ld, xo.astype(dtype),
                   vo.astype(dtype), dtype(c), fold * n_grid / float(period), grid, mr)  # fmt: skip
            mr_max = np.maximum(mr_max, mr)
        grid[:, :3] += grid[:, n_grid:]
        # stencil point j - 1 is stored at j: row index i holds grid point i - 1, a phase shift of one step
        h = np.arange(n_h + 1)
        shift = np.exp(2j * np.pi * h / n_grid)
        coef = np.fft.rfft(grid[:, :n_grid], axis=-1)[:, : n_h + 1] * shift / np.sinc(h / n_grid) ** 4
    coef *= fold / n_k
    bad = np.nonzero(mr_max >= 1.0)[0]
    if bad.size:
        o = int(bad[0])
        raise InputRangeError(
            f"relative Mach number: M_r = {mr_max[o]:.3f} >= 1 for observer {o} at {xo[o]} m; "
            "expected subsonic sources (M_r < 1): Formulation 1A is singular at M_r = 1"
        )
    return coef, mr_max
