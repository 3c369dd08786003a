"""Work units of the table build: what one worker computes (docs/table-format.md, "Building a table").

One :class:`Unit` is one (mu, alpha_TPP) column of the grid with all its C_T points. Thickness noise
depends on (mu, alpha_TPP) and only weakly on the collective (at most 0.08 dB from 0.6 to 1.6 x nominal C_T,
tests/test_point.py), so it is computed once per column, at the column's middle C_T
(:func:`tablegen.point.thickness_field`), and passed as ``thickness=`` to every point of the column. One
:class:`CheckUnit` is one check point of the build's own check. A unit carries everything a worker needs,
so it can be computed in another process or on another machine; its result is plain arrays, which the parts
store (:mod:`tablegen.parts`) writes. A point whose model fails (e.g. a supersonic blade tip) is stored with
status 2 and the reason, NaN levels, and the build goes on (``table_point(catch=True)``).
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, replace

import numpy as np

from tablegen.aircraft import Aircraft
from tablegen.errors import UserError
from tablegen.grid import Grid
from tablegen.point import METRICS, N_HARMONICS, SOURCES, Directions, PointSettings, table_point, thickness_field
from tablegen.pool import limit_threads
from tablegen.rotor.tpp import tpp_condition
from tablegen.table_format import ridge_alpha

__all__ = ["STATE_NAMES", "TABLE_SOURCES", "CheckUnit", "Unit", "check_units", "compute_check_unit", "compute_unit",
           "compute_work"]  # fmt: skip

#: Sources stored in a table, in order ("total" is the phase-correct sum of the other three).
TABLE_SOURCES = ("total", *SOURCES)
#: Rotor-state datasets of /state and their units.
STATE_UNITS = {
    "lambda_tpp": "1", "lambda_i": "1", "theta0": "rad", "A1": "rad", "B1": "rad", "a0": "rad",
    "airspeed": "m/s", "thrust": "N", "miss_distance": "m",
}  # fmt: skip
STATE_NAMES = tuple(STATE_UNITS)


@dataclass(frozen=True)
class Unit:
    """One work unit: the (mu, alpha_TPP) column (i_mu, i_alpha) with all C_T of the grid.

    Everything a worker needs travels with it (the aircraft, the settings and the medium), so a unit can be
    computed in another process or on another machine. In a ridge-aligned grid ``alpha_tpp`` is the column's
    offset delta and ``node_alpha_tpp`` the alpha_TPP of each of its C_T points, s(mu, C_T_k) + delta (empty in a
    plain grid: every point at ``alpha_tpp``).
    """

    i_mu: int
    i_alpha: int
    mu: float
    alpha_tpp: float
    ct: tuple
    aircraft: Aircraft
    settings: PointSettings
    density: float
    speed_of_sound: float
    single_thread: bool = False
    node_alpha_tpp: tuple = ()

    @property
    def name(self) -> str:
        return f"u{self.i_mu:04d}_{self.i_alpha:04d}"




def compute_unit(unit: Unit) -> dict:
    """Compute one column with :func:`tablegen.point.table_point` (``catch=True``); returns plain arrays.

    Thickness noise is computed once, at the column's middle C_T, and reused for every C_T. If that fails
    (e.g. a supersonic blade tip), each point computes its own (and fails or not on its own). In a
    ridge-aligned column each point is at its own alpha_TPP (``unit.node_alpha_tpp``); the thickness noise of
    the middle point (its mu and alpha_TPP) is reused for all of them (docs/table-format.md, "Ridge-aligned
    grids": at most 0.07 dB BVISPL, 0.14 dB OASPL on loud directions).
    """
    if unit.single_thread:
        limit_threads()
    t0, c0 = time.perf_counter(), time.process_time()
    ac, s = unit.aircraft, unit.settings
    cts = np.asarray(unit.ct, dtype=float)
    ridge = bool(unit.node_alpha_tpp)
    alphas = [float(a) for a in unit.node_alpha_tpp] if ridge else [unit.alpha_tpp] * cts.size
    mid_k = (cts.size - 1) // 2
    thick = None
    if "thickness" in s.sources:
        with contextlib.suppress(UserError):
            mid = tpp_condition(ac, unit.mu, alphas[mid_k], float(cts[mid_k]), unit.density)
            thick = thickness_field(ac, mid, None, s, unit.speed_of_sound)
    n_ct = cts.size
    out = None
    status = np.zeros(n_ct, dtype=np.int8)
    reasons = []
    state = np.full((len(STATE_NAMES), n_ct), np.nan)
    for k, ct in enumerate(cts):
        th = replace(thick, alpha_tpp=alphas[k]) if ridge and thick is not None else thick  # the reuse, said
        res = table_point(ac, unit.mu, alphas[k], float(ct), rho=unit.density,
                          speed_of_sound=unit.speed_of_sound, settings=s, thickness=th, catch=True)  # fmt: skip
        shape = res.directions.shape
        if out is None:
            out = {
                "levels": np.full((len(TABLE_SOURCES), len(METRICS), n_ct, *shape), np.nan, dtype=np.float32),
                "harmonics": np.full((len(TABLE_SOURCES), n_ct, *shape, N_HARMONICS), np.nan, dtype=np.float32),
                "azimuth": res.directions.azimuth.reshape(shape)[:, 0].copy(),
                "elevation": res.directions.elevation.reshape(shape)[0, :].copy(),
                "bpf": np.float64(res.bpf),
            }  # fmt: skip
        for i, src in enumerate(TABLE_SOURCES):
            lv = res.levels.get(src)
            if lv is None:
                continue
            for j, m in enumerate(METRICS):
                out["levels"][i, j, k] = np.asarray(getattr(lv, m), dtype=float).reshape(shape)
            out["harmonics"][i, k] = np.asarray(lv.harmonic_ms, dtype=float).reshape(*shape, N_HARMONICS)
        st = res.state
        status[k] = 1 if st.status == "ok" else 2
        reasons.append("" if st.status == "ok" else (st.reason or "failed"))
        for i, nm in enumerate(STATE_NAMES):
            state[i, k] = getattr(st, nm)
        bad = _not_a_good_point(out["levels"][:, :, k], out["harmonics"][:, k], state[:, k]) if status[k] == 1 else ""
        if bad:  # a table reader refuses such an "ok" point: store it as failed, with the reason
            status[k], reasons[-1] = 2, f"the model gave {bad}"
            out["levels"][:, :, k] = np.nan
            out["harmonics"][:, k] = np.nan
            state[:, k] = np.nan
    out.update(
        i_mu=np.int64(unit.i_mu), i_alpha=np.int64(unit.i_alpha), mu=np.float64(unit.mu),
        alpha_tpp=np.float64(unit.alpha_tpp), ct=cts, state=state, status=status,
        reason=np.array(reasons, dtype=str), wall_s=np.float64(time.perf_counter() - t0),
        cpu_s=np.float64(time.process_time() - c0),
    )  # fmt: skip
    if ridge:
        out["node_alpha_tpp"] = np.asarray(alphas, dtype=np.float64)
    return out


@dataclass(frozen=True)
class CheckUnit:
    """One check point of the build's own check (docs/table-format.md, "The table's own error"): a state inside
    the grid and its random directions, computed directly with :func:`tablegen.point.table_point` (its own
    thickness noise) and stored in the work folder as ``c<index>.npz`` like a grid unit."""

    index: int
    mu: float
    alpha_tpp: float
    ct: float
    azimuth: tuple
    elevation: tuple
    aircraft: Aircraft
    settings: PointSettings
    density: float
    speed_of_sound: float
    single_thread: bool = False

    @property
    def name(self) -> str:
        return f"c{self.index:06d}"


def check_units(grid: Grid, aircraft: Aircraft) -> list[CheckUnit]:
    """The check points of a grid's ``[check]`` (none without it), in a fixed order: the cell centres (cells
    in C order of (i_mu, i_alpha, i_ct); an axis of one node has one cell, at its node), then ``points`` random
    states uniform in each axis between its first and last node (``numpy.random.default_rng(seed)``). Check
    point c has ``directions`` random directions uniform over the sphere (``default_rng([seed, c])``:
    azimuth uniform in [0, 2 pi), sin(elevation) uniform in [-1, 1]). In a ridge-aligned grid the second axis
    is the offset: a check state's alpha_TPP is s(mu, C_T) + its offset."""
    spec = grid.check
    if spec is None:
        return []
    axes = (grid.mu, grid.alpha_tpp, grid.ct)
    states = []
    if spec.cell_centres:
        mids = [0.5 * (a[:-1] + a[1:]) if a.size > 1 else a for a in axes]
        states += [(float(m), float(al), float(c)) for m in mids[0] for al in mids[1] for c in mids[2]]
    if spec.points:
        rng = np.random.default_rng(spec.seed)
        draws = [rng.uniform(a[0], a[-1], spec.points) if a.size > 1 else np.full(spec.points, a[0]) for a in axes]
        states += [(float(x), float(y), float(z)) for x, y, z in zip(*draws, strict=True)]
    if grid.ridge and states:
        m, d, c = (np.array(v, dtype=np.float64) for v in zip(*states, strict=True))
        a = ridge_alpha(m, d, c, grid.ridge_cap)  # clipped as the nodes are
        states = [(float(x), float(y), float(z)) for x, y, z in zip(m, a, c, strict=True)]
    out = []
    for c, (mu, al, ct) in enumerate(states):
        rng = np.random.default_rng([spec.seed, c])
        az = rng.uniform(0.0, 2.0 * math.pi, spec.directions)
        el = np.arcsin(rng.uniform(-1.0, 1.0, spec.directions))
        out.append(CheckUnit(c, mu, al, ct, tuple(az.tolist()), tuple(el.tolist()), aircraft, grid.settings,
                             grid.density, grid.speed_of_sound))  # fmt: skip
    return out


