"""FROZEN BASELINE of the wake of a table point, for bench/bench_point.py only (see bench/baseline_point.py).

Verbatim copies from commit 7ffb245, renamed ``*_baseline``: ``tablegen/wake/biot_savart.py`` from
``_FOUR_PI`` on (the numba kernel, ``vatistas_segments`` and ``vatistas_segments_batched``, with the input
check ``_check`` and the numpy path), ``quasi_steady_wake`` (with ``_check_wake_inputs``) of
``tablegen/wake/geometry.py``, ``wake_filaments`` of ``tablegen/wake/loads.py`` and ``blade_wake_crossings``
of ``tablegen/wake/interactions.py``. The package never imports it; do not edit it. :func:`swaps` names
what ``bench/baseline_point.baseline_kernels`` puts in place of today's functions.
"""

from __future__ import annotations

import math

import numpy as np

from tablegen.errors import InputRangeError
from tablegen.wake.geometry import beddoes_skew_factor
from tablegen.wake.interactions import MIN_AGE, Crossings
from tablegen.wake.strength import tip_vortex_strength

try:  # optional compiled kernel (extra "fast")
    import numba as _numba
except ImportError:  # pragma: no cover - exercised only without numba
    _numba = None

#: Largest Vatistas exponent evaluated literally; above it the Rankine limit is used.
N_RANKINE = 64.0

_FOUR_PI = 4.0 * math.pi
_TINY = 1e-300


def _check(points, starts, ends, gamma, core_radius, n):
    points = np.asarray(points, dtype=float)
    starts = np.asarray(starts, dtype=float)
    ends = np.asarray(ends, dtype=float)
    if points.shape[-1] != 3 or starts.shape[-1] != 3 or ends.shape[-1] != 3:
        raise InputRangeError(
            f"biot_savart: points {points.shape}, starts {starts.shape}, ends {ends.shape}: "
            "expected arrays whose last axis has length 3 (x, y, z) [m]"
        )
    if starts.shape != ends.shape:
        raise InputRangeError(
            f"biot_savart: starts {starts.shape} and ends {ends.shape}: expected the same shape"
        )
    p = points.reshape(-1, 3)
    a = starts.reshape(-1, 3)
    b = ends.reshape(-1, 3)
    g = np.broadcast_to(np.asarray(gamma, dtype=float), starts.shape[:-1]).reshape(-1)
    rc = np.broadcast_to(np.asarray(core_radius, dtype=float), starts.shape[:-1]).reshape(-1)
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise InputRangeError("biot_savart: points/segment nodes contain NaN or inf: expected finite [m]")
    if not np.all(np.isfinite(g)):
        raise InputRangeError("biot_savart: gamma contains NaN or inf: expected finite circulation [m^2/s]")
    if np.any(rc < 0.0) or not np.all(np.isfinite(rc)):
        raise InputRangeError(
            f"biot_savart: core_radius min {rc.min() if rc.size else 'n/a'}: expected finite values >= 0 [m]"
        )
    n = float(n)
    if not (n >= 1.0):
        raise InputRangeError(f"biot_savart: vatistas_n = {n}: expected >= 1 (1 Scully, 2 Bagai-Leishman)")
    return points.shape[:-1], p, a, b, g, rc, n


def _block_numpy(p, a, b, g, rc, n):
    """Velocity at points p (P,3) of segments a->b (S,3); returns (P,3)."""
    r1 = p[:, None, :] - a[None, :, :]
    r2 = p[:, None, :] - b[None, :, :]
    r0 = b - a  # (S,3)
    cx = r1[..., 1] * r2[..., 2] - r1[..., 2] * r2[..., 1]
    cy = r1[..., 2] * r2[..., 0] - r1[..., 0] * r2[..., 2]
    cz = r1[..., 0] * r2[..., 1] - r1[..., 1] * r2[..., 0]
    c2 = cx * cx + cy * cy + cz * cz
    n1 = np.sqrt(np.einsum("psk,psk->ps", r1, r1))
    n2 = np.sqrt(np.einsum("psk,psk->ps", r2, r2))
    dot = np.einsum("sk,psk->ps", r0, r1 / np.maximum(n1, _TINY)[..., None]) - np.einsum(
        "sk,psk->ps", r0, r2 / np.maximum(n2, _TINY)[..., None]
    )
    core2 = np.einsum("sk,sk->s", r0, r0) * rc * rc  # |r0|^2 rc^2, (S,)
    if n == 1.0:
        den = core2[None, :] + c2
    elif n == 2.0:
        den = np.sqrt(core2[None, :] ** 2 + c2 * c2)
    elif n > N_RANKINE:
        den = np.maximum(core2[None, :], c2)
    else:
        big = np.maximum(core2[None, :], c2)
        small = np.minimum(core2[None, :], c2)
        ratio = np.where(big > 0.0, small / np.maximum(big, _TINY), 0.0)
        den = big * (1.0 + ratio**n) ** (1.0 / n)
    f = g[None, :] * dot / np.maximum(den, _TINY) / _FOUR_PI
    f = np.where(den > 0.0, f, 0.0)
    out = np.empty((p.shape[0], 3))
    out[:, 0] = np.einsum("ps,ps->p", f, cx)
    out[:, 1] = np.einsum("ps,ps->p", f, cy)
    out[:, 2] = np.einsum("ps,ps->p", f, cz)
    return out


