"""The Q-SAM table build: a grid of table points written to one HDF5 file (docs/table-format.md).

``tablegen build`` runs :func:`tablegen.point.table_point` (the one table-point pipeline,
docs/architecture.md §2) at every (mu, alpha_TPP, C_T) of a grid file on the full table sphere and writes
the levels, the mean squares of BPF harmonics 1-40 per source and the rotor state of every point into the
layout of docs/table-format.md.

How the work is organised:

- **Work units.** One unit is one (mu, alpha_TPP) column with all its C_T points. Thickness noise depends
  on (mu, alpha_TPP) and only weakly on the collective (at most 0.08 dB from 0.6 to 1.6 x nominal C_T,
  tests/test_point.py), so it is computed once per column, at the column's middle C_T
  (:func:`tablegen.point.thickness_field`), and passed as ``thickness=`` to every point of the column.
- **Nothing lost.** HDF5 is not crash-safe, so points are never written into the table incrementally. Each
  finished unit is written as its own ``.npz`` file into a work folder next to the output
  (``<out>.parts/``), under a temporary name that is renamed atomically; a ``manifest.json`` there records
  the configuration (aircraft sha256, grid, point settings, atmosphere, code version). Every unit file
  carries the sha256 of its arrays and of the manifest. A build started again with the same command
  verifies every unit file whole (its checksum, the manifest it belongs to, and that the indices, axis
  values, sphere and shapes it stores are those of the unit its name says) and computes only the missing
  and the bad ones; a work folder of another configuration is refused (``--force`` discards it). Everything
  in the work folder happens under its lock (``--force`` too: a build that runs keeps its work). When every
  unit exists the table is assembled under a temporary name in the work folder, with the checksums of
  format version 2 (docs/table-format.md, "Integrity"), fsynced, renamed onto the output with
  :func:`os.replace`, and the work folder is removed.
- **Failed points.** A point whose model fails (e.g. a supersonic blade tip) is stored with status 2 and
  the reason, NaN levels, and the build goes on (``table_point(catch=True)``).
- **Executors.** The workers compute units and return arrays; only the process that runs the build writes
  files. Local processes (``workers`` > 1, NUMBA_NUM_THREADS = 1 in each so that N processes do not
  oversubscribe the cores), this process (``workers`` = 1: the FW-H kernel is then numba-parallel over
  observers), or a Dask distributed cluster (``scheduler``, extra ``cluster``). The results are identical
  whichever executor runs them.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import json
import math
import os
import shutil
import stat
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from tablegen.acoustics.observers import sphere_grid
from tablegen.aircraft import CONFIG_DIR, Aircraft, read_aircraft
from tablegen.atmosphere import G0, isa
from tablegen.errors import InputRangeError, UserError
from tablegen.files import MAX_CONFIG_BYTES, file_kind, input_problem, open_problem, read_input, read_toml
from tablegen.point import METRICS, N_HARMONICS, SOURCES, Directions, PointSettings, table_point, thickness_field
from tablegen.rotor.tpp import ALPHA_MAX, MU_MAX, tpp_condition
from tablegen.table import (
    ALPHA_AXIS_ATTR,
    ALPHA_OFFSET,
    CHECK_ATTR,
    CHECK_GROUP,
    CHECK_LIMITS_DB,
    CHECK_LOUD_DB,
    CHECK_METRICS,
    CHECKSUM_ALGORITHM,
    CHECKSUM_GROUP,
    CHECKSUMS_ATTR,
    DEFAULT_RIDGE_CAP_DEG,
    ENCODING,
    FORMAT,
    FORMAT_VERSION,
    GZIP_LEVEL,
    HARMONIC_SOURCES_ATTR,
    LEVEL_FLOOR_DB,
    MS_FLOOR,
    P_REF,
    RIDGE_CAP_ATTR,
    SOURCE_STEP_DB,
    TOTAL_STEP_DB,
    encode_sphere,
    header_digests,
    open_table,
    ridge_angle,
    ridge_nodes,
)
from tablegen.table import point_checksum as _point_crc
from tablegen.wake.loads import WakeOptions

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "GRID_DIR",
    "STATE_NAMES",
    "TABLE_SOURCES",
    "BuildSummary",
    "CheckSpec",
    "CheckUnit",
    "Grid",
    "Unit",
    "build_table",
    "check_units",
    "compute_check_unit",
    "compute_unit",
    "compute_work",
    "load_grid",
    "nominal_ct",
    "resolve_grid_path",
]

#: Sources stored in a table, in order ("total" is the phase-correct sum of the other three).
TABLE_SOURCES = ("total", *SOURCES)
#: Rotor-state datasets of /state and their units.
STATE_UNITS = {
    "lambda_tpp": "1", "lambda_i": "1", "theta0": "rad", "A1": "rad", "B1": "rad", "a0": "rad",
    "airspeed": "m/s", "thrust": "N", "miss_distance": "m",
}  # fmt: skip
STATE_NAMES = tuple(STATE_UNITS)
METRIC_UNITS = {"oaspl_db": "dB", "lf_db": "dB", "bvispl_db": "dB", "oaspl_dba": "dBA"}
BANDS = {
    "harmonics": "BPF harmonics 1..40, index 0 = 1st",
    "oaspl_db": "all bins up to 40 BPF",
    "lf_db": [1, 6],
    "bvispl_db": [6, 40],
    "oaspl_dba": "IEC 61672-1:2013 A-weighting, bins up to 40 BPF",
}
#: Shipped grids: ``configs/grids/<name>.toml``, installed as package data.
GRID_DIR = CONFIG_DIR / "grids"
#: Largest grid accepted (points); refused before anything is computed.
MAX_POINTS = 100_000
#: Largest thrust coefficient accepted by the table point (tablegen.rotor.tpp.tpp_condition).
CT_MAX = 0.05
PARTS_SUFFIX = ".parts"
MANIFEST = "manifest.json"
LOCK = "lock"
#: The table while it is assembled, in the work folder.
TMP_TABLE = "table.h5.tmp"
PARTS_FORMAT = "qsam-build-parts"


# --------------------------------------------------------------------------------------------------- grid


def nominal_ct(aircraft: Aircraft, rho: float) -> float:
    """C_T of the aircraft weight at density rho: W / (rho A (Omega R)^2) (eq. D.13 with T = W)."""
    r = aircraft.rotor
    return float(aircraft.airframe.mass * G0 / (rho * r.disc_area * r.tip_speed**2))


@dataclass(frozen=True)
class Grid:
    """A validated table grid (SI units, radians).

    ``text`` is the grid file's full text (stored in the table), ``ct_over_nominal`` the C_T axis in
    multiples of :func:`nominal_ct` at the grid's density. ``alpha_tpp`` is the second axis [rad]: alpha_TPP
    itself, or in a ridge-aligned grid (``ridge_cap`` [rad] set, grid key ``[axes] alpha_offset_deg``) the
    offsets delta = alpha_TPP - s(mu, C_T) of :func:`tablegen.table.ridge_angle`, whose nodes are at
    :meth:`node_alpha_tpp`.
    """

    name: str
    path: str
    text: str
    mu: np.ndarray
    alpha_tpp: np.ndarray
    ct: np.ndarray
    altitude_m: float
    isa_dt: float
    density: float
    speed_of_sound: float
    nominal_ct: float
    settings: PointSettings
    description: str = ""
    source_harmonics: bool = False  # [table] source_harmonics: store the per-source harmonics too
    check: CheckSpec | None = None  # [check]: the build's own check points
    ridge_cap: float | None = None  # [axes] ridge_cap_deg [rad] of a ridge-aligned grid; None: a plain grid

    @property
    def ridge(self) -> bool:
        """A ridge-aligned grid: the second axis is the offset from the zero-inflow angle."""
        return self.ridge_cap is not None

    def node_alpha_tpp(self) -> np.ndarray:
        """alpha_TPP [rad] of every node, (n_mu, n_alpha, n_ct)."""
        if self.ridge_cap is None:
            return np.broadcast_to(self.alpha_tpp[None, :, None], self.shape).copy()
        return ridge_nodes(self.mu, self.alpha_tpp, self.ct, self.ridge_cap)

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.mu.size, self.alpha_tpp.size, self.ct.size)

    @property
    def n_points(self) -> int:
        return int(np.prod(self.shape))

    @property
    def ct_over_nominal(self) -> np.ndarray:
        return self.ct / self.nominal_ct


@dataclass(frozen=True)
class CheckSpec:
    """A grid file's ``[check]`` table (docs/table-format.md, "The table's own error"): ``points`` random states
    inside the grid (uniform in each axis between its first and last node, from ``seed``), and/or one at the
    centre of every cell (``cell_centres``); each computed at ``directions`` random directions (uniform over the
    sphere) and compared with the assembled table's own interpolation there."""

    points: int = 0
    seed: int = 0
    cell_centres: bool = False
    directions: int = 100

    def to_dict(self) -> dict:
        return {"points": self.points, "seed": self.seed, "cell_centres": self.cell_centres,
                "directions": self.directions}  # fmt: skip


