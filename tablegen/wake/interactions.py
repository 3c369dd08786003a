"""Blade-vortex interaction locations and wake miss distance of a table point (seed §2.4.2.2, §4.2).

A BVI can occur where the reference blade, seen from above (projected on the TPP), crosses the
projection of a tip-vortex filament (seed Fig. 2.27 and 4.3: "all of the intersections between the blade
and the projection of the wake over one full revolution"). Only the outer half of the span is considered,
as in the seed ("inboard portions of the blade contribute little to acoustics"). At each crossing the
miss distance is the vertical distance of the vortex from the blade (positive: vortex above the blade).
Consecutive crossings of the same filament form one interaction trace (the seed's #1, #2, ... #R1 ...).

Frame: TPP axes, origin at the centre of the tip circle (see :mod:`tablegen.wake.geometry`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tablegen.errors import InputRangeError
from tablegen.wake.geometry import check_wake_resolution

try:  # optional compiled kernel (extra "fast")
    import numba as _numba
except ImportError:  # pragma: no cover - exercised only without numba
    _numba = None

#: Filament parts younger than this are not interactions (the own vortex leaving the tip) [rad].
MIN_AGE = math.radians(30.0)
#: Largest wake-age jump between crossings of one trace at consecutive azimuth steps [rad].
MAX_AGE_JUMP = math.radians(20.0)


@dataclass
class Crossings:
    """All blade/filament crossings over one revolution of the reference blade.

    Attributes (1-D arrays, one entry per crossing)
    ----------
    psi : blade azimuth [rad]
    x : radial station r/R [-]
    miss : vortex height above the blade [m]
    age : wake age of the vortex at the crossing [rad]
    source_blade : index of the blade that trailed the filament
    angle : blade-vortex crossing angle [rad], 0 = parallel interaction
    gamma : vortex circulation [m^2/s]
    """

    psi: np.ndarray
    x: np.ndarray
    miss: np.ndarray
    age: np.ndarray
    source_blade: np.ndarray
    angle: np.ndarray
    gamma: np.ndarray


@dataclass
class Interaction:
    """One interaction trace: crossings of one filament at consecutive azimuths."""

    psi_start: float
    psi_end: float
    x_min: float
    x_max: float
    miss_min: float  # signed miss distance of the closest crossing [m]
    psi_closest: float
    x_closest: float
    age_closest: float
    angle_closest: float
    source_blade: int
    n_points: int

    @property
    def side(self) -> str:
        """"advancing" (0 < psi < 180 deg) or "retreating"."""
        return "advancing" if math.sin(self.psi_closest) >= 0 else "retreating"

    def to_json(self, chord: float) -> dict:
        return {
            "side": self.side,
            "psi_start_deg": math.degrees(self.psi_start),
            "psi_end_deg": math.degrees(self.psi_end),
            "psi_closest_deg": math.degrees(self.psi_closest),
            "r_over_R_min": self.x_min,
            "r_over_R_max": self.x_max,
            "r_over_R_closest": self.x_closest,
            "miss_distance_m": self.miss_min,
            "miss_distance_chords": self.miss_min / chord,
            "wake_age_deg": math.degrees(self.age_closest),
            "crossing_angle_deg": math.degrees(self.angle_closest),
            "source_blade": self.source_blade,
        }


def blade_wake_crossings(psi, nodes, gamma, age, radius, a0, x_min=0.5, min_age=MIN_AGE):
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
    age_mid = 0.5 * (age[:-1] + age[1:])
    if _numba is not None and nodes.dtype == np.float64:
        # the same arithmetic in one compiled pass (bit-identical; no temporary per term)
        ip, ib, iseg, tt, ss = _crossing_candidates(np.ascontiguousarray(d[:, 0, 0, :]), np.ascontiguousarray(nodes),
                                                    age_mid, x_min * radius, radius, min_age)  # fmt: skip
    else:
        e = p1[..., :2] - p0[..., :2]
        # solve s d = p0 + t e  (2-D):  s d - t e = p0
        det = -d[..., 0] * e[..., 1] + d[..., 1] * e[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (-p0[..., 0] * e[..., 1] + p0[..., 1] * e[..., 0]) / det
            t = (d[..., 0] * p0[..., 1] - d[..., 1] * p0[..., 0]) / det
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
    ev = p1[ip, ib, iseg, :2] - p0[ip, ib, iseg, :2]
    dv = d[ip, 0, 0]
    cosang = np.abs(ev[:, 0] * dv[:, 0] + ev[:, 1] * dv[:, 1]) / np.maximum(np.hypot(ev[:, 0], ev[:, 1]), 1e-300)
    ang = np.arccos(np.clip(cosang, 0.0, 1.0))  # angle between vortex and blade; 0 = parallel
    g = gamma[ip, ib, iseg] + tt * (gamma[ip, ib, iseg + 1] - gamma[ip, ib, iseg])
    ages = age[iseg] + tt * (age[iseg + 1] - age[iseg])
    return Crossings(psi=psi[ip], x=x, miss=zv - zb, age=ages, source_blade=ib, angle=ang, gamma=g)


def _candidates_py(d, nodes, age_mid, s_lo, s_hi, min_age, count_only, ip, ib, iseg, tt, ss):
    """The crossing test of :func:`blade_wake_crossings` per segment (same operations, in order)."""
    n = 0
    for i in range(nodes.shape[0]):
        d0 = d[i, 0]
        d1 = d[i, 1]
        for b in range(nodes.shape[1]):
            for j in range(nodes.shape[2] - 1):
                if not age_mid[j] >= min_age:
                    continue
                p0x = nodes[i, b, j, 0]
                p0y = nodes[i, b, j, 1]
                e0 = nodes[i, b, j + 1, 0] - p0x
                e1 = nodes[i, b, j + 1, 1] - p0y
                det = -d0 * e1 + d1 * e0
                if not abs(det) > 1e-12:
                    continue
                s = (-p0x * e1 + p0y * e0) / det
                t = (d0 * p0y - d1 * p0x) / det
                if t >= 0.0 and t < 1.0 and s >= s_lo and s <= s_hi:
                    if not count_only:
                        ip[n] = i
                        ib[n] = b
                        iseg[n] = j
                        tt[n] = t
                        ss[n] = s
                    n += 1
    return n


_CANDIDATES = None


def _crossing_candidates(d, nodes, age_mid, s_lo, s_hi, min_age):
    global _CANDIDATES
    if _CANDIDATES is None:
        _CANDIDATES = _numba.njit(cache=True, error_model="numpy")(_candidates_py)
    e_i = np.empty(0, np.int64)
    e_f = np.empty(0)
    n = _CANDIDATES(d, nodes, age_mid, s_lo, s_hi, min_age, True, e_i, e_i, e_i, e_f, e_f)
    ip, ib, iseg = (np.empty(n, np.int64) for _ in range(3))
    tt, ss = np.empty(n), np.empty(n)
    _CANDIDATES(d, nodes, age_mid, s_lo, s_hi, min_age, False, ip, ib, iseg, tt, ss)
    return ip, ib, iseg, tt, ss


def group_interactions(c: Crossings, dpsi, max_age_jump=MAX_AGE_JUMP, max_x_jump=0.15):
    """Group crossings into interaction traces (connected over consecutive azimuth steps).

    Two crossings belong to the same trace when they are one azimuth step apart (periodically), on the
    same source blade, within ``max_age_jump`` of wake age and ``max_x_jump`` of r/R.
    """
    n = c.psi.size
    if n == 0:
        return []
    n_psi = round(2.0 * math.pi / dpsi)
    ipsi = np.round(np.mod(c.psi, 2.0 * math.pi) / dpsi).astype(int) % n_psi
    parent = np.arange(n)

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    by_step: dict[int, list[int]] = {}
    for i, k in enumerate(ipsi):
        by_step.setdefault(int(k), []).append(i)
    for k, members in by_step.items():
        nxt = by_step.get((k + 1) % n_psi, [])
        for i in members:
            for j in nxt:
                if (c.source_blade[i] == c.source_blade[j] and abs(c.x[i] - c.x[j]) <= max_x_jump
                        and abs((c.age[j] - c.age[i]) - dpsi) <= max_age_jump):
                    ri, rj = find(i), find(j)
                    if ri != rj:
                        parent[rj] = ri
    roots = np.array([find(i) for i in range(n)])
    out = []
    for r in np.unique(roots):
        m = roots == r
        k = np.flatnonzero(m)[np.argmin(np.abs(c.miss[m]))]
        ps = np.unwrap(np.sort(np.mod(c.psi[m], 2 * math.pi)))
        # trace azimuth range: the largest gap in the sorted azimuths separates its end from its start
        if ps.size > 1:
            gaps = np.diff(np.concatenate([ps, ps[:1] + 2 * math.pi]))
            g = int(np.argmax(gaps))
            start, end = ps[(g + 1) % ps.size], ps[g]
        else:
            start = end = ps[0]
        out.append(Interaction(
            psi_start=float(np.mod(start, 2 * math.pi)), psi_end=float(np.mod(end, 2 * math.pi)),
            x_min=float(c.x[m].min()), x_max=float(c.x[m].max()), miss_min=float(c.miss[k]),
            psi_closest=float(c.psi[k]), x_closest=float(c.x[k]), age_closest=float(c.age[k]),
            angle_closest=float(c.angle[k]), source_blade=int(c.source_blade[k]), n_points=int(m.sum()),
        ))
    out.sort(key=lambda it: abs(it.miss_min))
    return out


@dataclass
class WakeReport:
    """Miss distance and BVI locations of one table point (what ``tablegen wake`` prints)."""

    miss_distance: float  # signed miss distance of the closest crossing over the outer half span [m]
    miss_psi: float
    miss_x: float
    mean_miss_advancing_front: float  # mean vortex height above the blade, crossings with 0 < psi < 180 deg
    crossings: Crossings
    interactions: list


def wake_report(condition, options=None, x_min=0.5, dpsi=None, *, filaments=None):
    """Crossings, interaction traces and miss distance of a table point (quasi-steady wake).

    Parameters
    ----------
    condition : tablegen.rotor.tpp.TPPCondition
    options : tablegen.wake.loads.WakeOptions, optional
        Wake length and node spacing (its ``dpsi`` is the azimuth step of the search).
    x_min : float
        Inner end of the span considered [-].
    dpsi : float, optional
        Azimuth step [rad]; default ``options.dpsi``.
    filaments : tuple, optional
        ``wake_filaments`` of the same condition and options at these azimuths, if already computed (the
        table point shares them with its high-frequency loads).
    """
    from tablegen.wake.loads import WakeOptions, wake_filaments

    options = WakeOptions() if options is None else options
    step = options.dpsi if dpsi is None else dpsi
    check_wake_resolution(options.turns, step, options.wake_dpsi)
    psi = np.arange(round(2 * math.pi / step)) * step
    if filaments is None or filaments[0].shape[0] != psi.size:
        filaments = wake_filaments(condition, psi, options)
    nodes, gamma, age = filaments
    c = blade_wake_crossings(psi, nodes, gamma, age, condition.rotor.radius, float(condition.a0), x_min=x_min)
    inter = group_interactions(c, step)
    if c.psi.size:
        k = int(np.argmin(np.abs(c.miss)))
        adv = np.sin(c.psi) > 0
        mean_adv = float(np.mean(c.miss[adv])) if np.any(adv) else float("nan")
        return WakeReport(float(c.miss[k]), float(c.psi[k]), float(c.x[k]), mean_adv, c, inter)
    return WakeReport(float("nan"), float("nan"), float("nan"), float("nan"), c, inter)