def _numpy_path(p, a, b, g, rc, n, pairs_per_block=400_000):
    out = np.zeros((p.shape[0], 3))
    if p.shape[0] == 0 or a.shape[0] == 0:
        return out
    rows = max(1, pairs_per_block // a.shape[0])
    for i in range(0, p.shape[0], rows):
        out[i : i + rows] = _block_numpy(p[i : i + rows], a, b, g, rc, n)
    return out


_numba_kernel = None


def _get_numba_kernel():
    global _numba_kernel
    if _numba_kernel is None and _numba is not None:

        @_numba.njit(cache=False, fastmath=False, parallel=False)
        def kernel(p, a, b, g, rc, n, mode, out):  # pragma: no cover - compiled
            npts = p.shape[0]
            nseg = a.shape[0]
            for i in range(npts):
                vx = 0.0
                vy = 0.0
                vz = 0.0
                px = p[i, 0]
                py = p[i, 1]
                pz = p[i, 2]
                for j in range(nseg):
                    r1x = px - a[j, 0]
                    r1y = py - a[j, 1]
                    r1z = pz - a[j, 2]
                    r2x = px - b[j, 0]
                    r2y = py - b[j, 1]
                    r2z = pz - b[j, 2]
                    r0x = b[j, 0] - a[j, 0]
                    r0y = b[j, 1] - a[j, 1]
                    r0z = b[j, 2] - a[j, 2]
                    cx = r1y * r2z - r1z * r2y
                    cy = r1z * r2x - r1x * r2z
                    cz = r1x * r2y - r1y * r2x
                    c2 = cx * cx + cy * cy + cz * cz
                    n1 = math.sqrt(r1x * r1x + r1y * r1y + r1z * r1z)
                    n2 = math.sqrt(r2x * r2x + r2y * r2y + r2z * r2z)
                    if n1 < 1e-300:
                        n1 = 1e-300
                    if n2 < 1e-300:
                        n2 = 1e-300
                    dot = (r0x * r1x + r0y * r1y + r0z * r1z) / n1 - (r0x * r2x + r0y * r2y + r0z * r2z) / n2
                    core2 = (r0x * r0x + r0y * r0y + r0z * r0z) * rc[j] * rc[j]
                    if mode == 1:
                        den = core2 + c2
                    elif mode == 2:
                        den = math.sqrt(core2 * core2 + c2 * c2)
                    elif mode == 3:
                        den = core2 if core2 > c2 else c2
                    else:
                        big = core2 if core2 > c2 else c2
                        small = c2 if core2 > c2 else core2
                        ratio = small / big if big > 0.0 else 0.0
                        den = big * (1.0 + ratio**n) ** (1.0 / n)
                    if den > 0.0:
                        f = g[j] * dot / den / (4.0 * math.pi)
                        vx += f * cx
                        vy += f * cy
                        vz += f * cz
                out[i, 0] = vx
                out[i, 1] = vy
                out[i, 2] = vz

        _numba_kernel = kernel
    return _numba_kernel


def _numba_available() -> bool:
    """True when the compiled kernel (extra ``fast``) can be used."""
    return _numba is not None


def vatistas_segments_baseline(points, starts, ends, gamma, core_radius, vatistas_n=2.0, backend="auto"):
    """Velocity induced at points by straight vortex segments with a Vatistas core, seed eq. (3.47).

    Sums over all segments for every point (vectorized over points x segments). With
    ``core_radius = 0`` this is the singular Biot-Savart law for a straight segment, seed eq. (3.46)
    (points exactly on a filament then get zero velocity from it).

    Parameters
    ----------
    points : array_like, shape (..., 3)
        Control points [m].
    starts, ends : array_like, shape (..., 3)
        Segment start and end nodes [m]; the vorticity points from start to end.
    gamma : array_like, broadcastable to ``starts.shape[:-1]``
        Segment circulation [m^2/s] (right-handed about start -> end).
    core_radius : array_like, broadcastable to ``starts.shape[:-1]``
        Vatistas core radius r_c [m] (>= 0).
    vatistas_n : float
        Core shape exponent n [-]: 1 Scully, 2 Bagai-Leishman (default, seed §3.3.2.2), large -> Rankine.
    backend : {"auto", "numpy", "numba"}
        ``auto`` uses the numba kernel when numba is installed.

    Returns
    -------
    ndarray, shape points.shape
        Induced velocity [m/s], same frame as the inputs.

    References
    ----------
    Seed eqs. (3.46)-(3.47); Leishman, *Principles of Helicopter Aerodynamics*, 2nd ed., §10.7;
    Vatistas et al. 1991; Bagai & Leishman 1993.
    """
    shape, p, a, b, g, rc, n = _check(points, starts, ends, gamma, core_radius, vatistas_n)
    if backend not in ("auto", "numpy", "numba"):
        raise InputRangeError(f"biot_savart: backend = {backend!r}: expected 'auto', 'numpy' or 'numba'")
    use_numba = backend == "numba" or (backend == "auto" and _numba is not None)
    if use_numba:
        kernel = _get_numba_kernel()
        if kernel is None:
            raise InputRangeError("biot_savart: backend = 'numba' but numba is not installed (extra 'fast')")
        mode = 1 if n == 1.0 else 2 if n == 2.0 else 3 if n > N_RANKINE else 0
        out = np.zeros((p.shape[0], 3))
        kernel(
            np.ascontiguousarray(p),
            np.ascontiguousarray(a),
            np.ascontiguousarray(b),
            np.ascontiguousarray(g),
            np.ascontiguousarray(rc),
            n,
            mode,
            out,
        )
    else:
        out = _numpy_path(p, a, b, g, rc, n)
    return out.reshape((*shape, 3))


def vatistas_swirl(r, gamma, core_radius, vatistas_n=2.0):
    """Swirl velocity of an infinite straight Vatistas vortex, the 2-D limit of seed eq. (3.47).

    ``V = Gamma r / (2 pi (r_c^{2n} + r^{2n})^{1/n})`` [m/s] at distance ``r`` [m] from the axis.
    Used for the core-limit tests and for documentation plots.

    Parameters
    ----------
    r : array_like
        Distance from the vortex axis [m].
    gamma : float
        Circulation [m^2/s].
    core_radius : float
        Core radius r_c [m].
    vatistas_n : float
        Core shape exponent [-].
    """
    r = np.abs(np.asarray(r, dtype=float))
    n = float(vatistas_n)
    if n > N_RANKINE:
        den = np.maximum(core_radius**2, r**2)
    else:
        big = np.maximum(core_radius**2, r**2)
        small = np.minimum(core_radius**2, r**2)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(big > 0, small / big, 0.0)
        den = big * (1.0 + ratio**n) ** (1.0 / n)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, gamma * r / (2.0 * math.pi * den), 0.0)