_TOP_KEYS = {"name", "description", "axes", "atmosphere", "point", "table", "check"}
_TABLE_KEYS = {"source_harmonics"}
_CHECK_KEYS = {"points", "seed", "cell_centres", "directions"}
#: Largest number of check points and of directions per check point.
MAX_CHECK_POINTS = 100_000
MAX_CHECK_DIRECTIONS = 10_000
_AXES_KEYS = {"mu", "alpha_tpp_deg", "alpha_offset_deg", "ridge_cap_deg", "ct", "ct_over_nominal"}
_ATM_KEYS = {"altitude_m", "isa_dt"}
#: [point] keys: PointSettings fields given as themselves ("wake" is the [point.wake] table).
_POINT_KEYS = {f.name for f in fields(PointSettings)} - {"wake", "sources"}
#: [point.wake] keys -> (WakeOptions field, factor to SI).
_WAKE_KEYS = {
    "turns": ("turns", 1.0), "dpsi_deg": ("dpsi", math.pi / 180.0), "wake_dpsi_deg": ("wake_dpsi", math.pi / 180.0),
    "core_radius_m": ("core_radius", 1.0), "vatistas_n": ("vatistas_n", 1.0), "indicial": ("indicial", None),
    "indicial_scheme": ("indicial_scheme", None), "bvi_min_harmonic": ("bvi_min_harmonic", None),
    "bvi_taper": ("bvi_taper", None), "backend": ("backend", None),
}  # fmt: skip


def resolve_grid_path(grid: str | Path) -> Path:
    """A grid file path, or the name of a shipped grid (``quick``, ``default``) in :data:`GRID_DIR`."""
    p = Path(grid)
    if p.is_file():
        return p
    if p.suffix == "" and p.name == str(grid):
        shipped = GRID_DIR / f"{p.name}.toml"
        if shipped.is_file():
            return shipped
    names = ", ".join(sorted(q.stem for q in GRID_DIR.glob("*.toml"))) if GRID_DIR.is_dir() else ""
    if os.path.lexists(p):  # a FIFO, a directory, a device: said what it is (stat only, nothing opened)
        raise InputRangeError(f"--grid: {str(grid)!r} {input_problem(p)}; expected a TOML grid file or one of: "
                              f"{names}")  # fmt: skip
    raise InputRangeError(f"--grid: {str(grid)!r} is neither a grid file nor a shipped grid name; expected a "
                          f"TOML file or one of: {names}")  # fmt: skip


def _unknown(where: str, table: dict, allowed: set) -> None:
    bad = sorted(set(table) - allowed)
    if bad:
        raise InputRangeError(f"{where}: unknown key {bad[0]!r}; expected one of: {', '.join(sorted(allowed))}")


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _axis(where: str, key: str, raw, lo: float, hi: float, lo_open: bool, what: str) -> np.ndarray:
    name = f"{where}: axes.{key}"
    if not isinstance(raw, list) or not raw:
        raise InputRangeError(f"{name}: {raw!r}; expected a non-empty list of numbers")
    bad = [v for v in raw if not (_is_number(v) and math.isfinite(v))]
    if bad:
        raise InputRangeError(f"{name}: {bad[0]!r} in the list; expected finite numbers")
    a = np.asarray(raw, dtype=float)
    d = np.nonzero(np.diff(a) <= 0)[0]
    if d.size:
        i = int(d[0])
        raise InputRangeError(f"{name}: {a[i]:g} followed by {a[i + 1]:g}; expected strictly increasing values "
                              "(no repeats)")  # fmt: skip
    out = a[(a <= lo) if lo_open else (a < lo)]
    out = out if out.size else a[a > hi]
    if out.size:
        rng = f"({lo:g}, {hi:g}]" if lo_open else f"[{lo:g}, {hi:g}]"
        raise InputRangeError(f"{name}: {out[0]:g}; expected values in {rng} ({what})")
    return a


def _typed(where: str, value, default):
    """Check a TOML value against the type of a dataclass default (int, float, bool, str, None = float)."""
    if isinstance(default, bool):
        ok = isinstance(value, bool)
        kind = "true or false"
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
        kind = "an integer"
    elif isinstance(default, str):
        ok = isinstance(value, str)
        kind = "a string"
    else:
        ok = _is_number(value)
        kind = "a number"
        value = float(value) if ok else value
    if not ok:
        raise InputRangeError(f"{where}: {value!r}; expected {kind}")
    return value


def _point_settings(where: str, table: dict) -> PointSettings:
    if not isinstance(table, dict):
        raise InputRangeError(f"{where}: [point] must be a table of PointSettings fields")
    allowed = _POINT_KEYS | {"wake"}
    if "sources" in table:
        raise InputRangeError(f"{where}: point.sources: {table['sources']!r}; expected not set (a table holds "
                              f"every source: {', '.join(SOURCES)})")  # fmt: skip
    _unknown(f"{where}: [point]", table, allowed)
    defaults = PointSettings()
    kw = {k: _typed(f"{where}: point.{k}", v, getattr(defaults, k)) for k, v in table.items() if k != "wake"}
    wake_tab = table.get("wake", {})
    if not isinstance(wake_tab, dict):
        raise InputRangeError(f"{where}: point.wake must be a table [point.wake]")
    _unknown(f"{where}: [point.wake]", wake_tab, set(_WAKE_KEYS))
    wdef = WakeOptions()
    wkw = {}
    for k, v in wake_tab.items():
        fname, factor = _WAKE_KEYS[k]
        d = getattr(wdef, fname)
        v = _typed(f"{where}: point.wake.{k}", v, 0.0 if d is None else d)
        wkw[fname] = v * factor if factor is not None else v
    try:
        return PointSettings(**kw, wake=replace(wdef, **wkw))
    except InputRangeError as exc:
        raise InputRangeError(f"{where}: {str(exc).replace('point settings.', 'point.')}") from None


