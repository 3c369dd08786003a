"""Grid files of the table build: a table's axes, atmosphere, point settings and check points, read and
validated (keys in docs/table-format.md, "Grid files").

:func:`load_grid` reads a grid file (or a shipped grid, ``configs/grids/<name>.toml``) into a :class:`Grid`;
every problem raises :class:`tablegen.errors.InputRangeError` naming the file, the key, the value and the
expectation, before anything is computed. Used by :mod:`tablegen.build` (docs/architecture.md §7).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from tablegen.aircraft import CONFIG_DIR, Aircraft
from tablegen.atmosphere import G0, isa
from tablegen.errors import InputRangeError
from tablegen.files import input_problem, read_toml
from tablegen.point import SOURCES, PointSettings
from tablegen.rotor.tpp import ALPHA_MAX, MU_MAX
from tablegen.table_format import DEFAULT_RIDGE_CAP_DEG, ridge_nodes
from tablegen.wake.loads import WakeOptions

__all__ = ["GRID_DIR", "CheckSpec", "Grid", "load_grid", "nominal_ct", "resolve_grid_path"]

#: Shipped grids: ``configs/grids/<name>.toml``, installed as package data.
GRID_DIR = CONFIG_DIR / "grids"
#: Largest grid accepted (points); refused before anything is computed.
MAX_POINTS = 100_000
#: Largest thrust coefficient accepted by the table point (tablegen.rotor.tpp.tpp_condition).
CT_MAX = 0.05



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
#: Largest number of check points x directions (8 MB of float64 per array of the check; a default-grid build's
#: check is 400 x 100).
MAX_CHECK_DIRECTION_STATES = 1_000_000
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
    for key, v in (("name", name), ("description", description)):  # stored as HDF5 strings: no NUL, no control
        if any(ord(ch) < 32 and ch not in "\t" for ch in v) or "\x7f" in v:
            raise InputRangeError(f"{where}: {key}: {v!r}; expected text without control characters")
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
    mu, alpha, ct, ct0, cap = _grid_axes(where, axes, aircraft, rho)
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
    if check is not None:
        n_cells = math.prod(max(n - 1, 1) for n in (mu.size, alpha.size, ct.size)) if check.cell_centres else 0
        if n_cells + check.points > MAX_CHECK_POINTS:
            raise InputRangeError(f"{where}: check: {n_cells} cell centres + {check.points} points; expected at "
                                  f"most {MAX_CHECK_POINTS} check points")  # fmt: skip
        n_dirs = (n_cells + check.points) * check.directions
        if n_dirs > MAX_CHECK_DIRECTION_STATES:
            raise InputRangeError(f"{where}: check: {n_cells + check.points} check points x {check.directions} "
                                  f"directions = {n_dirs}; expected at most {MAX_CHECK_DIRECTION_STATES} (the "
                                  "check's arrays and its direct points grow with it)")  # fmt: skip
    return Grid(name, str(p), text, mu, alpha, ct, float(alt), float(dt), rho, c, ct0, settings, description,
                bool(source_harmonics), check, cap)  # fmt: skip


def _grid_axes(where: str, axes: dict, aircraft: Aircraft, rho: float):
    """The ``[axes]`` of a grid file, validated: ``(mu, alpha [rad], C_T, nominal C_T, ridge cap [rad] or None)``;
    alpha is alpha_TPP, or in a ridge-aligned grid the offsets from the zero-inflow angle."""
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
    return mu, alpha, ct, ct0, cap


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