def vatistas_segments_batched_baseline(points, starts, ends, gamma, core_radius, vatistas_n=2.0, backend="auto"):
    """:func:`vatistas_segments` for a batch of independent problems (e.g. one per blade azimuth).

    Parameters
    ----------
    points : array_like, shape (B, P, 3)
        Control points of each problem [m].
    starts, ends : array_like, shape (B, S, 3)
        Segment nodes of each problem [m].
    gamma, core_radius : array_like, broadcastable to (B, S)
        Circulation [m^2/s] and core radius [m].
    vatistas_n, backend
        As in :func:`vatistas_segments`.

    Returns
    -------
    ndarray, shape (B, P, 3)
        Induced velocity [m/s]; problem ``b`` sees only its own segments.
    """
    points = np.asarray(points, dtype=float)
    starts = np.asarray(starts, dtype=float)
    ends = np.asarray(ends, dtype=float)
    if points.ndim != 3 or starts.ndim != 3 or starts.shape != ends.shape or points.shape[0] != starts.shape[0]:
        raise InputRangeError(
            f"biot_savart: points {points.shape}, starts {starts.shape}, ends {ends.shape}: expected "
            "(B, P, 3) and (B, S, 3) with the same batch size B"
        )
    g = np.broadcast_to(np.asarray(gamma, dtype=float), starts.shape[:-1])
    rc = np.broadcast_to(np.asarray(core_radius, dtype=float), starts.shape[:-1])
    out = np.empty(points.shape)
    for b in range(points.shape[0]):
        out[b] = vatistas_segments_baseline(points[b], starts[b], ends[b], g[b], rc[b], vatistas_n, backend)
    return out