def load_grid(path: str | Path, aircraft: Aircraft) -> Grid:
    """Read and validate a grid file (keys in docs/table-format.md, "Grid files").

    Every problem (unknown key, empty or non-increasing axis, a value outside the model's range, bad point
    settings) raises :class:`InputRangeError` naming the file, the key, the value and the expectation.
    """
    p = resolve_grid_path(path)
    where = f"grid {p}"
    data, text = read_toml("--grid", p, expected="a TOML grid file", error=InputRangeError)
    _unknown(where, data, _TOP_KEYS)
    name = data.get("name", p.stem)
    if not isinstance(name, str) or not name:
        raise InputRangeError(f"{where}: name: {name!r}; expected a non-empty string")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise InputRangeError(f"{where}: description: {description!r}; expected a string")
    axes = data.get("axes")
    if not isinstance(axes, dict):
        raise InputRangeError(f"{where}: [axes] missing; expected a table with mu, alpha_tpp_deg and ct or "
                              "ct_over_nominal")  # fmt: skip
    _unknown(f"{where}: [axes]", axes, _AXES_KEYS)
    atm_tab = data.get("atmosphere", {})
    if not isinstance(atm_tab, dict):
        raise InputRangeError(f"{where}: atmosphere must be a table [atmosphere]")
    _unknown(f"{where}: [atmosphere]", atm_tab, _ATM_KEYS)
    alt = _typed(f"{where}: atmosphere.altitude_m", atm_tab.get("altitude_m", 0.0), 0.0)
    dt = _typed(f"{where}: atmosphere.isa_dt", atm_tab.get("isa_dt", 0.0), 0.0)
    try:
        atm = isa(alt, dt)
    except InputRangeError as exc:
        raise InputRangeError(f"{where}: [atmosphere] {exc}") from None
    rho, c = float(atm.density), float(atm.speed_of_sound)
    if not 0.05 < rho < 2.0:
        raise InputRangeError(f"{where}: [atmosphere] gives a density of {rho:.4g} kg/m^3; expected 0.05..2.0")
    if "mu" not in axes:
        raise InputRangeError(f"{where}: axes.mu missing; expected a list")
    ridge = "alpha_offset_deg" in axes
    if ridge and "alpha_tpp_deg" in axes:
        raise InputRangeError(f"{where}: axes: give exactly one of alpha_tpp_deg and alpha_offset_deg (a "
                              "ridge-aligned grid); expected one list")  # fmt: skip
    if not ridge and "alpha_tpp_deg" not in axes:
        raise InputRangeError(f"{where}: axes.alpha_tpp_deg missing; expected a list (or alpha_offset_deg, a "
                              "ridge-aligned grid)")  # fmt: skip
    if "ridge_cap_deg" in axes and not ridge:
        raise InputRangeError(f"{where}: axes.ridge_cap_deg: {axes['ridge_cap_deg']!r} without "
                              "axes.alpha_offset_deg; expected it only in a ridge-aligned grid")  # fmt: skip
    mu = _axis(where, "mu", axes["mu"], 0.0, MU_MAX, False, "the model's advance-ratio limit, seed §3.2.1")
    amax = math.degrees(ALPHA_MAX)
    cap = None
    if ridge:
        cap_deg = _typed(f"{where}: axes.ridge_cap_deg", axes.get("ridge_cap_deg", DEFAULT_RIDGE_CAP_DEG), 0.0)
        if not (math.isfinite(cap_deg) and 0.0 < cap_deg <= amax + 1e-9):
            raise InputRangeError(f"{where}: axes.ridge_cap_deg: {cap_deg:g}; expected a cap of the zero-inflow "
                                  f"angle in (0, {amax:g}] deg")  # fmt: skip
        cap = math.radians(cap_deg)
        alpha = np.radians(_axis(where, "alpha_offset_deg", axes["alpha_offset_deg"], -2.0 * amax, amax, False,
                                 "degrees from the zero-inflow angle"))  # fmt: skip
    else:
        alpha = np.radians(_axis(where, "alpha_tpp_deg", axes["alpha_tpp_deg"], -amax, amax, False, "degrees"))
    ct0 = nominal_ct(aircraft, rho)
    if ("ct" in axes) == ("ct_over_nominal" in axes):
        raise InputRangeError(f"{where}: axes: give exactly one of ct and ct_over_nominal; expected one list")
    if "ct" in axes:
        ct = _axis(where, "ct", axes["ct"], 0.0, CT_MAX, True, "thrust coefficient T/(rho A (Omega R)^2)")
    else:
        k = _axis(where, "ct_over_nominal", axes["ct_over_nominal"], 0.0, CT_MAX / ct0, True,
                  f"multiples of the nominal C_T {ct0:.5f} up to C_T = {CT_MAX:g}")  # fmt: skip
        ct = k * ct0
    n = mu.size * alpha.size * ct.size
    if n > MAX_POINTS:
        raise InputRangeError(f"{where}: axes: {mu.size} x {alpha.size} x {ct.size} = {n} points; expected at "
                              f"most {MAX_POINTS}")  # fmt: skip
    settings = _point_settings(where, data.get("point", {}))
    table_tab = data.get("table", {})
    if not isinstance(table_tab, dict):
        raise InputRangeError(f"{where}: table must be a table [table]")
    _unknown(f"{where}: [table]", table_tab, _TABLE_KEYS)
    source_harmonics = _typed(f"{where}: table.source_harmonics", table_tab.get("source_harmonics", False), False)
    check = _check_spec(where, data["check"]) if "check" in data else None
    if check is not None and check.cell_centres:
        n_cells = math.prod(max(n - 1, 1) for n in (mu.size, alpha.size, ct.size))
        if n_cells + check.points > MAX_CHECK_POINTS:
            raise InputRangeError(f"{where}: check: {n_cells} cell centres + {check.points} points; expected at "
                                  f"most {MAX_CHECK_POINTS} check points")  # fmt: skip
    return Grid(name, str(p), text, mu, alpha, ct, float(alt), float(dt), rho, c, ct0, settings, description,
                bool(source_harmonics), check, cap)  # fmt: skip


def _check_spec(where: str, tab) -> CheckSpec:
    if not isinstance(tab, dict):
        raise InputRangeError(f"{where}: check must be a table [check]")
    _unknown(f"{where}: [check]", tab, _CHECK_KEYS)
    d = CheckSpec()
    kw = {k: _typed(f"{where}: check.{k}", v, getattr(d, k)) for k, v in tab.items()}
    spec = CheckSpec(**kw)
    for key, lo, hi in (("points", 0, MAX_CHECK_POINTS), ("seed", 0, 2**63 - 1),
                        ("directions", 1, MAX_CHECK_DIRECTIONS)):  # fmt: skip
        v = getattr(spec, key)
        if not lo <= v <= hi:
            raise InputRangeError(f"{where}: check.{key}: {v}; expected an integer {lo}..{hi}")
    if spec.points == 0 and not spec.cell_centres:
        raise InputRangeError(f"{where}: [check]: no check points (points = 0, cell_centres = false); expected "
                              "points > 0 or cell_centres = true, or no [check] table")  # fmt: skip
    return spec


# ------------------------------------------------------------------------------------------------ work units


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


def _limit_threads() -> None:
    """One numba thread for the calling thread: N workers must not oversubscribe the cores.

    (numba.set_num_threads at run time; NUMBA_NUM_THREADS itself cannot change once numba has started its
    threads, so local worker processes get it in their environment when they are started.)
    """
    if "numba" in sys.modules:
        with contextlib.suppress(Exception):
            sys.modules["numba"].set_num_threads(1)


@contextlib.contextmanager
def _single_thread_environment():
    """NUMBA_NUM_THREADS=1 (and one BLAS/OpenMP thread) in the environment that worker processes inherit."""
    names = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    saved = {k: os.environ.get(k) for k in names}
    os.environ.update(dict.fromkeys(names, "1"))
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def compute_unit(unit: Unit) -> dict:
    """Compute one column with :func:`tablegen.point.table_point` (``catch=True``); returns plain arrays.

    Thickness noise is computed once, at the column's middle C_T, and reused for every C_T. If that fails
    (e.g. a supersonic blade tip), each point computes its own (and fails or not on its own). In a
    ridge-aligned column each point is at its own alpha_TPP (``unit.node_alpha_tpp``); the thickness noise of
    the middle point (its mu and alpha_TPP) is reused for all of them (docs/table-format.md, "Ridge-aligned
    grids": at most 0.07 dB BVISPL, 0.14 dB OASPL on loud directions).
    """
    if unit.single_thread:
        _limit_threads()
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
        a = np.clip(ridge_angle(m, c, grid.ridge_cap) + d, -ALPHA_MAX, ALPHA_MAX)  # as the nodes are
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
        _limit_threads()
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


# ------------------------------------------------------------------------------------------------ executors


def _parent_watchdog(parent: int) -> None:
    """Exit a worker process whose parent build died (e.g. killed with SIGKILL): no orphaned computations."""

    def watch():
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, daemon=True, name="qsam-build-watchdog").start()


def _init_worker(parent: int) -> None:
    _limit_threads()
    _parent_watchdog(parent)


def _run_inline(units: list) -> Iterator[dict]:
    for u in units:
        yield compute_work(u)


