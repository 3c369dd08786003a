"""Reader of a Q-SAM noise table (HDF5, format version 2, and 1 without checksums; layout in
docs/table-format.md, reader in docs/table-format.md, "Reading a table").

The online service imports this module: it uses numpy and h5py only (and ``tablegen.errors``), opens and
validates a table once, keeps the small arrays (axes, rotor state, status) in memory and reads the large ones
(a grid point's sphere of one source and metric, or its 40 harmonics) lazily through a bounded LRU cache.

Integrity (docs/table-format.md, "Integrity"): a version-2 table carries a CRC-32 of every attribute and every
small dataset (``checksums_json``, verified at open) and of every grid point's sphere (``/checksums/...``,
verified when the point is first read into the cache, or by :meth:`Table.verify` for the whole file). The
values of an ok point are checked when it is read (finite levels, finite mean squares >= 0). A version-1
table has no checksums: it is opened with a :class:`TableWarning` (its values are still checked), or refused
with ``require_checksums=True``.

Interpolation (re-derived, not from the seed; the choices are argued in docs/table-format.md, "Reading a table"):

- in the rotor state (mu, alpha_TPP, C_T): trilinear over the 8 grid points around the state. Outside the
  grid the state is clamped to the grid and the result says so (``outside_envelope``, ``side`` per axis);
  nothing is extrapolated. A corner point whose status is "failed" (and whose weight is not zero) makes the
  whole result NaN with ``failed_point`` set: a failed point is never mixed silently with its neighbours;
- on the sphere: bilinear in azimuth (periodic: between the last azimuth and 360 deg it interpolates toward
  the first) and elevation; each pole is one point (its row of the file is averaged over azimuth when read,
  so the level at the pole does not depend on the azimuth asked for);
- levels [dB, dBA] are interpolated in dB (the usual practice for noise hemispheres: levels of neighbouring
  conditions differ by decibels, their mean squares by factors); the 40 harmonic mean squares are
  interpolated as 10 log10 of the mean square and converted back (a geometric, not an arithmetic, mean);
- the rotor state (lambda_TPP, theta0, ..., miss_distance) is interpolated linearly, with the same clamping
  and failed-point rule.

Example::

    from tablegen.table import open_table

    with open_table("tables/bell206b3.h5") as t:
        d = t.directions(np.radians([180.0, 140.0]), np.radians([-30.0, -30.0]))  # reusable
        r = t.level(0.15, np.radians(4.0), 0.0033, d, metric="bvispl_db")
        r.values, r.outside_envelope, r.failed_point
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import threading
import time
import warnings
import zlib
from bisect import bisect_right
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tablegen.errors import InputRangeError, TableError
from tablegen.files import input_problem

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "METRIC_ALIASES",
    "STATE_NAMES",
    "Lookup",
    "SphereIndex",
    "Table",
    "TableWarning",
    "header_digests",
    "open_table",
    "point_checksum",
]

#: The ``format`` root attribute of a Q-SAM table.
FORMAT = "qsam-table"
#: The format version tablegen build writes and this reader verifies (2: with checksums).
FORMAT_VERSION = 2
#: Format versions this reader opens: 2, and 1 (no checksums: with a TableWarning, or refused when
#: ``require_checksums``).
READ_VERSIONS = (1, 2)
#: Root attribute (version 2): JSON ``{"algorithm": "crc32", "digests": {item: 8 hex digits}}`` over every
#: attribute but itself and every dataset but the points' (see :func:`header_digests`).
CHECKSUMS_ATTR = "checksums_json"
#: Group (version 2) of the per-point CRC-32 datasets: ``/checksums/levels/<source>/<metric>`` and
#: ``/checksums/harmonics/<source>``, uint32 (n_mu, n_alpha, n_ct) (see :func:`point_checksum`).
CHECKSUM_GROUP = "checksums"
CHECKSUM_ALGORITHM = "crc32"
#: Top-level groups whose datasets are checked point by point, not as a whole at open.
POINT_GROUPS = ("levels", "harmonics")
#: Rotor-state datasets under ``/state`` (besides ``status`` and ``reason``).
STATE_NAMES = ("lambda_tpp", "lambda_i", "theta0", "A1", "B1", "a0", "airspeed", "thrust", "miss_distance")
#: Short metric names accepted besides the file's (``tablegen plot --metric``).
METRIC_ALIASES = {"oaspl": "oaspl_db", "lf": "lf_db", "bvispl": "bvispl_db", "dba": "oaspl_dba"}
#: Default bound of the point cache [bytes]: 64 MiB holds about 6,000 level spheres of 72 x 37 directions or
#: about 150 harmonic spheres (72 x 37 x 40 float32).
DEFAULT_CACHE_BYTES = 64 * 2**20
#: Up to this many directions are indexed on Python floats (:meth:`Table.directions`).
SMALL_DIRECTIONS = 16
DIRECTIONS_NOT_FINITE = "directions: azimuth and elevation must be finite numbers [rad]"


def _elevation_error(bad):
    raise InputRangeError(f"elevation: {math.degrees(bad):.6g} deg; expected -90 to +90 deg")
#: Reference pressure of the harmonic levels [Pa].
P_REF = 20e-6
#: Floor of a harmonic mean square before its logarithm is taken [Pa^2] (-246 dB: a harmonic that is exactly 0).
MS_FLOOR = 1e-30

AXES = ("mu", "alpha_tpp", "ct", "azimuth", "elevation")
_AXIS_UNITS = {"mu": "1", "alpha_tpp": "rad", "ct": "1", "azimuth": "rad", "elevation": "rad"}
STATUS_OK, STATUS_FAILED = 1, 2
#: Root attributes every table carries (version 2 adds checksums_json) (docs/table-format.md).
REQUIRED_ATTRS = (
    "format", "format_version", "complete", "created_utc", "code_version", "aircraft_name", "aircraft_toml",
    "aircraft_sha256", "grid_name", "grid_toml", "point_settings_json", "reference_radius_m", "density_kg_m3",
    "speed_of_sound_m_s", "n_blades", "bpf_hz", "rotor_radius_m", "tip_speed_m_s", "nominal_ct", "sources",
    "metrics", "n_harmonics", "bands_json",
)  # fmt: skip
_ANGLE_TOL = 1e-9
REBUILD = "rebuild it with tablegen build"


class TableWarning(UserWarning):
    """A table that can be used but not verified (format version 1: no checksums)."""


def point_checksum(values) -> int:
    """CRC-32 of one grid point's sphere (levels (n_az, n_el) or harmonics (n_az, n_el, 40)) as float32
    little-endian bytes in C order: the value stored in ``/checksums/...`` (docs/table-format.md)."""
    return zlib.crc32(np.ascontiguousarray(values, dtype="<f4"))


def _attr_bytes(v) -> bytes:
    return json.dumps(_plain(v), ensure_ascii=False).encode("utf-8")


def _dataset_bytes(ds) -> bytes:
    import h5py

    if h5py.check_string_dtype(ds.dtype) is not None:
        v = np.asarray(ds.asstr()[()], dtype=object)
        return json.dumps({"shape": list(v.shape), "values": [str(x) for x in v.ravel()]},
                          ensure_ascii=False).encode("utf-8")  # fmt: skip
    a = np.asarray(ds[()])
    a = np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<"))
    return f"{a.dtype.str}{a.shape}".encode() + a.tobytes()


def header_digests(f) -> dict:
    """CRC-32 (8 hex digits) of every attribute of an open h5py file but ``checksums_json`` and of every
    dataset but the points' (``/levels``, ``/harmonics``: those are checked point by point).

    Keys: ``/@name`` for a root attribute, ``/axes/mu`` for a dataset, ``/axes/mu@unit`` for an attribute of
    an object. An attribute is hashed as the JSON of its plain value, a numeric dataset as its little-endian
    dtype, shape and bytes, a string dataset as the JSON of its shape and strings.
    """
    out = {}

    def add_attrs(path, obj):
        for k in obj.attrs:
            if path == "/" and k == CHECKSUMS_ATTR:
                continue
            out[f"{path}@{k}"] = f"{zlib.crc32(_attr_bytes(obj.attrs[k])):08x}"

    add_attrs("/", f)

    def visit(name, obj):
        path = "/" + name
        add_attrs(path, obj)
        if hasattr(obj, "shape") and name.split("/", 1)[0] not in POINT_GROUPS:
            out[path] = f"{zlib.crc32(_dataset_bytes(obj)):08x}"

    f.visititems(visit)
    return out


def _item(key: str) -> str:
    """A :func:`header_digests` key in words."""
    path, _, attr = key.partition("@")
    if not attr:
        return f"dataset {path}"
    return f"root attribute {attr}" if path == "/" else f"attribute {attr!r} of {path}"


#: Floor of the stored levels and harmonic levels when read [dB re 20 uPa] (see Table._slab).
LEVEL_FLOOR_DB = 0.0


def _text(v) -> str:
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if isinstance(v, np.ndarray) and v.shape == ():
        return _text(v[()])
    return str(v)


def _names(v) -> tuple[str, ...]:
    if isinstance(v, str | bytes):
        return (_text(v),)
    return tuple(_text(x) for x in np.asarray(v).ravel())


def _plain(v):
    """An HDF5 attribute as a plain Python value (str, int, float, bool, list)."""
    if isinstance(v, bytes | str):
        return _text(v)
    if isinstance(v, np.ndarray):
        if v.dtype.kind in "OSU":
            return [_text(x) for x in v.ravel()]
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v


@dataclass(frozen=True)
class SphereIndex:
    """Precomputed bilinear interpolation of a set of directions on the table sphere (reusable across calls).

    ``index`` (n, 4) flat indices ``i_az * n_el + i_el`` of the four surrounding grid directions,
    ``weight`` (n, 4) their weights (summing to 1), ``shape`` the shape of the directions as given.
    """

    index: np.ndarray
    weight: np.ndarray
    shape: tuple

    def __len__(self) -> int:
        return self.index.shape[0]


@dataclass(frozen=True)
class Lookup:
    """Result of one table look-up at a rotor state.

    Attributes
    ----------
    values : ndarray
        The interpolated quantity: levels [dB/dBA] in the shape of the directions; harmonic mean squares
        [Pa^2] with a last axis of 40; the full sphere (n_az, n_el); or, for :meth:`Table.state`, a dict of
        the rotor-state values. NaN where ``failed_point``.
    mu, alpha_tpp, ct : float
        The state the table was read at (the requested one clamped to the grid) [-, rad, -].
    requested : tuple of float
        The requested (mu, alpha_tpp, ct).
    side : tuple of int
        Per axis (mu, alpha_tpp, ct): -1 below the grid, +1 above it (clamped), 0 inside.
    outside_envelope : bool
        Any axis clamped.
    failed_point : bool
        A grid point used (weight > 0) has status "failed": ``values`` are NaN.
    failed_corners : tuple
        Indices (i_mu, i_alpha, i_ct) of those failed points.
    """

    values: object
    mu: float
    alpha_tpp: float
    ct: float
    requested: tuple
    side: tuple
    outside_envelope: bool
    failed_point: bool
    failed_corners: tuple = ()

    @property
    def outside(self) -> dict:
        """The clamped axes and their side, e.g. ``{"ct": +1}`` (empty inside the grid)."""
        return {a: s for a, s in zip(AXES[:3], self.side, strict=True) if s}


@dataclass(frozen=True)
class _Where:
    """Trilinear weights at one state (the 8 corners, zero weights dropped)."""

    corners: tuple  # ((flat point index, weight), ...)
    clamped: tuple
    requested: tuple
    side: tuple
    failed: tuple = field(default=())


class _LRU:
    """A least-recently-used cache bounded in bytes (and thread-safe)."""

    def __init__(self, max_bytes: int):
        self.max_bytes = int(max_bytes)
        self.nbytes = 0
        self.hits = 0
        self.misses = 0
        self._d: OrderedDict = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key):
        with self._lock:
            v = self._d.get(key)
            if v is not None:
                self._d.move_to_end(key)
                self.hits += 1
            else:
                self.misses += 1
            return v

    def put(self, key, value: np.ndarray):
        with self._lock:
            if key in self._d or value.nbytes > self.max_bytes:
                return
            self._d[key] = value
            self.nbytes += value.nbytes
            while self.nbytes > self.max_bytes:
                _, old = self._d.popitem(last=False)
                self.nbytes -= old.nbytes

    def clear(self):
        with self._lock:
            self._d.clear()
            self.nbytes = 0

    def __len__(self) -> int:
        return len(self._d)


class Table:
    """An open, validated Q-SAM table. Use :func:`open_table` (or ``Table(path)``), preferably as a context
    manager; :meth:`close` closes the file.

    Attributes (read at open)
    -------------------------
    path : Path
    mu, alpha_tpp, ct, azimuth, elevation : (n,) float64 axes [-, rad, -, rad, rad]
    shape : (n_mu, n_alpha, n_ct, n_az, n_el)
    sources, metrics : tuple of str
    n_harmonics : int
    status : (n_mu, n_alpha, n_ct) int8 (1 ok, 2 failed); ``reasons`` the same shape, str ("" when ok)
    state_arrays : dict name -> (n_mu, n_alpha, n_ct) float64 (lambda_tpp, ..., miss_distance)
    attrs : dict of every root attribute as plain Python values
    reference_radius : float, the sphere radius r_ref [m]
    format_version : int (2, or 1 for a table without checksums)
    checksums : bool, the table carries checksums (version 2): the header was verified at open and each point
        is verified when first read (``require_checksums=True`` refuses a version-1 table)
    """

    def __init__(self, path, cache_bytes: int = DEFAULT_CACHE_BYTES, *, require_checksums: bool = False):
        try:
            import h5py
        except ImportError:
            raise TableError("reading a table needs h5py, which is not installed: pip install 'qsam[table]'") from None

        self.path = Path(path)
        name = str(path)
        if not self.path.exists() and not os.path.lexists(self.path):  # (a symlink loop: input_problem says so)
            raise TableError(f"table {name!r}: no such file; expected a Q-SAM table (.h5) written by tablegen build")
        why = input_problem(self.path)  # by stat: a FIFO is never opened (h5py would wait for a writer forever)
        if why is not None:
            raise TableError(f"table {name!r}: {why}; expected a Q-SAM table file (.h5)")
        if not isinstance(cache_bytes, int | np.integer) or cache_bytes < 0:
            raise InputRangeError(f"cache_bytes: {cache_bytes!r}; expected an integer >= 0 [bytes]")
        try:
            self._f = h5py.File(self.path, "r")
        except (OSError, RuntimeError) as exc:
            kind = "truncated or damaged HDF5 file" if h5py.is_hdf5(self.path) else "not an HDF5 file"
            msg = str(exc).split("(", 1)[0].strip().rstrip(",")
            raise TableError(f"table {name!r}: {kind} ({msg}); expected a Q-SAM table written by tablegen "
                             "build") from None
        try:
            self._read_header(name, require_checksums)
        except TableError:
            self._f.close()
            raise
        except (OSError, KeyError, ValueError, TypeError, RuntimeError) as exc:  # h5py on damaged metadata
            self._f.close()
            raise TableError(f"table {name!r}: unreadable ({type(exc).__name__}: {exc}); expected a complete "
                             f"{FORMAT} version {FORMAT_VERSION} file") from None
        self._cache = _LRU(cache_bytes)
        self._where_memo: tuple | None = None
        if not self.checksums:
            warnings.warn(TableWarning(
                f"table {name!r}: format_version 1 carries no checksums, so damage to its data cannot be detected "
                f"(the values of each point are still checked when read); {REBUILD} for a verified table"),
                stacklevel=3)  # fmt: skip

    # ---------------------------------------------------------------------------------------------- opening
    def _read_header(self, name: str, require_checksums: bool) -> None:
        f = self._f
        a = f.attrs
        fmt = _text(a["format"]) if "format" in a else None
        if fmt != FORMAT:
            found = "no 'format' attribute" if fmt is None else f"format {fmt!r}"
            raise TableError(f"table {name!r}: not a Q-SAM table ({found}); expected format {FORMAT!r}")
        ver = _plain(a["format_version"]) if "format_version" in a else None
        if not (isinstance(ver, int) and not isinstance(ver, bool) and ver in READ_VERSIONS):
            raise TableError(f"table {name!r}: format_version {ver!r} is not supported; this reader supports "
                             f"format_version {FORMAT_VERSION} (and 1, without checksums)")
        self.format_version = ver
        #: whether the table carries checksums (format version 2): verified at open and at each point's first read
        self.checksums = ver >= 2
        if not self.checksums and require_checksums:
            raise TableError(f"table {name!r}: format_version 1 carries no checksums, so its data cannot be "
                             f"verified; expected format_version {FORMAT_VERSION}: {REBUILD}")
        complete = _plain(a["complete"]) if "complete" in a else None
        if complete is not True and not (isinstance(complete, int) and complete == 1):
            found = "no 'complete' attribute" if complete is None else f"complete = {complete!r}"
            raise TableError(f"table {name!r}: incomplete ({found}); the build did not finish, expected "
                             "complete = True")
        missing = [k for k in (*REQUIRED_ATTRS, *((CHECKSUMS_ATTR,) if self.checksums else ())) if k not in a]
        if missing:
            raise TableError(f"table {name!r}: root attribute(s) {', '.join(missing)} missing; expected every "
                             f"attribute of format version {ver}")
        self.attrs = {k: _plain(v) for k, v in a.items()}
        # axes
        axes = {}
        for ax in AXES:
            key = f"axes/{ax}"
            if key not in f or not hasattr(f[key], "shape"):
                raise TableError(f"table {name!r}: dataset /{key} missing; expected the five axes "
                                 f"{', '.join(AXES)}")
            ds = f[key]
            unit = _text(ds.attrs.get("unit", ""))
            if unit != _AXIS_UNITS[ax]:
                raise TableError(f"table {name!r}: /{key} has unit {unit!r}; expected {_AXIS_UNITS[ax]!r}")
            v = np.asarray(ds[()], dtype=np.float64)
            if v.ndim != 1 or v.size < 1 or not np.all(np.isfinite(v)) or np.any(np.diff(v) <= 0):
                raise TableError(f"table {name!r}: /{key} (shape {v.shape}) is not a finite, strictly increasing "
                                 "1-D axis")
            axes[ax] = v
        az, el = axes["azimuth"], axes["elevation"]
        if az[0] < -_ANGLE_TOL or az[-1] >= 2 * math.pi - _ANGLE_TOL or az.size < 2:
            raise TableError(f"table {name!r}: /axes/azimuth spans {az[0]:g}..{az[-1]:g} rad with {az.size} "
                             "values; expected at least 2 in [0, 2 pi)")
        if abs(el[0] + 0.5 * math.pi) > _ANGLE_TOL or abs(el[-1] - 0.5 * math.pi) > _ANGLE_TOL or el.size < 3:
            raise TableError(f"table {name!r}: /axes/elevation spans {el[0]:g}..{el[-1]:g} rad; expected -pi/2 "
                             "to +pi/2 with both poles")
        self.mu, self.alpha_tpp, self.ct, self.azimuth, self.elevation = (axes[k] for k in AXES)
        self.shape = tuple(axes[k].size for k in AXES)
        n3 = self.shape[:3]
        # names
        self.sources = _names(self.attrs["sources"])
        self.metrics = _names(self.attrs["metrics"])
        self.n_harmonics = int(self.attrs["n_harmonics"])
        self.reference_radius = float(self.attrs["reference_radius_m"])
        if not (math.isfinite(self.reference_radius) and self.reference_radius > 0):
            raise TableError(f"table {name!r}: reference_radius_m = {self.reference_radius!r}; expected > 0 m")
        self._ds = {}
        for s in self.sources:
            for m in self.metrics:
                self._ds[("levels", s, m)] = self._dataset(name, f"levels/{s}/{m}", self.shape)
            self._ds[("harmonics", s, None)] = self._dataset(name, f"harmonics/{s}", (*self.shape, self.n_harmonics))
        # rotor state, status, reasons (small: read now)
        self.state_arrays = {k: np.asarray(self._dataset(name, f"state/{k}", n3)[()], dtype=np.float64)
                             for k in STATE_NAMES}  # fmt: skip
        status = np.asarray(self._dataset(name, "state/status", n3)[()])
        bad = ~np.isin(status, (STATUS_OK, STATUS_FAILED))
        if np.any(bad):
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            raise TableError(f"table {name!r}: /state/status is {int(status[idx])} at point {idx}; expected 1 (ok) "
                             "or 2 (failed) everywhere in a complete table")
        self.status = status.astype(np.int8)
        self._status_flat = self.status.ravel().tolist()
        rds = self._dataset(name, "state/reason", n3)
        self.reasons = np.asarray(rds.asstr()[()] if rds.dtype.kind == "O" else rds[()].astype(str), dtype=object)
        self._point_crc = None
        if self.checksums:
            self._point_crc = {}
            for key in self._ds:
                kind, s, m = key
                path = f"{CHECKSUM_GROUP}/{kind}/{s}" + (f"/{m}" if m else "")
                ds = self._dataset(name, path, n3)
                if ds.dtype != np.uint32:
                    raise TableError(f"table {name!r}: dataset /{path} has type {ds.dtype}; expected uint32 "
                                     "CRC-32 values")
                self._point_crc[key] = np.asarray(ds[()], dtype=np.uint32).ravel().tolist()
            self._verify_header(name)
        ok = self.status == STATUS_OK
        for k, v in self.state_arrays.items():
            # miss_distance is NaN at an ok point where no vortex crosses the blade
            bad = ok & (np.isinf(v) if k == "miss_distance" else ~np.isfinite(v))
            if np.any(bad):
                idx = tuple(int(i) for i in np.argwhere(bad)[0])
                raise TableError(f"table {name!r}: /state/{k} is {float(v[idx])!r} at point {idx}, an ok point "
                                 "(status 1); expected a finite value")
        # precomputed for the per-call path
        self._axes3 = [self.mu.tolist(), self.alpha_tpp.tolist(), self.ct.tolist()]
        self._strides = (n3[1] * n3[2], n3[2], 1)
        n_az, n_el = self.shape[3:]
        self._az_ext = np.append(az, az[0] + 2 * math.pi)
        self._n_az, self._n_el = n_az, n_el
        self._az_list, self._el_list = self._az_ext.tolist(), np.asarray(self.elevation, float).tolist()

    def _verify_header(self, name: str) -> None:
        """Every attribute and small dataset against ``checksums_json`` (version 2)."""
        try:
            stored = json.loads(_text(self._f.attrs[CHECKSUMS_ATTR]))
            good = (isinstance(stored, dict) and stored.get("algorithm") == CHECKSUM_ALGORITHM
                    and isinstance(stored.get("digests"), dict))  # fmt: skip
        except (ValueError, RecursionError):
            good = False
        if not good:
            raise TableError(f"table {name!r}: root attribute {CHECKSUMS_ATTR} is not the checksum record tablegen "
                             f"build writes (damaged?); expected a JSON object with algorithm "
                             f"{CHECKSUM_ALGORITHM!r} and its digests: {REBUILD}")
        want = stored["digests"]
        have = header_digests(self._f)
        for key, crc in have.items():
            if key not in want:
                raise TableError(f"table {name!r}: {_item(key)} is not covered by the table's checksums (added "
                                 "after the build?); expected only what tablegen build writes")
            if want[key] != crc:
                raise TableError(f"table {name!r}: {_item(key)} does not match its checksum (crc32 {crc} read, "
                                 f"{want[key]!s:.8} stored); the file is damaged or was changed after the build: "
                                 f"{REBUILD}")
        for key in want:
            if key not in have:
                raise TableError(f"table {name!r}: {_item(key)} missing; expected every item of the table's "
                                 f"checksums: {REBUILD}")

    def _dataset(self, name, key, shape):
        f = self._f
        if key not in f or not hasattr(f[key], "shape"):
            raise TableError(f"table {name!r}: dataset /{key} missing; expected it in a {FORMAT} version "
                             f"{FORMAT_VERSION} file")
        ds = f[key]
        if tuple(ds.shape) != tuple(shape):
            raise TableError(f"table {name!r}: dataset /{key} has shape {tuple(ds.shape)}; expected {tuple(shape)}")
        return ds

    def close(self) -> None:
        """Close the file (the cached points stay usable only through a new :class:`Table`)."""
        self._cache.clear()
        try:
            self._f.close()
        except Exception:  # pragma: no cover - h5py at interpreter shutdown
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self) -> str:
        return f"Table({str(self.path)!r}, shape={self.shape})"

    # --------------------------------------------------------------------------------------------- metadata
    @property
    def provenance(self) -> dict:
        """Where the table comes from: aircraft (name, TOML text, sha256 and whether it matches the text),
        grid (name, TOML), point settings (parsed), reference radius, atmosphere, rotor, code version, time."""
        a = self.attrs
        toml = str(a["aircraft_toml"])
        try:
            settings = json.loads(a["point_settings_json"])
        except (TypeError, ValueError):
            settings = None
        try:
            bands = json.loads(a["bands_json"])
        except (TypeError, ValueError):
            bands = None
        return {
            "aircraft_name": a["aircraft_name"],
            "aircraft_sha256": a["aircraft_sha256"],
            "aircraft_sha256_matches": hashlib.sha256(toml.encode("utf-8")).hexdigest() == a["aircraft_sha256"],
            "aircraft_toml": toml,
            "grid_name": a["grid_name"],
            "grid_toml": a["grid_toml"],
            "point_settings": settings,
            "bands": bands,
            "reference_radius_m": self.reference_radius,
            "density_kg_m3": float(a["density_kg_m3"]),
            "speed_of_sound_m_s": float(a["speed_of_sound_m_s"]),
            "n_blades": int(a["n_blades"]),
            "bpf_hz": float(a["bpf_hz"]),
            "rotor_radius_m": float(a["rotor_radius_m"]),
            "tip_speed_m_s": float(a["tip_speed_m_s"]),
            "nominal_ct": float(a["nominal_ct"]),
            "code_version": a["code_version"],
            "created_utc": a["created_utc"],
        }

    def status_counts(self, n_reasons: int = 5) -> dict:
        """``{"points", "ok", "failed", "failed_first": [{"index", "mu", "alpha_tpp", "ct", "reason"}, ...]}``
        (the first ``n_reasons`` failed points in file order)."""
        failed = np.argwhere(self.status == STATUS_FAILED)
        first = [{"index": [int(i) for i in ijk], "mu": float(self.mu[ijk[0]]),
                  "alpha_tpp": float(self.alpha_tpp[ijk[1]]), "ct": float(self.ct[ijk[2]]),
                  "reason": str(self.reasons[tuple(ijk)])} for ijk in failed[:n_reasons]]  # fmt: skip
        return {"points": int(self.status.size), "ok": int(np.sum(self.status == STATUS_OK)),
                "failed": int(failed.shape[0]), "failed_first": first}  # fmt: skip

    @property
    def cache_info(self) -> dict:
        """``{"entries", "bytes", "max_bytes", "hits", "misses"}`` of the point cache."""
        c = self._cache
        return {"entries": len(c), "bytes": c.nbytes, "max_bytes": c.max_bytes, "hits": c.hits, "misses": c.misses}

    def metric_name(self, metric: str) -> str:
        """The file's name of a metric ("bvispl" -> "bvispl_db"); refuses a metric the table does not have."""
        m = METRIC_ALIASES.get(metric, metric)
        if m not in self.metrics:
            raise InputRangeError(f"metric: {metric!r} is not in table {str(self.path)!r}; expected one of "
                                  f"{', '.join(self.metrics)} (or {', '.join(METRIC_ALIASES)})")
        return m

    def _source(self, source: str) -> str:
        if source not in self.sources:
            raise InputRangeError(f"source: {source!r} is not in table {str(self.path)!r}; expected one of "
                                  f"{', '.join(self.sources)}")
        return source

    # ------------------------------------------------------------------------------------------ grid points
    def _slab(self, kind: str, source: str, metric, flat: int) -> np.ndarray:
        """One grid point's sphere, flat: (n_az * n_el,) levels [dB] or (n_az * n_el, 40) harmonics as
        10 log10(ms / p_ref^2) [dB]; the pole rows averaged over azimuth; cached (LRU, bounded in bytes)."""
        key = (kind, source, metric, flat)
        v = self._cache.get(key)
        if v is not None:
            return v
        a, problem = self._read_point(kind, source, metric, flat)
        if problem:
            raise TableError(f"table {str(self.path)!r}: {problem}")
        if kind == "harmonics":
            with np.errstate(invalid="ignore"):
                a = (10.0 * np.log10(np.maximum(a, np.float32(MS_FLOOR)) / np.float32(P_REF**2))).astype(np.float32)
        with np.errstate(invalid="ignore"):
            # levels below 0 dB at r_ref are inaudible; flooring them bounds the interpolation in dB toward the
            # silent axis of a hovering rotor (about -180 dB at the poles at mu = 0; docs/table-format.md)
            a = np.maximum(a, np.float32(LEVEL_FLOOR_DB), out=a)  # NaN stays NaN
        with np.errstate(invalid="ignore"):
            a[:, 0] = a[:, 0].mean(axis=0)
            a[:, -1] = a[:, -1].mean(axis=0)
        a = a.reshape(self._n_az * self._n_el, *a.shape[2:])
        a.setflags(write=False)
        self._cache.put(key, a)
        return a

    def _read_point(self, kind: str, source: str, metric, flat: int):
        """One grid point's sphere as stored (float32, (n_az, n_el[, 40])), verified: its CRC-32 (version 2)
        and, at an ok point, finite values (and mean squares >= 0). Returns ``(array, None)`` or
        ``(None, what is wrong)`` (a phrase naming the dataset and the point)."""
        i, rest = divmod(flat, self._strides[0])
        j, k = divmod(rest, self._strides[1])
        ds = self._ds[(kind, source, metric)]

        def where():
            return (f"{ds.name} at point ({i}, {j}, {k}) (mu {self.mu[i]:.6g}, alpha_TPP "
                    f"{math.degrees(self.alpha_tpp[j]):.6g} deg, C_T {self.ct[k]:.6g})")  # fmt: skip

        try:
            a = np.ascontiguousarray(ds[i, j, k], dtype="<f4")
        except (OSError, ValueError, RuntimeError) as exc:
            return None, f"cannot read {where()} ({exc}); the file is damaged: {REBUILD}"
        if self._point_crc is not None:
            want = self._point_crc[(kind, source, metric)][flat]
            got = zlib.crc32(a)
            if got != want:
                return None, (f"{where()} does not match its checksum (crc32 {got:08x} read, {want:08x} stored); "
                              f"the file is damaged or was changed after the build: {REBUILD}")
        if self._status_flat[flat] == STATUS_OK:
            bad = ~np.isfinite(a)
            if kind == "harmonics" and not bad.any():
                bad = a < 0
            if bad.any():
                what = "mean squares >= 0 Pa^2" if kind == "harmonics" else "levels"
                pos = tuple(int(x) for x in np.argwhere(bad)[0])
                return None, (f"{where()}, an ok point (status 1), holds {float(a[pos])!r} at {list(pos)}; "
                              f"expected finite {what}: {REBUILD}")
        return a, None

    def verify(self) -> dict:
        """Read and check every grid point's sphere of every dataset (levels and harmonics, every source): its
        CRC-32 and, at ok points, its values (the header was verified at open). Bypasses the cache.

        Returns ``{"points", "datasets", "spheres", "seconds"}``; raises :class:`TableError` naming the bad
        datasets and points (the first three, and how many), or for a version-1 table (nothing to verify
        against).
        """
        name = str(self.path)
        if not self.checksums:
            raise TableError(f"table {name!r}: format_version 1 carries no checksums, so its data cannot be "
                             f"verified; expected format_version {FORMAT_VERSION}: {REBUILD}")
        t0 = time.perf_counter()
        n_points = len(self._status_flat)
        problems = []
        for kind, s, m in self._ds:
            for flat in range(n_points):
                _, problem = self._read_point(kind, s, m, flat)
                if problem:
                    problems.append(problem.removesuffix(f": {REBUILD}"))
        n = n_points * len(self._ds)
        if problems:
            more = f"; and {len(problems) - 3} more" if len(problems) > 3 else ""
            raise TableError(f"table {name!r}: {len(problems)} of {n} point spheres are bad: "
                             f"{'; '.join(problems[:3])}{more}; {REBUILD}")
        return {"points": n_points, "datasets": len(self._ds), "spheres": n,
                "seconds": round(time.perf_counter() - t0, 3)}  # fmt: skip

    def preload(self, *, source: str = "total", metrics=("bvispl_db",), max_bytes: int | None = None) -> dict:
        """Read every good grid point's harmonics (and the levels of ``metrics``) of ``source`` into the point
        cache, in grid order, until ``max_bytes`` (default: the cache's bound) would be exceeded.

        A live service calls it once at start-up so that a state entering a new grid cell does not wait for
        eight sphere reads from the file (about 1 ms each). Returns ``{"points", "of", "bytes", "seconds"}``.
        """
        s = self._source(source)
        ms = [self.metric_name(m) for m in metrics]
        limit = self._cache.max_bytes if max_bytes is None else min(int(max_bytes), self._cache.max_bytes)
        per = self._n_az * self._n_el * 4 * (self.n_harmonics + len(ms))  # float32 bytes per point
        t0 = time.perf_counter()
        good = [f for f, st in enumerate(self._status_flat) if st == STATUS_OK]
        n = 0
        for flat in good:
            if self._cache.nbytes + per > limit:
                break
            self._slab("harmonics", s, None, flat)
            for m in ms:
                self._slab("levels", s, m, flat)
            n += 1
        return {"points": n, "of": len(good), "bytes": int(self._cache.nbytes),
                "seconds": round(time.perf_counter() - t0, 3)}

    def point(self, i: int, j: int, k: int, metric: str = "oaspl_db", source: str = "total") -> np.ndarray:
        """The stored sphere (n_az, n_el) of one grid point [dB] (pole rows averaged over azimuth)."""
        m, s = self.metric_name(metric), self._source(source)
        n = self.shape[:3]
        if not all(isinstance(x, int | np.integer) and 0 <= x < nx for x, nx in zip((i, j, k), n, strict=True)):
            raise InputRangeError(f"point: index ({i}, {j}, {k}); expected 0 <= index < {n}")
        flat = int(i) * self._strides[0] + int(j) * self._strides[1] + int(k)
        return self._slab("levels", s, m, flat).reshape(self._n_az, self._n_el)

    # ------------------------------------------------------------------------------------------- the state
    def _where(self, mu, alpha_tpp, ct) -> _Where:
        try:
            req = (float(mu), float(alpha_tpp), float(ct))
        except (TypeError, ValueError):
            raise InputRangeError(f"rotor state: ({mu!r}, {alpha_tpp!r}, {ct!r}); expected three numbers "
                                  "(mu, alpha_tpp [rad], ct)") from None
        memo = self._where_memo
        if memo is not None and memo[0] == req:
            return memo[1]
        idx, ts, clamped, side = [], [], [], []
        for name, x, ax in zip(AXES[:3], req, self._axes3, strict=True):
            if not math.isfinite(x):
                raise InputRangeError(f"{name}: {x!r}; expected a finite number")
            s = 0
            if x < ax[0]:
                x, s = ax[0], -1
            elif x > ax[-1]:
                x, s = ax[-1], 1
            n = len(ax)
            if n == 1:
                i, t = 0, 0.0
            else:
                i = min(max(bisect_right(ax, x) - 1, 0), n - 2)
                t = (x - ax[i]) / (ax[i + 1] - ax[i])
            idx.append(i)
            ts.append(t)
            clamped.append(x)
            side.append(s)
        s0, s1, _ = self._strides
        corners = []
        failed = []
        st = self._status_flat
        for di, wi in ((0, 1.0 - ts[0]), (1, ts[0])):
            if wi == 0.0:
                continue
            for dj, wj in ((0, 1.0 - ts[1]), (1, ts[1])):
                if wj == 0.0:
                    continue
                for dk, wk in ((0, 1.0 - ts[2]), (1, ts[2])):
                    if wk == 0.0:
                        continue
                    flat = (idx[0] + di) * s0 + (idx[1] + dj) * s1 + idx[2] + dk
                    corners.append((flat, wi * wj * wk))
                    if st[flat] != STATUS_OK:
                        failed.append((idx[0] + di, idx[1] + dj, idx[2] + dk))
        w = _Where(tuple(corners), tuple(clamped), req, tuple(side), tuple(failed))
        self._where_memo = (req, w)
        return w

    def _lookup(self, w: _Where, values) -> Lookup:
        return Lookup(values, w.clamped[0], w.clamped[1], w.clamped[2], w.requested, w.side, any(w.side),
                      bool(w.failed), w.failed)  # fmt: skip

    # ----------------------------------------------------------------------------------------- directions
    def directions(self, azimuth, elevation) -> SphereIndex:
        """Bilinear weights of directions in TPP axes (azimuth, elevation [rad], any broadcastable shapes;
        docs/frames.md), reusable across look-ups. Azimuth is periodic; elevation must lie in [-pi/2, pi/2]."""
        az, el = np.asarray(azimuth, dtype=np.float64), np.asarray(elevation, dtype=np.float64)
        if az.shape == el.shape and az.size <= SMALL_DIRECTIONS:
            return self._directions_small(az.ravel().tolist(), el.ravel().tolist(), az.shape)
        az, el = np.broadcast_arrays(az, el)
        shape = az.shape
        az, el = az.ravel(), el.ravel()
        if not (np.all(np.isfinite(az)) and np.all(np.isfinite(el))):
            raise InputRangeError(DIRECTIONS_NOT_FINITE)
        if el.size and (el.min() < -0.5 * math.pi - 1e-9 or el.max() > 0.5 * math.pi + 1e-9):
            _elevation_error(el[np.argmax(np.abs(el))])
        a_ext, e_ax = self._az_ext, self.elevation
        a0 = a_ext[0]
        a = np.mod(az - a0, 2 * math.pi) + a0
        ia = np.clip(np.searchsorted(a_ext, a, side="right") - 1, 0, self._n_az - 1)
        ta = np.clip((a - a_ext[ia]) / (a_ext[ia + 1] - a_ext[ia]), 0.0, 1.0)
        ia1 = np.where(ia + 1 == self._n_az, 0, ia + 1)
        e = np.clip(el, e_ax[0], e_ax[-1])
        ie = np.clip(np.searchsorted(e_ax, e, side="right") - 1, 0, self._n_el - 2)
        te = np.clip((e - e_ax[ie]) / (e_ax[ie + 1] - e_ax[ie]), 0.0, 1.0)
        n_el = self._n_el
        index = np.stack([ia * n_el + ie, ia1 * n_el + ie, ia * n_el + ie + 1, ia1 * n_el + ie + 1], axis=1)
        weight = np.stack([(1 - ta) * (1 - te), ta * (1 - te), (1 - ta) * te, ta * te], axis=1)
        return SphereIndex(index.astype(np.intp), weight, shape)

    def _directions_small(self, az, el, shape) -> SphereIndex:
        """:meth:`directions` for a few directions on Python floats (the live path: one state, a few observers;
        numpy's per-call overhead is 10x the arithmetic here). The same weights (tests/test_table.py)."""
        a_ext, e_ax = self._az_list, self._el_list
        n_az, n_el = self._n_az, self._n_el
        a0, e_lo, e_hi = a_ext[0], e_ax[0], e_ax[-1]
        index, weight = [], []
        isfinite = math.isfinite
        for x, y in zip(az, el, strict=True):
            if not (isfinite(x) and isfinite(y)):
                raise InputRangeError(DIRECTIONS_NOT_FINITE)
            if not -0.5 * math.pi - 1e-9 <= y <= 0.5 * math.pi + 1e-9:
                _elevation_error(y)
            a = (x - a0) % (2 * math.pi) + a0
            ia = min(max(bisect_right(a_ext, a) - 1, 0), n_az - 1)
            ta = min(max((a - a_ext[ia]) / (a_ext[ia + 1] - a_ext[ia]), 0.0), 1.0)
            ia1 = 0 if ia + 1 == n_az else ia + 1
            e = min(max(y, e_lo), e_hi)
            ie = min(max(bisect_right(e_ax, e) - 1, 0), n_el - 2)
            te = min(max((e - e_ax[ie]) / (e_ax[ie + 1] - e_ax[ie]), 0.0), 1.0)
            index.append((ia * n_el + ie, ia1 * n_el + ie, ia * n_el + ie + 1, ia1 * n_el + ie + 1))
            weight.append(((1 - ta) * (1 - te), ta * (1 - te), (1 - ta) * te, ta * te))
        return SphereIndex(np.array(index, dtype=np.intp).reshape(-1, 4), np.array(weight, float).reshape(-1, 4),
                           shape)  # fmt: skip

    def _dirs(self, azimuth, elevation) -> SphereIndex:
        if isinstance(azimuth, SphereIndex):
            return azimuth
        if elevation is None:
            raise InputRangeError("directions: give azimuth and elevation [rad], or a SphereIndex from "
                                  "Table.directions")
        return self.directions(azimuth, elevation)

    # ----------------------------------------------------------------------------------------- look-ups
    def level(self, mu, alpha_tpp, ct, azimuth, elevation=None, *, metric: str = "oaspl_db",
              source: str = "total") -> Lookup:
        """A level [dB or dBA] at a rotor state (mu [-], alpha_TPP [rad], C_T [-]) and directions.

        ``azimuth, elevation`` [rad] in TPP axes (broadcastable), or ``azimuth`` a :class:`SphereIndex` from
        :meth:`directions`. Trilinear in the state, bilinear on the sphere, in dB (module docstring).
        Returns a :class:`Lookup` whose ``values`` have the directions' shape.
        """
        m, s = self.metric_name(metric), self._source(source)
        d = self._dirs(azimuth, elevation)
        w = self._where(mu, alpha_tpp, ct)
        if w.failed:
            return self._lookup(w, np.full(d.shape, np.nan))
        acc = None
        for flat, wc in w.corners:
            v = self._slab("levels", s, m, flat)[d.index] * np.float64(wc)  # float64 accumulation
            acc = v if acc is None else acc + v
        out = np.einsum("nk,nk->n", acc, d.weight)
        return self._lookup(w, out.reshape(d.shape))

    def harmonics(self, mu, alpha_tpp, ct, azimuth, elevation=None, *, source: str = "total",
                  db: bool = False) -> Lookup:
        """Mean squares of BPF harmonics 1..40 [Pa^2] (or their levels [dB re 20 uPa] with ``db=True``) at a
        rotor state and directions; ``values`` have shape (*directions, 40). Interpolated in
        10 log10(mean square) and converted back."""
        s = self._source(source)
        d = self._dirs(azimuth, elevation)
        w = self._where(mu, alpha_tpp, ct)
        if w.failed:
            return self._lookup(w, np.full((*d.shape, self.n_harmonics), np.nan))
        acc = None
        for flat, wc in w.corners:
            v = self._slab("harmonics", s, None, flat)[d.index] * np.float64(wc)  # (n, 4, 40)
            acc = v if acc is None else acc + v
        lev = np.einsum("nkh,nk->nh", acc, d.weight)
        out = lev if db else P_REF**2 * 10.0 ** (0.1 * lev)
        return self._lookup(w, out.reshape(*d.shape, self.n_harmonics))

    def harmonics_series(self, mu, alpha_tpp, ct, directions: SphereIndex, *, source: str = "total"):
        """:meth:`harmonics` at n states at once, each with its own k directions (a replay).

        ``mu, alpha_tpp, ct`` (n,) [-, rad, -]; ``directions`` a :class:`SphereIndex` of shape (n, k) (from
        :meth:`directions` of (n, k) angles). Samples whose trilinear cell is the same are interpolated
        together. Returns ``(values (n, k, 40) [Pa^2], outside_envelope (n,) bool, failed_point (n,) bool)``;
        the same numbers as :meth:`harmonics` sample by sample (tests/test_table.py), NaN where a grid point
        with weight > 0 failed or a state is not finite.
        """
        s = self._source(source)
        x = [np.asarray(v, dtype=np.float64).ravel() for v in (mu, alpha_tpp, ct)]
        n = x[0].size
        if not (x[1].size == n and x[2].size == n):
            raise InputRangeError("harmonics_series: mu, alpha_tpp and ct must have the same length")
        if len(directions.shape) != 2 or directions.shape[0] != n:
            raise InputRangeError(f"harmonics_series: directions of shape {directions.shape}; expected (n, k) "
                                  f"with n = {n} states")  # fmt: skip
        k = directions.shape[1]
        index = directions.index.reshape(n, k, 4)
        weight = directions.weight.reshape(n, k, 4)
        finite = np.isfinite(x[0]) & np.isfinite(x[1]) & np.isfinite(x[2])
        outside = np.zeros(n, dtype=bool)
        cell, frac = [], []
        for v, ax in zip(x, self._axes3, strict=True):
            a = np.asarray(ax, dtype=np.float64)
            vv = np.where(np.isfinite(v), v, a[0])
            outside |= (vv < a[0]) | (vv > a[-1])
            vv = np.clip(vv, a[0], a[-1])
            if a.size == 1:
                cell.append(np.zeros(n, dtype=np.intp))
                frac.append(np.zeros(n))
                continue
            i = np.clip(np.searchsorted(a, vv, side="right") - 1, 0, a.size - 2)
            cell.append(i)
            frac.append((vv - a[i]) / (a[i + 1] - a[i]))
        s0, s1, _ = self._strides
        base = cell[0] * s0 + cell[1] * s1 + cell[2]
        out = np.full((n, k, self.n_harmonics), np.nan)
        failed = np.zeros(n, dtype=bool)
        st = np.asarray(self._status_flat)
        corners = [(di, dj, dk) for di in (0, 1) for dj in (0, 1) for dk in (0, 1)]
        for b in np.unique(base[finite]):
            sel = np.nonzero(finite & (base == b))[0]
            acc = np.zeros((sel.size, k, self.n_harmonics), dtype=np.float32)
            bad = np.zeros(sel.size, dtype=bool)
            for di, dj, dk in corners:
                w = ((frac[0][sel] if di else 1.0 - frac[0][sel]) * (frac[1][sel] if dj else 1.0 - frac[1][sel])
                     * (frac[2][sel] if dk else 1.0 - frac[2][sel]))  # fmt: skip
                if not np.any(w > 0):
                    continue
                flat = int(b) + di * s0 + dj * s1 + dk
                if flat >= st.size or (di and cell[0][sel[0]] + 1 >= len(self._axes3[0])) \
                        or (dj and cell[1][sel[0]] + 1 >= len(self._axes3[1])) \
                        or (dk and cell[2][sel[0]] + 1 >= len(self._axes3[2])):
                    continue  # a single-point axis: no second corner (its weight is 0)
                if st[flat] != STATUS_OK:
                    bad |= w > 0
                    continue
                slab = self._slab("harmonics", s, None, flat)  # (n_dir, 40) in dB, float32
                acc += np.einsum("mkqh,mkq->mkh", slab[index[sel]], (weight[sel] * w[:, None, None]).astype(np.float32))
            vals = P_REF**2 * 10.0 ** (0.1 * acc.astype(np.float64))
            vals[bad] = np.nan
            failed[sel] = bad
            out[sel] = vals
        return out, outside, failed

    def sphere(self, mu, alpha_tpp, ct, *, metric: str = "oaspl_db", source: str = "total") -> Lookup:
        """The whole sphere (n_az, n_el) at the grid directions, interpolated in the state [dB]."""
        m, s = self.metric_name(metric), self._source(source)
        w = self._where(mu, alpha_tpp, ct)
        if w.failed:
            return self._lookup(w, np.full((self._n_az, self._n_el), np.nan))
        out = np.zeros(self._n_az * self._n_el)
        for flat, wc in w.corners:
            out += wc * self._slab("levels", s, m, flat)
        return self._lookup(w, out.reshape(self._n_az, self._n_el))

    def state(self, mu, alpha_tpp, ct) -> Lookup:
        """The rotor state (lambda_tpp, lambda_i, theta0, A1, B1, a0 [rad or -], airspeed [m/s], thrust [N],
        miss_distance [m]) interpolated at a rotor state; ``values`` is a dict of floats (NaN if failed)."""
        w = self._where(mu, alpha_tpp, ct)
        if w.failed:
            return self._lookup(w, dict.fromkeys(STATE_NAMES, math.nan))
        vals = {}
        for k in STATE_NAMES:
            flat = self.state_arrays[k].ravel()
            vals[k] = float(sum(wc * flat[i] for i, wc in w.corners))
        return self._lookup(w, vals)


def open_table(path, cache_bytes: int = DEFAULT_CACHE_BYTES, *, require_checksums: bool = False) -> Table:
    """Open and validate a Q-SAM table (see :class:`Table`); raises :class:`tablegen.errors.TableError` with
    one line naming the file and the problem when it cannot be used.

    A version-2 table's checksums are verified (the header here, each point when first read). A version-1
    table (no checksums) is opened with a :class:`TableWarning`, or refused when ``require_checksums``.
    """
    return Table(path, cache_bytes, require_checksums=require_checksums)