def _check_wake_inputs(mu, alpha_tpp, lambda_i0):
    mu = np.asarray(mu, dtype=float)
    if np.any(~np.isfinite(mu)) or np.any(mu < 0):
        raise InputRangeError(f"wake: mu = {mu}: expected finite values >= 0")
    alpha_tpp = np.asarray(alpha_tpp, dtype=float)
    if np.any(~np.isfinite(alpha_tpp)) or np.any(np.abs(alpha_tpp) >= np.pi / 2):
        raise InputRangeError(
            f"wake: alpha_tpp = {np.degrees(alpha_tpp)} deg: expected finite values within +-90 deg"
        )
    lambda_i0 = np.asarray(lambda_i0, dtype=float)
    if np.any(~np.isfinite(lambda_i0)) or np.any(lambda_i0 < 0):
        raise InputRangeError(f"wake: lambda_i0 = {lambda_i0}: expected finite induced inflow >= 0")
    return mu, alpha_tpp, lambda_i0


def quasi_steady_wake_baseline(psi_blade, wake_age, mu, alpha_tpp, lambda_i0, radius, skew_e=None):
    """Tip-vortex node positions vs wake age, quasi-steady closed form, seed eqs. (3.52)-(3.54).

    A node of wake age ``psi_w`` trailed by a blade now at azimuth ``psi_b`` left the tip when that blade
    was at ``phi = psi_b - psi_w``. In steady flight its velocity relative to the TPP (eq. 3.44 with
    no rotation) is ``Omega R (mu, 0, mu tan(alpha_TPP) - lambda_i)`` in (x aft, y, z up), with the
    Beddoes induced inflow lambda_i of eq. (3.45) evaluated at the node. Integrating over the age
    (``d/d psi_w = 1/Omega d/dt``):

    * (3.52) ``x = R cos(phi) + R mu psi_w``
    * (3.53) ``y = R sin(phi)``
    * (3.54, **re-derived**; the seed's printed text of this equation is damaged by the OCR): the node
      stays under the disc (``x^2 + y^2 <= R^2``, as in eq. 3.45) up to the age
      ``psi_u = -2 cos(phi) / mu`` when released on the front half (``cos(phi) < 0``) and leaves it at
      once when released on the rear half (``psi_u = 0``); in hover (``mu = 0``) it never leaves. With
      ``a = min(psi_w, psi_u)`` and ``s = |sin(phi)|^3``,

      ``z = R mu tan(alpha_TPP) psi_w
      - R lambda_i0 [(1 + E cos(phi) - E s) a + E mu a^2 / 2]
      - 2 R lambda_i0 (1 - E s) (psi_w - a)``

      The first bracket is the integral of ``lambda_i0 (1 + E x/R - E |y/R|^3)`` along the node's path
      under the disc; the second is the far-wake value ``2 lambda_i0 (1 - E |y/R|^3)`` of eq. (3.45).
      This has the structure of the legible parts of the seed's 3.54 (the ``cos(psi_b - psi_w) +
      0.5 mu psi_w - |y/R|^3`` group and the case split at ``x = -R cos(psi_b - psi_w)``).

    Parameters
    ----------
    psi_blade : array_like
        Azimuth of the trailing blade now [rad] (psi = 0 over the tail, docs/frames.md).
    wake_age : array_like
        Wake age psi_w >= 0 [rad]; broadcast against ``psi_blade``.
    mu : float
        Advance ratio in the TPP [-].
    alpha_tpp : float
        TPP angle of attack [rad], positive tilted back.
    lambda_i0 : float
        Mean induced inflow from momentum theory [-] (positive down), e.g. ``TPPCondition.lambda_i``.
    radius : float
        Rotor radius R [m].
    skew_e : float, optional
        Beddoes' E [-]; by default :func:`beddoes_skew_factor` of (mu, lambda_TPP) with
        ``lambda_TPP = lambda_i0 - mu tan(alpha_TPP)`` (eq. D.16).

    Returns
    -------
    x, y, z : ndarray
        Node positions [m] in the TPP frame (origin at the centre of the tip circle, z up).
    """
    mu, alpha_tpp, lambda_i0 = _check_wake_inputs(mu, alpha_tpp, lambda_i0)
    age = np.asarray(wake_age, dtype=float)
    if np.any(age < 0):
        raise InputRangeError(f"wake: wake_age min {age.min():g} rad: expected >= 0")
    phi = np.asarray(psi_blade, dtype=float) - age
    mu_tan = mu * np.tan(alpha_tpp)
    if skew_e is None:
        skew_e = beddoes_skew_factor(mu, lambda_i0 - mu_tan)
    e = np.asarray(skew_e, dtype=float)
    c = np.cos(phi)
    s3 = np.abs(np.sin(phi)) ** 3
    x = radius * (c + mu * age)
    y = radius * np.sin(phi)
    if np.all(mu > 0):
        psi_u = np.maximum(0.0, -2.0 * c / np.where(mu > 0, mu, 1.0))
    else:
        psi_u = np.where(mu > 0, np.maximum(0.0, -2.0 * c / np.where(mu > 0, mu, 1.0)), np.inf)
    a = np.minimum(age, psi_u)
    z = radius * (
        mu_tan * age
        - lambda_i0 * ((1.0 + e * c - e * s3) * a + 0.5 * e * mu * a * a)
        - 2.0 * lambda_i0 * (1.0 - e * s3) * (age - a)
    )
    return x, y, z