def _run_processes(units: list, workers: int) -> Iterator[dict]:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    ctx = mp.get_context("spawn")  # no fork of a process that may hold numba's thread pool
    env = _single_thread_environment()
    env.__enter__()  # workers are started on demand while the pool runs: keep the environment until shutdown
    ex = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                             initargs=(os.getpid(),))  # fmt: skip
    try:
        pending = {ex.submit(compute_work, replace(u, single_thread=True)) for u in units}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                yield f.result()
    finally:
        ex.shutdown(wait=True, cancel_futures=True)
        env.__exit__(None, None, None)


def _dask_client(scheduler: str):
    """A connected Dask client (checked before any work folder is made)."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise InputRangeError(f"--scheduler: {scheduler}: dask.distributed is not installed; expected the "
                              "'cluster' extra (pip install 'qsam[cluster]')") from None  # fmt: skip
    try:
        return Client(scheduler, timeout="20s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputRangeError(f"--scheduler: cannot connect to {scheduler!r} ({exc}); expected the address of "
                              "a running Dask scheduler, e.g. tcp://HOST:8786") from None  # fmt: skip


def _run_dask(units: list, client) -> Iterator[dict]:
    from dask.distributed import as_completed

    futures = client.map(compute_work, [replace(u, single_thread=True) for u in units], pure=False)
    try:
        for f in as_completed(futures):
            yield f.result()
    finally:
        client.cancel(futures)


# --------------------------------------------------------------------------------------------- parts folder


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _atomic_write_bytes(path: Path, write: Callable) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        write(fh)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def _unit_checksum(arrays: dict) -> str:
    """sha256 over a unit file's arrays (every one but ``checksum``: name, dtype, shape and bytes)."""
    h = hashlib.sha256()
    for k in sorted(arrays):
        if k == "checksum":
            continue
        a = np.ascontiguousarray(arrays[k])
        h.update(f"{k}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _save_unit(parts: Path, name: str, result: dict, fingerprint: str) -> None:
    arrays = {k: np.asarray(v) for k, v in result.items()}
    arrays["manifest_sha256"] = np.asarray(fingerprint)
    arrays["checksum"] = np.asarray(_unit_checksum(arrays))
    _atomic_write_bytes(parts / f"{name}.npz", lambda fh: np.savez(fh, **arrays))


_UNIT_KEYS = {"levels", "harmonics", "azimuth", "elevation", "bpf", "i_mu", "i_alpha", "mu", "alpha_tpp", "ct",
              "state", "status", "reason", "wall_s", "cpu_s", "manifest_sha256", "checksum"}  # fmt: skip
#: Damaged unit files named one by one in the log; the rest are counted.
N_DAMAGED_LOGGED = 10


@dataclass(frozen=True)
class _Expect:
    """What every unit file of this build must hold besides its own indices and axis values."""

    fingerprint: str  # sha256 of the manifest
    n_ct: int
    azimuth: np.ndarray
    elevation: np.ndarray


def _expect(want: dict, grid: Grid) -> _Expect:
    az, el = sphere_grid(math.radians(grid.settings.sphere_step_deg))
    return _Expect(_fingerprint(want), grid.ct.size, az, el)


def _is(a, kind: str, shape: tuple) -> bool:
    return a.dtype.kind in kind and a.shape == shape


def _read_unit(path: Path, unit: Unit, expect: _Expect) -> tuple[dict | None, str]:
    """A unit file verified whole: ``(arrays, "")``, or ``(None, why not)`` ("missing", damaged, of another
    build, or holding another unit than its name says); the unit is then computed again."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None, "missing"
    except OSError as exc:
        return None, f"cannot be read ({exc.strerror})"
    if not stat.S_ISREG(st.st_mode):
        return None, "is not a regular file"
    try:
        with np.load(path, allow_pickle=False) as z:
            lacking = _UNIT_KEYS - set(z.files)
            if lacking:
                return None, f"is incomplete (no {sorted(lacking)[0]!r} array)"
            d = {k: z[k] for k in z.files}
    except Exception as exc:  # damaged bytes make zipfile's and numpy's parsers raise almost anything
        return None, f"is unreadable ({type(exc).__name__})"
    c = d["checksum"]
    if not (_is(c, "U", ()) and c.item() == _unit_checksum(d)):
        return None, "does not match its checksum (damaged)"
    m = d["manifest_sha256"]
    if not (_is(m, "U", ()) and m.item() == expect.fingerprint):
        return None, "belongs to another build (its manifest differs)"
    if not all(_is(d[k], "iu", ()) for k in ("i_mu", "i_alpha")) or (int(d["i_mu"]), int(d["i_alpha"])) != (
            unit.i_mu, unit.i_alpha):  # fmt: skip
        held = (d["i_mu"].tolist(), d["i_alpha"].tolist())
        return None, f"holds unit {held}, not ({unit.i_mu}, {unit.i_alpha}) (renamed or moved?)"
    n_ct, n_az, n_el = expect.n_ct, expect.azimuth.size, expect.elevation.size
    ns, nm = len(TABLE_SOURCES), len(METRICS)
    shapes = {
        "mu": ("f", ()), "alpha_tpp": ("f", ()), "ct": ("f", (n_ct,)), "bpf": ("f", ()),
        "azimuth": ("f", (n_az,)), "elevation": ("f", (n_el,)), "levels": ("f", (ns, nm, n_ct, n_az, n_el)),
        "harmonics": ("f", (ns, n_ct, n_az, n_el, N_HARMONICS)), "state": ("f", (len(STATE_NAMES), n_ct)),
        "status": ("i", (n_ct,)), "reason": ("U", (n_ct,)),
    }  # fmt: skip
    for k, (kind, shape) in shapes.items():
        if not _is(d[k], kind, shape):
            return None, f"holds {k} of type {d[k].dtype} and shape {d[k].shape}; expected {shape}"
    if d["mu"].item() != unit.mu or d["alpha_tpp"].item() != unit.alpha_tpp or d["ct"].tolist() != list(unit.ct):
        return None, (f"holds mu {d['mu'].item():.6g}, alpha_TPP {math.degrees(d['alpha_tpp'].item()):.6g} deg "
                      "and C_T values other than the grid's at its place")  # fmt: skip
    if unit.node_alpha_tpp and not (_is(d.get("node_alpha_tpp", np.zeros(0)), "f", (n_ct,))
                                    and d["node_alpha_tpp"].tolist() == list(unit.node_alpha_tpp)):
        return None, "holds other alpha_TPP values of its ridge-aligned column than the grid's at its place"
    if not (np.array_equal(d["azimuth"], expect.azimuth) and np.array_equal(d["elevation"], expect.elevation)):
        return None, "holds another sphere than the grid's point settings give"
    if not (np.all((d["status"] == 1) | (d["status"] == 2)) and math.isfinite(d["bpf"].item())):
        return None, "holds a status other than 1 or 2, or a non-finite BPF"
    return d, ""


_CHECK_KEYS_NPZ = {"check_index", "mu", "alpha_tpp", "ct", "azimuth", "elevation", "levels", "status", "reason",
                   "wall_s", "cpu_s", "manifest_sha256", "checksum"}  # fmt: skip


def _read_check_unit(path: Path, unit: CheckUnit, expect: _Expect) -> tuple[dict | None, str]:
    """A check-point file verified whole, as :func:`_read_unit` verifies a grid unit: its checksum, its build
    (manifest), its index, state and directions, the shapes; ``(arrays, "")`` or ``(None, why not)``."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None, "missing"
    except OSError as exc:
        return None, f"cannot be read ({exc.strerror})"
    if not stat.S_ISREG(st.st_mode):
        return None, "is not a regular file"
    try:
        with np.load(path, allow_pickle=False) as z:
            lacking = _CHECK_KEYS_NPZ - set(z.files)
            if lacking:
                return None, f"is incomplete (no {sorted(lacking)[0]!r} array)"
            d = {k: z[k] for k in z.files}
    except Exception as exc:  # damaged bytes make zipfile's and numpy's parsers raise almost anything
        return None, f"is unreadable ({type(exc).__name__})"
    c = d["checksum"]
    if not (_is(c, "U", ()) and c.item() == _unit_checksum(d)):
        return None, "does not match its checksum (damaged)"
    m = d["manifest_sha256"]
    if not (_is(m, "U", ()) and m.item() == expect.fingerprint):
        return None, "belongs to another build (its manifest differs)"
    if not _is(d["check_index"], "iu", ()) or int(d["check_index"]) != unit.index:
        return None, f"holds check point {d['check_index'].tolist()}, not {unit.index} (renamed or moved?)"
    n = len(unit.azimuth)
    shapes = {"mu": ("f", ()), "alpha_tpp": ("f", ()), "ct": ("f", ()), "azimuth": ("f", (n,)),
              "elevation": ("f", (n,)), "levels": ("f", (len(METRICS), n)), "status": ("i", ()),
              "reason": ("U", ())}  # fmt: skip
    for k, (kind, shape) in shapes.items():
        if not _is(d[k], kind, shape):
            return None, f"holds {k} of type {d[k].dtype} and shape {d[k].shape}; expected {shape}"
    if (d["mu"].item(), d["alpha_tpp"].item(), d["ct"].item()) != (unit.mu, unit.alpha_tpp, unit.ct) or not (
            d["azimuth"].tolist() == list(unit.azimuth) and d["elevation"].tolist() == list(unit.elevation)):
        return None, "holds another state or other directions than the grid's [check] gives at its place"
    if int(d["status"]) not in (1, 2):
        return None, "holds a status other than 1 or 2"
    return d, ""


def _read_any(parts: Path, u, expect: _Expect) -> tuple[dict | None, str]:
    path = parts / f"{u.name}.npz"
    return _read_check_unit(path, u, expect) if isinstance(u, CheckUnit) else _read_unit(path, u, expect)


def _odd_entries(parts: Path, units: list) -> None:
    """Refuse (one line) a directory or another non-file where the build writes or reads a file."""
    names = [f"{u.name}.npz" for u in units] + [MANIFEST, TMP_TABLE] + sorted(p.name for p in parts.glob(".*.tmp"))
    for n in names:
        try:
            mode = os.stat(parts / n).st_mode
        except FileNotFoundError:
            continue
        except OSError as exc:
            raise InputRangeError(f"--out: work folder {str(parts)!r}: {n} cannot be read ({exc.strerror}); "
                                  "expected a file written by tablegen build") from None  # fmt: skip
        if not stat.S_ISREG(mode):
            kind = "a directory" if stat.S_ISDIR(mode) else "not a regular file"
            raise InputRangeError(f"--out: work folder {str(parts)!r}: {n} is {kind}; expected a file written by "
                                  "tablegen build (remove it, or rerun with --force to discard the work folder)")


def _clear_parts(parts: Path) -> None:
    """--force, under the lock: everything in the work folder but the lock file goes."""
    try:
        for p in parts.iterdir():
            if p.name == LOCK:
                continue
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
    except OSError as exc:
        raise InputRangeError(f"--force: cannot empty the work folder {str(parts)!r} ({exc.strerror}: "
                              f"{exc.filename}); expected a folder tablegen build can write") from None  # fmt: skip


def code_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("qsam")
    except PackageNotFoundError:  # a source tree that is not installed
        from tablegen import __version__

        return __version__


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _manifest(aircraft_text: str, grid: Grid) -> dict:
    return {
        "format": PARTS_FORMAT,
        "aircraft_sha256": _sha256(aircraft_text),
        "grid_sha256": _sha256(grid.text),
        "point_settings_json": json.dumps(grid.settings.to_dict(), sort_keys=True),
        "density_kg_m3": grid.density,
        "speed_of_sound_m_s": grid.speed_of_sound,
        "shape": list(grid.shape),
        "code_version": code_version(),
    }


def _fingerprint(want: dict) -> str:
    return _sha256(json.dumps(want, sort_keys=True))


_JSON_KINDS = {list: "an array", str: "a string", int: "a number", float: "a number", bool: "true or false",
               type(None): "null"}  # fmt: skip


def _prepare_manifest(parts: Path, want: dict) -> None:
    """Under the lock: check the work folder's manifest, or write it into a folder without one."""
    if os.path.lexists(parts / MANIFEST):
        _check_manifest(parts, want)
        return
    if any(parts.glob("u*.npz")):
        raise InputRangeError(f"--out: work folder {str(parts)!r} holds unit files but no {MANIFEST}; expected the "
                              "parts of an unfinished build with its manifest (rerun with --force to discard the "
                              "folder)")  # fmt: skip
    try:
        _atomic_write_bytes(parts / MANIFEST, lambda fh: fh.write(json.dumps(want, indent=1).encode()))
    except OSError as exc:
        raise InputRangeError(f"--out: cannot write {MANIFEST} into the work folder {str(parts)!r} "
                              f"({exc.strerror}); expected a writable directory") from None  # fmt: skip


def _check_manifest(parts: Path, want: dict) -> None:
    path = parts / MANIFEST
    try:
        have = json.loads(read_input("--out", path, expected="the manifest", max_bytes=MAX_CONFIG_BYTES))
    except (UserError, ValueError, RecursionError, MemoryError):
        raise InputRangeError(f"--out: work folder {str(parts)!r} has no readable {MANIFEST}; expected the parts "
                              "of an unfinished build (rerun with --force to discard the folder)") from None
    if not isinstance(have, dict):
        kind = _JSON_KINDS.get(type(have), type(have).__name__)
        raise InputRangeError(f"--out: work folder {str(parts)!r}: {MANIFEST} holds {kind}, not the object "
                              "tablegen build writes; expected the manifest of an unfinished build (rerun with "
                              "--force to discard the folder)")  # fmt: skip
    for key, value in want.items():
        if have.get(key) != value:
            shown = (lambda v: (str(v)[:16] + "...") if len(str(v)) > 19 else str(v))  # noqa: E731
            raise InputRangeError(
                f"--out: work folder {str(parts)!r} holds the results of another configuration ({key} "
                f"{shown(have.get(key))} there, {shown(value)} now); expected the same aircraft, grid, settings and "
                "code version to resume (rerun with --force to discard them, or choose another --out)"
            )


@contextlib.contextmanager
def _lock(parts: Path):
    """Only one build per work folder (released by the kernel when the process dies, even on SIGKILL).

    Creates the work folder if needed and takes the lock before anything in it is read, written or removed.
    A build that finished may remove the folder between our open and our lock: the lock is then on a file
    that is gone (another inode than the path's), and is taken again.
    """
    import fcntl

    path = parts / LOCK
    for _ in range(5):
        try:
            parts.mkdir(exist_ok=True)
        except OSError as exc:
            raise InputRangeError(f"--out: cannot create the work folder {str(parts)!r} ({exc.strerror}); "
                                  "expected a writable directory") from None  # fmt: skip
        fd = _open_lock(path)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise InputRangeError(f"--out: another build is running on {str(parts)!r}; expected one build per "
                                  "output (nothing was changed; wait for it, or stop it first)") from None  # fmt: skip
        try:
            same = os.path.samestat(os.stat(path), os.fstat(fd))
        except OSError:
            same = False
        if same:
            break
        os.close(fd)
    else:
        raise InputRangeError(f"--out: the work folder {str(parts)!r} was removed again and again while its lock "
                              "was taken; expected one build per output")  # fmt: skip
    try:
        yield
    finally:
        os.close(fd)


def _open_lock(path: Path) -> int:
    """The lock file, created if missing, opened without blocking (``O_NONBLOCK``: a FIFO in its place is not
    waited on) and refused with one line unless it is a regular file."""
    flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags, 0o666)
    except OSError as exc:
        why = open_problem(exc)
        if why.startswith("cannot be opened"):
            why = f"cannot be opened or created ({exc.strerror})"
    else:
        try:
            why = file_kind(os.fstat(fd).st_mode)
        except OSError as exc:
            why = f"cannot be read ({exc.strerror})"
        if why is not None:
            os.close(fd)
    if why is not None:
        raise InputRangeError(f"--out: the work folder's lock file {str(path)!r} {why}; expected a regular file "
                              "tablegen build creates there (remove what is in its place, or rerun elsewhere)")
    return fd