def compute_check_unit(unit: CheckUnit) -> dict:
    """One check point: the total's levels (every metric) at its directions at r_ref, from
    :func:`tablegen.point.table_point` (``catch=True``, its own thickness noise); plain arrays."""
    if unit.single_thread:
        limit_threads()
    t0, c0 = time.perf_counter(), time.process_time()
    ac, s = unit.aircraft, unit.settings
    az, el = np.asarray(unit.azimuth, dtype=float), np.asarray(unit.elevation, dtype=float)
    dirs = Directions.of(az, el, s.reference_radius_r * ac.rotor.radius)
    res = table_point(ac, unit.mu, unit.alpha_tpp, unit.ct, rho=unit.density, speed_of_sound=unit.speed_of_sound,
                      settings=s, directions=dirs, catch=True)  # fmt: skip
    levels = np.full((len(METRICS), az.size), np.nan)
    lv = res.levels.get("total")
    if lv is not None:
        for j, m in enumerate(METRICS):
            levels[j] = np.asarray(getattr(lv, m), dtype=float)
    ok = res.state.status == "ok"
    reason = "" if ok else (res.state.reason or "failed")
    if ok and not np.all(np.isfinite(levels)):
        ok, reason = False, "the model gave non-finite levels"
        levels[:] = np.nan
    return {"check_index": np.int64(unit.index), "mu": np.float64(unit.mu), "alpha_tpp": np.float64(unit.alpha_tpp),
            "ct": np.float64(unit.ct), "azimuth": az, "elevation": el, "levels": levels,
            "status": np.int8(1 if ok else 2), "reason": np.array(reason, dtype=str),
            "wall_s": np.float64(time.perf_counter() - t0), "cpu_s": np.float64(time.process_time() - c0)}


def compute_work(unit) -> dict:
    """A grid unit (:func:`compute_unit`) or a check point (:func:`compute_check_unit`): what the executors run."""
    return compute_check_unit(unit) if isinstance(unit, CheckUnit) else compute_unit(unit)


def _not_a_good_point(levels, harmonics, state) -> str:
    """What makes a point's result unusable at status ok ("" if nothing): the rule the table reader checks."""
    if not np.all(np.isfinite(levels)):
        return "non-finite levels"
    if not np.all(np.isfinite(harmonics)) or np.any(harmonics < 0):
        return "non-finite or negative harmonic mean squares"
    miss = STATE_NAMES.index("miss_distance")
    if not np.all(np.isfinite(np.delete(state, miss))) or np.isinf(state[miss]):
        return "a non-finite rotor state"
    return ""