def wake_filaments_baseline(condition, psi, options):
    """Quasi-steady tip-vortex filaments of all blades when blade 0 is at each azimuth psi.

    Node positions from seed eqs. (3.52)-(3.54) (TPP frame, origin at the centre of the tip circle) and
    node circulations Gamma(phi) from eqs. (3.42)-(3.43) at each node's release azimuth phi.

    Parameters
    ----------
    condition : tablegen.rotor.tpp.TPPCondition
    psi : array_like, shape (n_psi,)
        Azimuths of blade 0 [rad].
    options : WakeOptions

    Returns
    -------
    nodes : ndarray, shape (n_psi, n_blades, n_nodes, 3) [m]
    gamma : ndarray, shape (n_psi, n_blades, n_nodes) [m^2/s]
    age : ndarray, shape (n_nodes,) [rad]
    """
    rotor = condition.rotor
    nb = rotor.n_blades
    n_nodes = max(2, round(2.0 * math.pi * options.turns / options.wake_dpsi) + 1)
    age = np.arange(n_nodes) * (2.0 * math.pi * options.turns / (n_nodes - 1))
    psi = np.asarray(psi, dtype=float)
    psi_k = psi[:, None, None] + 2.0 * math.pi * np.arange(nb)[None, :, None] / nb
    x, y, z = quasi_steady_wake_baseline(psi_k, age[None, None, :], float(condition.mu), float(condition.alpha_tpp),
                                float(condition.lambda_i), rotor.radius)
    nodes = np.stack([x, y, z], axis=-1)
    # Gamma depends only on the release azimuth: tabulate on a fine periodic grid and interpolate
    grid = np.linspace(0.0, 2.0 * math.pi, 1441)
    g_tab, _ = tip_vortex_strength(condition, grid)
    phi = np.mod(psi_k - age[None, None, :], 2.0 * math.pi)
    gamma = np.interp(phi, grid, g_tab)
    return nodes, gamma, age