# ------------------------------------------------------------------------------------------------ the table


def _is_complete_table(path: Path) -> bool:
    if input_problem(path) is not None:  # a FIFO is never opened (h5py would wait for a writer)
        return False
    try:
        import h5py

        with h5py.File(path, "r") as f:
            return f.attrs.get("format") == FORMAT and bool(f.attrs.get("complete", False))
    except Exception:  # anything unreadable is "not a complete table"
        return False


def _h5py():
    try:
        import h5py
    except ImportError:
        raise InputRangeError("--out: h5py is not installed; expected the 'table' extra "
                              "(pip install 'qsam[table]')") from None  # fmt: skip
    return h5py


def _unit_for_assembly(parts: Path, u, expect: _Expect) -> dict:
    d, why = _read_any(parts, u, expect)
    if d is None:
        raise InputRangeError(f"--out: unit file {u.name}.npz in {str(parts)!r} {why}, after it was checked; "
                              "expected it to stay (rerun the same command to compute it again)")  # fmt: skip
    return d


#: The offset of every stored level [dB]: the reader's floor (a level below it is read as it).
LEVEL_OFFSET_DB = LEVEL_FLOOR_DB


def step_db(source: str) -> float:
    """The quantisation step of a source's levels and harmonics [dB]: the total at full resolution
    (:data:`tablegen.table.TOTAL_STEP_DB`), the per-source split coarser (``SOURCE_STEP_DB``)."""
    return TOTAL_STEP_DB if source == "total" else SOURCE_STEP_DB