def blade_wake_crossings_baseline(psi, nodes, gamma, age, radius, a0, x_min=0.5, min_age=MIN_AGE):
    """Crossings of the reference blade with the projected filaments over the azimuths psi.

    Parameters
    ----------
    psi : ndarray, shape (n_psi,)
        Azimuths of the reference blade [rad].
    nodes : ndarray, shape (n_psi, n_blades, n_nodes, 3)
        Filament nodes when the reference blade is at each psi [m] (e.g. from
        :func:`tablegen.wake.loads.wake_filaments`).
    gamma : ndarray, shape (n_psi, n_blades, n_nodes)
        Node circulation [m^2/s].
    age : ndarray, shape (n_nodes,)
        Wake age of the nodes [rad].
    radius : float
        R [m].
    a0 : float
        Coning [rad]; the blade lies ``(1 - x) R sin(a0)`` below the TPP.
    x_min : float
        Inner end of the span considered [-] (seed: outer 50 %).
    min_age : float
        Filament parts younger than this are ignored [rad] (the own vortex leaving the tip is not an
        interaction).

    Returns
    -------
    Crossings
    """
    if not 0.0 <= x_min < 1.0:
        raise InputRangeError(f"x_min: {x_min}; expected a fraction of R in [0, 1)")
    psi = np.asarray(psi, dtype=float)
    p0 = nodes[:, :, :-1, :]
    p1 = nodes[:, :, 1:, :]
    d = np.stack([np.cos(psi), np.sin(psi)], axis=-1)[:, None, None, :]  # blade direction
    e = p1[..., :2] - p0[..., :2]
    # solve s d = p0 + t e  (2-D):  s d - t e = p0
    det = -d[..., 0] * e[..., 1] + d[..., 1] * e[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (-p0[..., 0] * e[..., 1] + p0[..., 1] * e[..., 0]) / det
        t = (d[..., 0] * p0[..., 1] - d[..., 1] * p0[..., 0]) / det
    age_mid = 0.5 * (age[:-1] + age[1:])
    ok = (
        (np.abs(det) > 1e-12)
        & (t >= 0.0)
        & (t < 1.0)
        & (s >= x_min * radius)
        & (s <= radius)
        & (age_mid[None, None, :] >= min_age)
    )
    ip, ib, iseg = np.nonzero(ok)
    tt = t[ok]
    ss = s[ok]
    zv = p0[ip, ib, iseg, 2] + tt * (p1[ip, ib, iseg, 2] - p0[ip, ib, iseg, 2])
    x = ss / radius
    zb = -(1.0 - x) * radius * math.sin(a0)
    ev = e[ip, ib, iseg]
    dv = d[ip, 0, 0]
    cosang = np.abs(ev[:, 0] * dv[:, 0] + ev[:, 1] * dv[:, 1]) / np.maximum(np.hypot(ev[:, 0], ev[:, 1]), 1e-300)
    ang = np.arccos(np.clip(cosang, 0.0, 1.0))  # angle between vortex and blade; 0 = parallel
    g = gamma[ip, ib, iseg] + tt * (gamma[ip, ib, iseg + 1] - gamma[ip, ib, iseg])
    ages = age[iseg] + tt * (age[iseg + 1] - age[iseg])
    return Crossings(psi=psi[ip], x=x, miss=zv - zb, age=ages, source_blade=ib, angle=ang, gamma=g)


def filaments_baseline(points, nodes, gamma, core_radius, vatistas_n=2.0, backend="auto"):
    """What the wake loads computed at commit 7ffb245 from the filaments: filament_segments (verbatim), reshaped
    per azimuth, then :func:`vatistas_segments_batched_baseline`."""
    nodes = np.asarray(nodes, dtype=float)
    gamma = np.asarray(gamma, dtype=float)
    starts, ends, seg_gamma = nodes[..., :-1, :], nodes[..., 1:, :], 0.5 * (gamma[..., :-1] + gamma[..., 1:])
    n_psi = nodes.shape[0]
    nseg = starts.shape[1] * starts.shape[2]
    return vatistas_segments_batched_baseline(points, starts.reshape(n_psi, nseg, 3), ends.reshape(n_psi, nseg, 3),
                                              seg_gamma.reshape(n_psi, nseg), core_radius, vatistas_n, backend)


def swaps():
    """(module, attribute, frozen function) triples: the wake loads' Biot-Savart call of commit 7ffb245."""
    import tablegen.wake.interactions as interactions
    import tablegen.wake.loads as loads

    return [(loads, "vatistas_filaments_batched", filaments_baseline),
            (loads, "wake_filaments", wake_filaments_baseline),
            (interactions, "blade_wake_crossings", blade_wake_crossings_baseline)]