def _harmonic_db(ms) -> np.ndarray:
    """Harmonic mean squares [Pa^2] as levels 10 log10(ms / p_ref^2) [dB] (0 Pa^2: -246 dB, NaN stays NaN)."""
    with np.errstate(invalid="ignore"):
        return 10.0 * np.log10(np.maximum(np.asarray(ms, dtype=np.float64), MS_FLOOR) / P_REF**2)


def _assemble(tmp: Path, grid: Grid, aircraft: Aircraft, aircraft_text: str, parts: Path, units: list[Unit],
              expect: _Expect) -> dict:  # fmt: skip
    """Write the complete table to ``tmp`` from the verified unit files (one column at a time), with the
    checksums of format version 2, and fsync it."""
    h5py = _h5py()
    first = _unit_for_assembly(parts, units[0], expect)
    az, el = expect.azimuth, expect.elevation
    n_mu, n_al, n_ct = grid.shape
    sph = (az.size, el.size)
    s = grid.settings
    r = aircraft.rotor
    counts = {"ok": 0, "failed": 0}
    str_dt = h5py.string_dtype("utf-8")
    with h5py.File(tmp, "w") as f:
        a = f.attrs
        a["format"] = FORMAT
        a["format_version"] = np.int64(FORMAT_VERSION)
        a["complete"] = False
        a["created_utc"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        a["code_version"] = code_version()
        a["aircraft_name"] = aircraft.name
        a["aircraft_toml"] = aircraft_text
        a["aircraft_sha256"] = _sha256(aircraft_text)
        a["grid_name"] = grid.name
        a["grid_toml"] = grid.text
        a["point_settings_json"] = json.dumps(s.to_dict())
        a["reference_radius_m"] = float(s.reference_radius_r * r.radius)
        a["density_kg_m3"] = grid.density
        a["speed_of_sound_m_s"] = grid.speed_of_sound
        a["n_blades"] = np.int64(r.n_blades)
        a["bpf_hz"] = float(first["bpf"])
        a["rotor_radius_m"] = float(r.radius)
        a["tip_speed_m_s"] = float(r.tip_speed)
        a["nominal_ct"] = grid.nominal_ct
        a["sources"] = np.array(TABLE_SOURCES, dtype=str_dt)
        a["metrics"] = np.array(METRICS, dtype=str_dt)
        a["n_harmonics"] = np.int64(N_HARMONICS)
        a["bands_json"] = json.dumps(BANDS)
        if grid.ridge:  # a plain table has neither attribute (its second axis is alpha_TPP, as before)
            a[ALPHA_AXIS_ATTR] = ALPHA_OFFSET
            a[RIDGE_CAP_ATTR] = float(grid.ridge_cap)
        ax = f.create_group("axes")
        second = ALPHA_OFFSET if grid.ridge else "alpha_tpp"
        for name, values, unit in (("mu", grid.mu, "1"), (second, grid.alpha_tpp, "rad"), ("ct", grid.ct, "1"),
                                   ("azimuth", az, "rad"), ("elevation", el, "rad")):  # fmt: skip
            ax.create_dataset(name, data=np.asarray(values, dtype=np.float64)).attrs["unit"] = unit
        kw = {"compression": "gzip", "compression_opts": GZIP_LEVEL, "shuffle": True}
        harmonic_sources = TABLE_SOURCES if grid.source_harmonics else ("total",)
        a[HARMONIC_SOURCES_ATTR] = np.array(harmonic_sources, dtype=str_dt)
        lv = {}
        hm = {}

        def point_dataset(path, shape, step, unit, quantity):
            d = f.create_dataset(path, shape=shape, dtype=np.uint16, chunks=(1, 1, 1, *shape[3:]), **kw)
            d.attrs["unit"] = unit
            d.attrs["quantity"] = quantity
            d.attrs["encoding"] = ENCODING
            d.attrs["step_db"] = float(step)
            d.attrs["offset_db"] = float(LEVEL_OFFSET_DB)
            return d

        for src in TABLE_SOURCES:
            step = step_db(src)
            for m in METRICS:
                lv[src, m] = point_dataset(f"levels/{src}/{m}", (n_mu, n_al, n_ct, *sph), step, METRIC_UNITS[m],
                                           f"{m} at r_ref")  # fmt: skip
            if src in harmonic_sources:
                hm[src] = point_dataset(f"harmonics/{src}", (n_mu, n_al, n_ct, *sph, N_HARMONICS), step, "dB",
                                        "10 log10(mean square / (20 uPa)^2) of BPF harmonics 1..40 at r_ref")
        state = {nm: np.full(grid.shape, np.nan) for nm in STATE_NAMES}
        status = np.zeros(grid.shape, dtype=np.int8)
        reason = np.empty(grid.shape, dtype=object)
        crc = {key: np.zeros(grid.shape, dtype=np.uint32) for key in (*lv, *hm)}
        for u in units:
            d = first if u is units[0] else _unit_for_assembly(parts, u, expect)
            i, j = u.i_mu, u.i_alpha
            for si, src in enumerate(TABLE_SOURCES):
                step = step_db(src)
                for mi, m in enumerate(METRICS):
                    codes = np.stack([encode_sphere(d["levels"][si, mi, k], step, LEVEL_OFFSET_DB)
                                      for k in range(n_ct)])  # fmt: skip
                    lv[src, m][i, j] = codes
                    for k in range(n_ct):
                        crc[src, m][i, j, k] = _point_crc(codes[k])
                if src in hm:
                    codes = np.stack([encode_sphere(_harmonic_db(d["harmonics"][si, k]), step, LEVEL_OFFSET_DB)
                                      for k in range(n_ct)])  # fmt: skip
                    hm[src][i, j] = codes
                    for k in range(n_ct):
                        crc[src][i, j, k] = _point_crc(codes[k])
            for k, nm in enumerate(STATE_NAMES):
                state[nm][i, j] = d["state"][k]
            status[i, j] = d["status"]
            reason[i, j] = [str(x) for x in d["reason"]]
        st = f.create_group("state")
        for nm in STATE_NAMES:
            st.create_dataset(nm, data=state[nm]).attrs["unit"] = STATE_UNITS[nm]
        st.create_dataset("status", data=status).attrs["unit"] = "1"
        st["status"].attrs["meaning"] = "1 = ok, 2 = failed"
        st.create_dataset("reason", data=reason, dtype=str_dt)
        if np.any(status == 0):  # pragma: no cover - every unit was checked above
            raise RuntimeError("a grid point has no status")
        counts["ok"] = int(np.sum(status == 1))
        counts["failed"] = int(np.sum(status == 2))
        for key, values in crc.items():
            path = f"{CHECKSUM_GROUP}/levels/{key[0]}/{key[1]}" if isinstance(key, tuple) else \
                f"{CHECKSUM_GROUP}/harmonics/{key}"  # fmt: skip
            f.create_dataset(path, data=values).attrs["meaning"] = "CRC-32 of each point's stored uint16 codes"
        a["complete"] = True
        a[CHECKSUMS_ATTR] = json.dumps({"algorithm": CHECKSUM_ALGORITHM, "digests": header_digests(f)})
        f.flush()
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    return counts


def _write_check(tmp: Path, grid: Grid, cunits: list[CheckUnit], parts: Path, expect: _Expect) -> None:
    """The build's own check: each check point's direct levels against the assembled table's interpolation at
    its directions (BVISPL and OASPL of the total, over its loud directions), written into ``tmp`` as
    ``/check`` with ``check_json``; then the header's checksums again (docs/table-format.md, "The table's own
    error")."""
    h5py = _h5py()
    n, m = len(cunits), grid.check.directions
    cshape = tuple(max(x - 1, 1) for x in grid.shape)
    az, el = np.zeros((n, m)), np.zeros((n, m))
    direct = {k: np.full((n, m), np.nan, dtype=np.float32) for k in CHECK_METRICS}
    error = {k: np.full((n, m), np.nan, dtype=np.float32) for k in CHECK_METRICS}
    status = np.zeros(n, dtype=np.int8)
    compared = np.zeros(n, dtype=bool)
    reasons = []
    cell = np.zeros((n, 3), dtype=np.int32)
    with open_table(tmp) as t:
        for c, cu in enumerate(cunits):
            d = _unit_for_assembly(parts, cu, expect)
            az[c], el[c] = d["azimuth"], d["elevation"]
            status[c] = int(d["status"])
            reasons.append(str(d["reason"]))
            cell[c] = t.cell(cu.mu, cu.alpha_tpp, cu.ct)
            if status[c] != 1:
                continue
            dirs = t.directions(az[c], el[c])
            for k in CHECK_METRICS:
                lv = np.maximum(d["levels"][METRICS.index(k)], LEVEL_FLOOR_DB)  # as the reader floors its own
                direct[k][c] = lv
                look = t.level(cu.mu, cu.alpha_tpp, cu.ct, dirs, metric=k)
                if look.failed_point:
                    continue
                compared[c] = True
                error[k][c] = np.where(lv >= CHECK_LOUD_DB[k], np.abs(look.values - lv), np.nan)
    count = np.zeros(cshape, dtype=np.int32)
    worst = {k: np.full(cshape, np.nan) for k in CHECK_METRICS}
    for c in np.nonzero(compared)[0]:
        ijk = tuple(int(x) for x in cell[c])
        count[ijk] += 1
        for k in CHECK_METRICS:
            e = error[k][c]
            if np.any(np.isfinite(e)):
                worst[k][ijk] = np.fmax(worst[k][ijk], float(np.nanmax(e)))
    str_dt = h5py.string_dtype("utf-8")
    with h5py.File(tmp, "r+") as f:
        g = f.create_group(f"{CHECK_GROUP}/cells")
        for k in CHECK_METRICS:
            ds = g.create_dataset(k, data=worst[k])
            ds.attrs["unit"] = "dB"
            ds.attrs["meaning"] = (f"largest |table - direct| of {k} over the loud directions (direct >= "
                                   f"{CHECK_LOUD_DB[k]:g} dB) of the check points in the cell; NaN: none")
        g.create_dataset("count", data=count).attrs["meaning"] = "check points compared in the cell"
        p = f.create_group(f"{CHECK_GROUP}/points")
        for name, values, unit in (("mu", [u.mu for u in cunits], "1"), ("alpha_tpp", [u.alpha_tpp for u in cunits],
                                   "rad"), ("ct", [u.ct for u in cunits], "1"), ("azimuth", az, "rad"),
                                   ("elevation", el, "rad")):  # fmt: skip
            p.create_dataset(name, data=np.asarray(values, dtype=np.float64)).attrs["unit"] = unit
        p.create_dataset("status", data=status).attrs["meaning"] = "1 = ok, 2 = failed (the model at that state)"
        p.create_dataset("reason", data=np.array(reasons, dtype=object), dtype=str_dt)
        p.create_dataset("cell", data=cell).attrs["meaning"] = "(i_mu, i_alpha, i_ct) of the grid cell"
        for k in CHECK_METRICS:
            p.create_dataset(f"direct/{k}", data=direct[k]).attrs["unit"] = "dB"
            p.create_dataset(f"error/{k}", data=error[k]).attrs["unit"] = "dB"
        f.attrs[CHECK_ATTR] = json.dumps({**grid.check.to_dict(), "metrics": list(CHECK_METRICS),
                                          "loud_db": CHECK_LOUD_DB, "limits_db": CHECK_LIMITS_DB})  # fmt: skip
        f.attrs[CHECKSUMS_ATTR] = json.dumps({"algorithm": CHECKSUM_ALGORITHM, "digests": header_digests(f)})
        f.flush()
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())


# ------------------------------------------------------------------------------------------------ the build


@dataclass
class BuildSummary:
    """What a build did (printed by ``tablegen build``; ``--json`` prints it as an object)."""

    out: str
    grid_name: str
    shape: tuple
    n_directions: tuple
    points_ok: int = 0
    points_failed: int = 0
    units_total: int = 0
    units_computed: int = 0
    units_reused: int = 0
    units_damaged: int = 0  # unit files found damaged, of another build or misplaced, and computed again
    executor: str = ""
    wall_s: float = 0.0
    cpu_s: float | None = None
    assemble_s: float = 0.0
    unit_wall_s: float = 0.0  # sum of the computed units' wall times (worker-seconds)
    file_bytes: int = 0
    failures: list = field(default_factory=list)
    check_points: int = 0  # [check] points (their units are counted in units_*)
    check: dict | None = None  # what they measured (Table.check_report), None without [check]

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


class _Progress:
    """tqdm bar over grid points when tqdm is installed, else a plain counter line per unit (stderr)."""

    def __init__(self, total: int, initial: int, enabled: bool):
        self.total, self.done, self.enabled = total, initial, enabled
        self.t0 = time.perf_counter()
        self.start = initial
        self.bar = None
        if enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, initial=initial, unit="pt", desc="tablegen build", file=sys.stderr,
                                dynamic_ncols=True, smoothing=0.1)  # fmt: skip
            except ImportError:
                self.bar = None

    def update(self, n: int) -> None:
        self.done += n
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.update(n)
            return
        dt = time.perf_counter() - self.t0
        rate = (self.done - self.start) / dt if dt > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        print(f"tablegen build: {self.done}/{self.total} points, {rate * 3600:.0f} points/h, ETA "
              f"{eta:.0f} s", file=sys.stderr, flush=True)  # fmt: skip

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _n_cores() -> int:
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def _check_out(out: Path) -> None:
    if out.suffix.lower() not in (".h5", ".hdf5"):
        raise InputRangeError(f"--out: {str(out)!r}; expected a file name ending in .h5")
    if out.is_dir():
        raise InputRangeError(f"--out: {str(out)!r} is a directory; expected a file name in it")
    if out.exists() and (why := input_problem(out)) is not None:  # a FIFO, a device: never read nor replaced
        raise InputRangeError(f"--out: {str(out)!r} {why}; expected a new file name, or a table (.h5) to "
                              "overwrite with --force")  # fmt: skip
    parent = out.parent
    if not parent.exists() and parent.parent.is_dir():  # e.g. tables/ in a fresh checkout: one level is made
        with contextlib.suppress(OSError):
            parent.mkdir()
    if not parent.is_dir():
        raise InputRangeError(f"--out: directory {str(parent)!r} does not exist; expected an existing directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputRangeError(f"--out: directory {str(parent)!r} is not writable; expected a writable directory")


def build_table(
    aircraft_path: str | Path,
    grid_path: str | Path,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    progress: bool = True,
    log: Callable[[str], None] | None = None,
) -> BuildSummary:
    """Build (or resume) the table of ``grid_path`` for ``aircraft_path`` into ``out`` (see the module doc).

    Returns a :class:`BuildSummary`. Bad input (grid, output path, an existing complete output without
    ``force``, a work folder of another configuration) raises :class:`InputRangeError` before anything is
    computed or overwritten.
    """
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    t_start = time.perf_counter()
    apath = Path(aircraft_path)
    aircraft, aircraft_text = read_aircraft(apath)  # one read: the text hashed and stored is the one validated
    grid = load_grid(grid_path, aircraft)
    if workers is not None and (isinstance(workers, bool) or not 1 <= int(workers) <= 1024):
        raise InputRangeError(f"--workers: {workers}; expected 1..1024 processes")
    n_workers = int(workers) if workers is not None else _n_cores()
    out = Path(out)
    _check_out(out)
    _h5py()
    parts = out.with_name(out.name + PARTS_SUFFIX)
    want = _manifest(aircraft_text, grid)
    _check_existing(out, parts, force)
    client = _dask_client(scheduler) if scheduler else None
    try:
        return _build(aircraft, aircraft_text, grid, out, parts, want, n_workers, client, scheduler, force, progress,
                      log, t_start)  # fmt: skip
    finally:
        if client is not None:
            client.close()


def _check_existing(out: Path, parts: Path, force: bool) -> None:
    if out.exists() and not force:
        if _is_complete_table(out):
            raise InputRangeError(f"--out: {str(out)!r} is a complete table already; expected a new file name, or "
                                  "--force to overwrite it")  # fmt: skip
        raise InputRangeError(f"--out: {str(out)!r} exists and is not a complete Q-SAM table; expected a new file "
                              "name, or --force to overwrite it")  # fmt: skip
    if parts.exists() and not parts.is_dir():
        raise InputRangeError(f"--out: {str(parts)!r} (the work folder) exists and is not a folder; expected to "
                              "create it")  # fmt: skip


def _key(u) -> tuple:
    return ("c", u.index) if isinstance(u, CheckUnit) else ("u", u.i_mu, u.i_alpha)


def _result_key(res: dict) -> tuple:
    return ("c", int(res["check_index"])) if "check_index" in res else ("u", int(res["i_mu"]), int(res["i_alpha"]))


def _build(aircraft, aircraft_text, grid, out, parts, want, n_workers, client, scheduler, force, progress, log,
           t_start) -> BuildSummary:  # fmt: skip
    nodes = grid.node_alpha_tpp() if grid.ridge else None
    units = [
        Unit(i, j, float(grid.mu[i]), float(grid.alpha_tpp[j]), tuple(float(c) for c in grid.ct), aircraft,
             grid.settings, grid.density, grid.speed_of_sound,
             node_alpha_tpp=() if nodes is None else tuple(float(x) for x in nodes[i, j]))
        for i in range(grid.mu.size) for j in range(grid.alpha_tpp.size)
    ]  # fmt: skip
    cunits = check_units(grid, aircraft)
    every = units + cunits
    n_ct = grid.ct.size
    expect = _expect(want, grid)
    with _lock(parts):  # before anything in the work folder is read, written or removed (--force too)
        if force:
            _clear_parts(parts)
        _odd_entries(parts, every)
        _prepare_manifest(parts, want)
        for stale in parts.glob(".*.tmp"):
            stale.unlink(missing_ok=True)
        todo = []
        damaged = []
        cpu = busy = 0.0
        for u in every:
            d, why = _read_any(parts, u, expect)
            if d is None:
                todo.append(u)
                if why != "missing":
                    damaged.append((u, why))
            del d
        for u, why in damaged[:N_DAMAGED_LOGGED]:
            log(f"tablegen build: unit file {u.name}.npz in {parts} {why}: computing it again")
        if len(damaged) > N_DAMAGED_LOGGED:
            log(f"tablegen build: ... and {len(damaged) - N_DAMAGED_LOGGED} more unit files to compute again")
        reused = len(every) - len(todo)
        todo_check = sum(isinstance(u, CheckUnit) for u in todo)
        if scheduler:
            executor = f"dask scheduler {scheduler}"
        elif n_workers > 1 and len(todo) > 1:
            executor = f"{min(n_workers, len(todo))} local processes"
        else:
            executor = "this process"
        checking = f" and {len(cunits)} check points" if cunits else ""
        axes_said = "(mu, alpha_TPP offset from the ridge, C_T)" if grid.ridge else "(mu, alpha_TPP, C_T)"
        log(f"tablegen build: {grid.name}: {grid.shape[0]} x {grid.shape[1]} x {grid.shape[2]} points "
            f"{axes_said} in {len(units)} units{checking}; {reused} done in {parts}, {len(todo)} to "
            f"compute on {executor}")  # fmt: skip
        done_points = (len(units) - (len(todo) - todo_check)) * n_ct + (len(cunits) - todo_check)
        bar = _Progress(grid.n_points + len(cunits), done_points, progress)
        try:
            if not todo:
                results: Iterable[dict] = ()
            elif scheduler:
                results = _run_dask(todo, client)
            elif n_workers > 1 and len(todo) > 1:
                results = _run_processes(todo, min(n_workers, len(todo)))
            else:
                results = _run_inline(todo)
            names = {_key(u): u.name for u in todo}
            for res in results:
                key = _result_key(res)
                _save_unit(parts, names[key], res, expect.fingerprint)
                cpu += float(res["cpu_s"])
                busy += float(res["wall_s"])
                bar.update(1 if key[0] == "c" else n_ct)
        finally:
            bar.close()
        tmp = parts / TMP_TABLE
        tmp.unlink(missing_ok=True)
        t_asm = time.perf_counter()
        counts = _assemble(tmp, grid, aircraft, aircraft_text, parts, units, expect)
        if cunits:
            _write_check(tmp, grid, cunits, parts, expect)
        t_asm = time.perf_counter() - t_asm
        open_table(tmp, cache_bytes=0).close()  # the header verifies (TableError otherwise) before it is published
        os.replace(tmp, out)
        _fsync_dir(out.parent)
        shutil.rmtree(parts, ignore_errors=True)  # still under the lock: no other build starts on a folder going away
    summary = BuildSummary(str(out), grid.name, grid.shape, (0, 0))
    import h5py

    node_alpha = grid.node_alpha_tpp()
    with h5py.File(out, "r") as f:
        summary.n_directions = (int(f["axes/azimuth"].size), int(f["axes/elevation"].size))
        st = f["state/status"][...]
        rs = f["state/reason"][...]
        for idx in zip(*np.nonzero(st == 2), strict=True):
            if len(summary.failures) < 20:
                reason = rs[idx]
                reason = reason.decode() if isinstance(reason, bytes) else str(reason)
                summary.failures.append({"mu": float(grid.mu[idx[0]]),
                                         "alpha_tpp_deg": round(math.degrees(node_alpha[tuple(idx)]), 6),
                                         "ct": float(grid.ct[idx[2]]), "reason": reason,
                                         **({"alpha_offset_deg": round(math.degrees(grid.alpha_tpp[idx[1]]), 6)}
                                            if grid.ridge else {})})  # fmt: skip
    if cunits:
        with open_table(out, cache_bytes=0) as t:
            summary.check = t.check_report()
        summary.check_points = len(cunits)
    summary.points_ok, summary.points_failed = counts["ok"], counts["failed"]
    summary.units_total, summary.units_computed, summary.units_reused = len(every), len(todo), reused
    summary.units_damaged = len(damaged)
    summary.executor = executor
    summary.wall_s = time.perf_counter() - t_start
    summary.assemble_s = t_asm
    summary.unit_wall_s = busy
    summary.cpu_s = cpu if todo else 0.0
    summary.file_bytes = out.stat().st_size
    return summary
