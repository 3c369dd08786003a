"""Reader of a Q-SAM noise table (HDF5, format version 3; layout in docs/table-format.md, reader in
docs/table-format.md, "Reading a table"). Older tables (versions 1 and 2, float32) are refused with the
``tablegen build`` command that rebuilds them.

The online service imports this module: it uses numpy and h5py only (and ``tablegen.errors``), opens and
validates a table once, keeps the small arrays (axes, rotor state, status, the build's measured error per
cell) in memory and reads the large ones (a grid point's sphere of one source and metric, or its 40 harmonics)
lazily through a bounded LRU cache.

Storage (docs/table-format.md, "Point datasets"): every level and harmonic level is stored in dB as a uint16
code (the total in 0.08 dB steps, the per-source split in 0.5 dB steps; the step and offset are attributes of
each dataset), differenced along azimuth and zigzag-mapped (:func:`encode_sphere`, :func:`decode_sphere`), so
that gzip and shuffle keep about 7 bits of the 32 a float32 took. The harmonics of the per-source split are
stored only when the grid file asks for them.

Integrity (docs/table-format.md, "Integrity"): a table carries a CRC-32 of every attribute and every small
dataset (``checksums_json``, verified at open) and of every grid point's stored sphere (``/checksums/...``,
verified when the point is first read into the cache, or by :meth:`Table.verify` for the whole file). An ok
point must hold no NaN code (checked when it is read).

The table's own error (docs/table-format.md, "The table's own error"): a table built with check points
stores, per grid cell, the largest interpolation error they measured (BVISPL and OASPL over loud
directions); every look-up returns that of its cell as ``Lookup.interp_error_db``.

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
import zlib
from bisect import bisect_right
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from tablegen.errors import InputRangeError, TableError
from tablegen.files import input_problem

__all__ = [
    "CHECK_LIMITS_DB",
    "CHECK_LOUD_DB",
    "CHECK_METRICS",
    "FORMAT",
    "FORMAT_VERSION",
    "METRIC_ALIASES",
    "STATE_NAMES",
    "Lookup",
    "SphereIndex",
    "Table",
    "TableWarning",
    "decode_sphere",
    "encode_sphere",
    "header_digests",
    "open_table",
    "point_checksum",
]

#: The ``format`` root attribute of a Q-SAM table.
FORMAT = "qsam-table"
#: The format version tablegen build writes and this reader opens (3: levels and harmonics quantised in dB,
#: with checksums).
FORMAT_VERSION = 3
#: Format versions this reader opens. Versions 1 and 2 (float32 levels and mean squares, about 1.5 MB a
#: point) are refused with the command that rebuilds them.
READ_VERSIONS = (3,)
OLD_VERSIONS = (1, 2)
#: Root attribute: JSON ``{"algorithm": "crc32", "digests": {item: 8 hex digits}}`` over every attribute but
#: itself and every dataset but the points' (see :func:`header_digests`).
CHECKSUMS_ATTR = "checksums_json"
#: Group of the per-point CRC-32 datasets: ``/checksums/levels/<source>/<metric>`` and
#: ``/checksums/harmonics/<source>``, uint32 (n_mu, n_alpha, n_ct) (see :func:`point_checksum`).
CHECKSUM_GROUP = "checksums"
CHECKSUM_ALGORITHM = "crc32"
#: Top-level groups whose datasets are checked point by point, not as a whole at open.
POINT_GROUPS = ("levels", "harmonics")
#: The ``encoding`` attribute of every point dataset (docs/table-format.md, "Point datasets"): uint16 codes
#: q of the level in dB, value = offset_db + q * step_db (q = 65535: NaN, a failed point), stored along each
#: point's azimuth axis as differences from the previous azimuth (modulo 2^16), zigzag-mapped to uint16.
ENCODING = "qsam-db-u16-azimuth-delta-zigzag"
#: gzip level of the point datasets the build writes (with the shuffle filter; one chunk per point's sphere).
GZIP_LEVEL = 6
#: The code of NaN (a failed point); valid codes are 0..CODE_MAX.
CODE_NAN = 65535
CODE_MAX = 65534
#: Quantisation steps the build writes [dB]: the total at 0.08 dB (rounding error <= 0.04 dB), the per-source
#: split at 0.5 dB (<= 0.25 dB); the offset is the reader's floor, 0 dB (docs/table-format.md).
TOTAL_STEP_DB = 0.08
SOURCE_STEP_DB = 0.5
#: Root attribute (version 3): the sources whose harmonics are stored (``total``, and the per-source split
#: when the grid asks for it, ``[table] source_harmonics = true``).
HARMONIC_SOURCES_ATTR = "harmonic_sources"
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
#: The build's own interpolation check (docs/table-format.md, "The table's own error"): the metrics it
#: measures (of the total), the loud directions it counts (the direct level at r_ref at least this) and the
#: limits ``tablegen info`` lists the cells above [dB].
CHECK_METRICS = ("bvispl_db", "oaspl_db")
CHECK_LOUD_DB = {"bvispl_db": 80.0, "oaspl_db": 85.0}
CHECK_LIMITS_DB = {"bvispl_db": 1.5, "oaspl_db": 1.0}
#: Root attribute of a table built with check points (JSON: the [check] settings, loud levels and limits) and
#: its group (``/check/cells/...``, ``/check/points/...``).
CHECK_ATTR = "check_json"
CHECK_GROUP = "check"
#: Shipped grid names (``tablegen build --grid NAME``), for the rebuild command of an old table.
SHIPPED_GRIDS = ("quick", "default")
#: ``Lookup.interp_error_db`` where nothing was measured.
_NO_CHECK = MappingProxyType(dict.fromkeys(CHECK_METRICS, math.nan))


def _elevation_error(bad):
    raise InputRangeError(f"elevation: {math.degrees(bad):.6g} deg; expected -90 to +90 deg")
#: Reference pressure of the harmonic levels [Pa].
P_REF = 20e-6
#: Floor of a harmonic mean square before its logarithm is taken [Pa^2] (-246 dB: a harmonic that is exactly 0).
MS_FLOOR = 1e-30

AXES = ("mu", "alpha_tpp", "ct", "azimuth", "elevation")
_AXIS_UNITS = {"mu": "1", "alpha_tpp": "rad", "ct": "1", "azimuth": "rad", "elevation": "rad"}
STATUS_OK, STATUS_FAILED = 1, 2
#: Root attributes every table carries (docs/table-format.md).
REQUIRED_ATTRS = (
    "format", "format_version", "complete", "created_utc", "code_version", "aircraft_name", "aircraft_toml",
    "aircraft_sha256", "grid_name", "grid_toml", "point_settings_json", "reference_radius_m", "density_kg_m3",
    "speed_of_sound_m_s", "n_blades", "bpf_hz", "rotor_radius_m", "tip_speed_m_s", "nominal_ct", "sources",
    "metrics", "n_harmonics", "bands_json", HARMONIC_SOURCES_ATTR, CHECKSUMS_ATTR,
)  # fmt: skip
_ANGLE_TOL = 1e-9
REBUILD = "rebuild it with tablegen build"
#: Root attribute of a ridge-aligned table (docs/table-format.md, "Ridge-aligned grids"): the coordinate of its
#: second axis, "alpha_offset" (the dataset /axes/alpha_offset [rad]: delta = alpha_TPP - s(mu, C_T)). A plain
#: table has no such attribute: its second axis is alpha_TPP itself (/axes/alpha_tpp).
ALPHA_AXIS_ATTR = "alpha_axis"
ALPHA_OFFSET = "alpha_offset"
#: Root attribute of a ridge-aligned table: the cap of its zero-inflow angle s [rad].
RIDGE_CAP_ATTR = "ridge_cap_rad"
#: The cap of the zero-inflow angle when a grid file does not give one [deg].
DEFAULT_RIDGE_CAP_DEG = 15.0
#: A state's offset within this of a node's [rad] is read as the node's (the round-off of s + delta - s).
_SNAP_RAD = 1e-12
#: How long the default table takes to build here (docs/table-format.md, "Building a table"), said where a
#: table is missing.
DEFAULT_BUILD_TIME = "about 45 minutes on 2 cores"
#: The model's alpha_TPP range [rad] (tablegen.rotor.tpp.ALPHA_MAX, +-30 deg; a test keeps the two equal): a
#: ridge-aligned node whose s + delta lies beyond it is computed at its edge (clipped), and a state beyond it is
#: read at the edge and flagged outside, as a plain table clamps alpha_TPP to its axis.
NODE_ALPHA_LIMIT = math.radians(30.0)


def ridge_angle(mu, ct, cap):
    """The zero-inflow TPP angle of momentum theory s(mu, C_T) = min(atan(C_T / (2 mu^2)), cap) [rad] (cap at
    mu = 0), where the wake stays in the rotor plane and the BVI is strongest: the origin of a ridge-aligned
    table's offset axis. numpy arrays (broadcast) or floats; C_T > 0."""
    mu, ct = np.asarray(mu, dtype=np.float64), np.asarray(ct, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.minimum(np.arctan(ct / (2.0 * mu * mu)), cap)
    return np.where(mu > 0.0, s, cap)


def ridge_nodes(mu, offset, ct, cap) -> np.ndarray:
    """alpha_TPP [rad] of every node (mu_i, delta_j, C_T_k) of a ridge-aligned grid: s(mu_i, C_T_k) + delta_j
    clipped to the model's range +-:data:`NODE_ALPHA_LIMIT`, shape (n_mu, n_offset, n_ct). The build and the
    reader both use this one function.

    The clip lets a cap near the model's 30 deg follow the ridge at low speed (where it lies at 15-45 deg) while
    one offset axis still reaches alpha_TPP -15 deg there and +15 deg at mu 0.40: the offsets span about
    -45..+15 deg, and the nodes beyond +-30 deg are computed at +-30 deg. A cell with a clipped corner is read
    as any other (trilinear in the offset): its values are those of the edge, which only states within a few
    degrees of +-30 deg use (docs/table-format.md, "Ridge-aligned grids")."""
    mu, offset, ct = (np.asarray(v, dtype=np.float64).ravel() for v in (mu, offset, ct))
    a = ridge_angle(mu[:, None, None], ct[None, None, :], float(cap)) + offset[None, :, None]
    return np.clip(a, -NODE_ALPHA_LIMIT, NODE_ALPHA_LIMIT)


def _ridge_angle_1(mu: float, ct: float, cap: float) -> float:
    """:func:`ridge_angle` of one state on Python floats (the per-call path)."""
    return cap if mu <= 0.0 else min(math.atan(ct / (2.0 * mu * mu)), cap)


def _snap_1(x: float, ax: list) -> float:
    i = bisect_right(ax, x)
    for j in (i - 1, i):
        if 0 <= j < len(ax) and abs(x - ax[j]) <= _SNAP_RAD:
            return ax[j]
    return x


class TableWarning(UserWarning):
    """A table that can be used but not fully trusted (kept for the callers that filter it; format version 3
    tables raise none)."""


def point_checksum(codes) -> int:
    """CRC-32 of one grid point's stored sphere (the uint16 codes of levels (n_az, n_el) or harmonics
    (n_az, n_el, 40), as written: little-endian, C order): the value stored in ``/checksums/...``
    (docs/table-format.md, "Integrity")."""
    return zlib.crc32(np.ascontiguousarray(codes, dtype="<u2"))


def encode_sphere(db, step_db: float, offset_db: float = 0.0) -> np.ndarray:
    """One point's sphere of levels [dB] ((n_az, n_el) or (n_az, n_el, 40); all NaN for a failed point) as the
    uint16 codes a version-3 table stores (docs/table-format.md, "Point datasets").

    q = round((level - offset) / step), clamped below at 0 (a level under the offset, -inf included, is read
    as the offset: the reader's floor), 65535 for NaN; then along the azimuth axis (axis 0) the difference from
    the previous azimuth modulo 2^16 (the first azimuth as is), zigzag-mapped (0, -1, 1, -2, ... -> 0, 1, 2,
    3, ...) so that small changes of either sign are small codes (gzip and shuffle then store them in about
    7 bits instead of 16). Raises ValueError for a level above offset + 65534 step or +inf.
    """
    a = np.asarray(db, dtype=np.float64)
    nan = np.isnan(a)
    with np.errstate(invalid="ignore"):
        q = np.rint((a - offset_db) / step_db)
    if np.any(q[~nan] > CODE_MAX):
        raise ValueError(f"level {float(np.nanmax(a)):.6g} dB above the code range ({offset_db:g} + "
                         f"{CODE_MAX} x {step_db:g} dB)")  # fmt: skip
    q = np.where(nan, CODE_NAN, np.maximum(np.nan_to_num(q, nan=0.0, neginf=0.0), 0.0)).astype(np.uint16)
    d = q.copy()
    d[1:] -= q[:-1]  # modulo 2^16 (uint16 arithmetic wraps)
    s = d.view(np.int16).astype(np.int32)
    return ((s << 1) ^ (s >> 15)).astype(np.uint16)


def _decode_codes(z: np.ndarray) -> np.ndarray:
    """The codes q (uint16) of a stored sphere: the inverse of the zigzag map and the azimuth differences."""
    z = np.asarray(z, dtype=np.uint16)
    d = (z >> np.uint16(1)) ^ (np.uint16(0) - (z & np.uint16(1)))
    return np.cumsum(d, axis=0, dtype=np.uint16)


def decode_sphere(codes, step_db: float, offset_db: float = 0.0) -> np.ndarray:
    """The levels [dB] (float32, NaN for code 65535) of one point's stored sphere: the inverse of
    :func:`encode_sphere` (to within step / 2 of the levels given to it, and exactly its codes)."""
    q = _decode_codes(codes)
    a = q.astype(np.float32) * np.float32(step_db) + np.float32(offset_db)
    a[q == CODE_NAN] = np.nan
    return a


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


def _rebuild_command(attrs, name: str) -> str:
    """The ``tablegen build`` command that rebuilds a table from what it says it was built from."""
    grid = _text(attrs["grid_name"]) if "grid_name" in attrs else ""
    aircraft = _text(attrs["aircraft_name"]) if "aircraft_name" in attrs else ""
    cmd = f"tablegen build --aircraft AIRCRAFT.toml --grid {grid if grid in SHIPPED_GRIDS else 'GRID.toml'} " \
          f"--out {name} --force"  # fmt: skip
    built = ", ".join(x for x in (f"grid {grid!r}" if grid else "", f"aircraft {aircraft!r}" if aircraft else "") if x)
    return f"{cmd}" + (f" (it was built for {built}; AIRCRAFT.toml is that aircraft's file)" if built else "")


def _nan_none(v):
    """A float for JSON: None for NaN."""
    v = float(v)
    return None if math.isnan(v) else v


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
        The state the table was read at (the requested one clamped to the grid) [-, rad, -]. In a ridge-aligned
        table alpha_tpp is s(mu, C_T) + the clamped offset at the clamped mu and C_T.
    requested : tuple of float
        The requested (mu, alpha_tpp, ct).
    side : tuple of int
        Per axis (mu, alpha_tpp, ct): -1 below the grid, +1 above it (clamped), 0 inside. In a ridge-aligned
        table alpha_tpp is outside when its offset from s(mu, C_T) (at the clamped mu and C_T) is outside the
        offset axis: the alpha_TPP range the grid covers at that mu and C_T.
    outside_envelope : bool
        Any axis clamped.
    failed_point : bool
        A grid point used (weight > 0) has status "failed": ``values`` are NaN.
    failed_corners : tuple
        Indices (i_mu, i_alpha, i_ct) of those failed points.
    interp_error_db : Mapping
        The table's own error in the grid cell of the (clamped) state: per metric of :data:`CHECK_METRICS`
        (``"bvispl_db"``, ``"oaspl_db"``), the largest interpolation error [dB] the build's check points
        measured in that cell over loud directions (docs/table-format.md, "The table's own error"); NaN where
        the cell had no check point (or none with a loud direction), and everywhere in a table built without
        ``[check]``. Read-only.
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
    interp_error_db: Mapping = field(default_factory=lambda: _NO_CHECK)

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
    cell: int = 0  # flat index of the grid cell (i_mu, i_alpha, i_ct) of the clamped state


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
    mu, alpha_tpp, ct, azimuth, elevation : (n,) float64 axes [-, rad, -, rad, rad]; ``alpha_tpp`` is None in a
        ridge-aligned table, whose second axis is ``alpha_offset``
    alpha_axis : str, the coordinate of the second axis: "alpha_tpp", or "alpha_offset" (ridge-aligned)
    alpha_offset : (n_alpha,) float64 offsets delta = alpha_TPP - s(mu, C_T) [rad] of a ridge-aligned table (None
        in a plain table); ``ridge_cap`` the cap of s [rad] (None in a plain table)
    node_alpha_tpp : (n_mu, n_alpha, n_ct) float64 alpha_TPP of every grid point [rad]
    shape : (n_mu, n_alpha, n_ct, n_az, n_el)
    sources, metrics : tuple of str
    n_harmonics : int
    status : (n_mu, n_alpha, n_ct) int8 (1 ok, 2 failed); ``reasons`` the same shape, str ("" when ok)
    state_arrays : dict name -> (n_mu, n_alpha, n_ct) float64 (lambda_tpp, ..., miss_distance)
    attrs : dict of every root attribute as plain Python values
    reference_radius : float, the sphere radius r_ref [m]
    format_version : int (3)
    checksums : bool, always True (the header was verified at open and each point is verified when first read)
    harmonic_sources : tuple of str, the sources whose harmonics are stored (``("total",)`` unless the grid
        asked for the per-source split)
    check : dict or None, the build's check settings (``check_json``) when it had check points
    check_cells : dict metric -> (n_mu - 1, n_alpha - 1, n_ct - 1) float64 largest interpolation error per
        cell [dB] (NaN: nothing measured), and ``"count"`` -> int32 check points per cell (an axis of one node
        has one cell); empty without check points
    """

    def __init__(self, path, cache_bytes: int = DEFAULT_CACHE_BYTES, *, require_checksums: bool = False):
        # require_checksums: kept for its callers; every table this reader opens carries checksums
        try:
            import h5py
        except ImportError:
            raise TableError("reading a table needs h5py, which is not installed: pip install 'qsam[table]'") from None

        self.path = Path(path)
        name = str(path)
        if not self.path.exists() and not os.path.lexists(self.path):  # (a symlink loop: input_problem says so)
            raise TableError(f"table {name!r}: no such file; expected a Q-SAM table (.h5) written by tablegen build: "
                             f"build it with `tablegen build --grid default --out {name}` ({DEFAULT_BUILD_TIME}; "
                             "`--grid quick`: a few minutes)")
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
            self._read_header(name)
        except TableError:
            self._f.close()
            raise
        except (OSError, KeyError, ValueError, TypeError, RuntimeError) as exc:  # h5py on damaged metadata
            self._f.close()
            raise TableError(f"table {name!r}: unreadable ({type(exc).__name__}: {exc}); expected a complete "
                             f"{FORMAT} version {FORMAT_VERSION} file") from None
        self._cache = _LRU(cache_bytes)
        self._where_memo: tuple | None = None

    # ---------------------------------------------------------------------------------------------- opening
    def _read_header(self, name: str) -> None:
        f = self._f
        a = f.attrs
        fmt = _text(a["format"]) if "format" in a else None
        if fmt != FORMAT:
            found = "no 'format' attribute" if fmt is None else f"format {fmt!r}"
            raise TableError(f"table {name!r}: not a Q-SAM table ({found}); expected format {FORMAT!r}")
        ver = _plain(a["format_version"]) if "format_version" in a else None
        if isinstance(ver, int) and not isinstance(ver, bool) and ver in OLD_VERSIONS:
            raise TableError(f"table {name!r}: format_version {ver} is an older layout (float32, about 1.5 MB a "
                             f"point) that this reader no longer opens; expected format_version {FORMAT_VERSION}: "
                             f"rebuild it: {_rebuild_command(a, name)}")
        if not (isinstance(ver, int) and not isinstance(ver, bool) and ver in READ_VERSIONS):
            raise TableError(f"table {name!r}: format_version {ver!r} is not supported; this reader supports "
                             f"format_version {FORMAT_VERSION}")
        self.format_version = ver
        #: every table this reader opens carries checksums: verified at open and at each point's first read
        self.checksums = True
        complete = _plain(a["complete"]) if "complete" in a else None
        if complete is not True and not (isinstance(complete, int) and complete == 1):
            found = "no 'complete' attribute" if complete is None else f"complete = {complete!r}"
            raise TableError(f"table {name!r}: incomplete ({found}); the build did not finish, expected "
                             "complete = True")
        missing = [k for k in REQUIRED_ATTRS if k not in a]
        if missing:
            raise TableError(f"table {name!r}: root attribute(s) {', '.join(missing)} missing; expected every "
                             f"attribute of format version {ver}")
        self.attrs = {k: _plain(v) for k, v in a.items()}
        self._read_alpha_axis(name)
        # axes
        axes = {}
        for ax in AXES:
            key = f"axes/{ALPHA_OFFSET if ax == 'alpha_tpp' and self.ridge_cap is not None else ax}"
            if key not in f or not hasattr(f[key], "shape"):
                raise TableError(f"table {name!r}: dataset /{key} missing; expected the five axes "
                                 f"{', '.join(key.split('/')[1] if a == 'alpha_tpp' else a for a in AXES)}")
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
        self.mu, self._axis2, self.ct, self.azimuth, self.elevation = (axes[k] for k in AXES)
        ridge = self.ridge_cap is not None
        self.alpha_tpp = None if ridge else self._axis2
        self.alpha_offset = self._axis2 if ridge else None
        self.node_alpha_tpp = ridge_nodes(self.mu, self._axis2, self.ct, self.ridge_cap) if ridge else \
            np.broadcast_to(self._axis2[None, :, None], (self.mu.size, self._axis2.size, self.ct.size)).copy()
        self.shape = tuple(axes[k].size for k in AXES)
        n3 = self.shape[:3]
        # names
        self.sources = _names(self.attrs["sources"])
        self.metrics = _names(self.attrs["metrics"])
        self.harmonic_sources = _names(self.attrs[HARMONIC_SOURCES_ATTR])
        stray = [x for x in self.harmonic_sources if x not in self.sources]
        if stray:
            raise TableError(f"table {name!r}: root attribute {HARMONIC_SOURCES_ATTR} names {stray[0]!r}, not a "
                             f"source of the table; expected some of {', '.join(self.sources)}")
        self.n_harmonics = int(self.attrs["n_harmonics"])
        self.reference_radius = float(self.attrs["reference_radius_m"])
        if not (math.isfinite(self.reference_radius) and self.reference_radius > 0):
            raise TableError(f"table {name!r}: reference_radius_m = {self.reference_radius!r}; expected > 0 m")
        self._ds = {}
        self._codec = {}
        for s in self.sources:
            for m in self.metrics:
                self._point_dataset(name, ("levels", s, m), f"levels/{s}/{m}", self.shape)
        for s in self.harmonic_sources:
            self._point_dataset(name, ("harmonics", s, None), f"harmonics/{s}", (*self.shape, self.n_harmonics))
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
        self._read_check(name)
        # precomputed for the per-call path
        self._axes3 = [self.mu.tolist(), self._axis2.tolist(), self.ct.tolist()]
        self._strides = (n3[1] * n3[2], n3[2], 1)
        n_az, n_el = self.shape[3:]
        self._az_ext = np.append(az, az[0] + 2 * math.pi)
        self._n_az, self._n_el = n_az, n_el
        self._az_list, self._el_list = self._az_ext.tolist(), np.asarray(self.elevation, float).tolist()

    def _read_alpha_axis(self, name: str) -> None:
        """The coordinate of the second axis: alpha_TPP (no attribute) or, with ``alpha_axis = "alpha_offset"``
        and ``ridge_cap_rad``, the offset from the zero-inflow angle (a ridge-aligned table)."""
        a = self.attrs
        self.ridge_cap = None
        self.alpha_axis = "alpha_tpp"
        if ALPHA_AXIS_ATTR not in a:
            if RIDGE_CAP_ATTR in a:
                raise TableError(f"table {name!r}: root attribute {RIDGE_CAP_ATTR} without {ALPHA_AXIS_ATTR}; "
                                 f"expected both (a ridge-aligned table) or neither")
            return
        kind = a[ALPHA_AXIS_ATTR]
        if kind != ALPHA_OFFSET:
            raise TableError(f"table {name!r}: root attribute {ALPHA_AXIS_ATTR} is {kind!r}; expected "
                             f"{ALPHA_OFFSET!r} (a ridge-aligned table) or no such attribute")
        cap = a.get(RIDGE_CAP_ATTR)
        if not (isinstance(cap, float | int) and not isinstance(cap, bool) and 0.0 < cap <= 0.5 * math.pi):
            raise TableError(f"table {name!r}: root attribute {RIDGE_CAP_ATTR} is {cap!r}; expected the cap of the "
                             "zero-inflow angle in (0, pi/2] rad in a ridge-aligned table")
        self.ridge_cap = float(cap)
        self.alpha_axis = ALPHA_OFFSET

    def _point_dataset(self, name, key, path, shape) -> None:
        """A levels or harmonics dataset: its shape, uint16 codes, and its encoding attributes (checked)."""
        ds = self._dataset(name, path, shape)
        if ds.dtype != np.uint16:
            raise TableError(f"table {name!r}: dataset /{path} has type {ds.dtype}; expected uint16 codes "
                             f"(format version {FORMAT_VERSION})")
        enc = _text(ds.attrs.get("encoding", ""))
        if enc != ENCODING:
            raise TableError(f"table {name!r}: dataset /{path} has encoding {enc!r}; expected {ENCODING!r}")
        try:
            step, offset = float(ds.attrs["step_db"]), float(ds.attrs["offset_db"])
        except (KeyError, TypeError, ValueError):
            step = offset = math.nan
        if not (math.isfinite(step) and step > 0 and math.isfinite(offset)):
            raise TableError(f"table {name!r}: dataset /{path} has no valid step_db and offset_db attributes; "
                             "expected a step > 0 dB and a finite offset [dB]")
        self._ds[key] = ds
        self._codec[key] = (step, offset)

    def _read_check(self, name: str) -> None:
        """The build's check (``check_json``, ``/check``): per cell the largest error measured, per metric."""
        self.check = None
        self.check_cells = {}
        self._cell_shape = tuple(max(n - 1, 1) for n in self.shape[:3])
        self._cell_strides = (self._cell_shape[1] * self._cell_shape[2], self._cell_shape[2])
        self._cell_errors = None
        if CHECK_ATTR not in self.attrs:
            if CHECK_GROUP in self._f:
                raise TableError(f"table {name!r}: group /{CHECK_GROUP} without the root attribute {CHECK_ATTR}; "
                                 "expected both or neither")
            return
        try:
            check = json.loads(self.attrs[CHECK_ATTR])
        except (TypeError, ValueError, RecursionError):
            check = None
        if not isinstance(check, dict):
            raise TableError(f"table {name!r}: root attribute {CHECK_ATTR} is not the JSON object tablegen build "
                             f"writes; {REBUILD}")
        cells = {}
        for key in (*CHECK_METRICS, "count"):
            path = f"{CHECK_GROUP}/cells/{key}"
            v = np.asarray(self._dataset(name, path, self._cell_shape)[()])
            if key == "count":
                if v.dtype.kind not in "iu" or np.any(v < 0):
                    raise TableError(f"table {name!r}: /{path} holds {v.dtype} values; expected counts >= 0")
                v = v.astype(np.int64)
            else:
                v = v.astype(np.float64)
                if np.any(v[np.isfinite(v)] < 0) or np.any(np.isinf(v)):
                    raise TableError(f"table {name!r}: /{path} holds a negative or infinite error; expected "
                                     "errors >= 0 dB or NaN")
            cells[key] = v
        self.check = check
        self.check_cells = cells
        flat = [cells[m].ravel().tolist() for m in CHECK_METRICS]
        self._cell_errors = [MappingProxyType(dict(zip(CHECK_METRICS, vals, strict=True)))
                             for vals in zip(*flat, strict=True)]  # fmt: skip

    def _verify_header(self, name: str) -> None:
        """Every attribute and small dataset against ``checksums_json``."""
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
                  "alpha_tpp": float(self.node_alpha_tpp[tuple(ijk)]), "ct": float(self.ct[ijk[2]]),
                  "reason": str(self.reasons[tuple(ijk)]),
                  **({} if self.ridge_cap is None else {"alpha_offset": float(self._axis2[ijk[1]])})}
                 for ijk in failed[:n_reasons]]  # fmt: skip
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

    def _harmonic_source(self, source: str) -> str:
        s = self._source(source)
        if s not in self.harmonic_sources:
            raise InputRangeError(f"source: the harmonics of {source!r} are not stored in table {str(self.path)!r} "
                                  f"(only its levels); expected {' or '.join(self.harmonic_sources)}, or a table "
                                  "built with [table] source_harmonics = true in its grid file")
        return s

    # ------------------------------------------------------------------------------------------ grid points
    def _slab(self, kind: str, source: str, metric, flat: int) -> np.ndarray:
        """One grid point's sphere, flat: (n_az * n_el,) levels [dB] or (n_az * n_el, 40) harmonic levels
        10 log10(ms / p_ref^2) [dB], float32, decoded from the stored codes; the pole rows averaged over
        azimuth; cached (LRU, bounded in bytes)."""
        key = (kind, source, metric, flat)
        v = self._cache.get(key)
        if v is not None:
            return v
        q, problem = self._read_point(kind, source, metric, flat)
        if problem:
            raise TableError(f"table {str(self.path)!r}: {problem}")
        step, offset = self._codec[(kind, source, metric)]
        a = q.astype(np.float32)
        a *= np.float32(step)
        a += np.float32(offset)
        if self._status_flat[flat] != STATUS_OK:
            a[q == CODE_NAN] = np.nan
        with np.errstate(invalid="ignore"):
            # levels below 0 dB at r_ref are inaudible; flooring them bounds the interpolation in dB toward the
            # silent axis of a hovering rotor (about -180 dB at the poles at mu = 0; docs/table-format.md)
            a = np.maximum(a, np.float32(LEVEL_FLOOR_DB), out=a)  # NaN stays NaN
            a[:, 0] = a[:, 0].mean(axis=0)
            a[:, -1] = a[:, -1].mean(axis=0)
        a = a.reshape(self._n_az * self._n_el, *a.shape[2:])
        a.setflags(write=False)
        self._cache.put(key, a)
        return a

    def _read_point(self, kind: str, source: str, metric, flat: int):
        """One grid point's sphere as stored, verified: its CRC-32 and, at an ok point, no NaN code. Returns
        ``(codes q (uint16, (n_az, n_el[, 40])), None)`` or ``(None, what is wrong)`` (a phrase naming the dataset
        and the point)."""
        i, rest = divmod(flat, self._strides[0])
        j, k = divmod(rest, self._strides[1])
        ds = self._ds[(kind, source, metric)]

        def where():
            return (f"{ds.name} at point ({i}, {j}, {k}) (mu {self.mu[i]:.6g}, alpha_TPP "
                    f"{math.degrees(self.node_alpha_tpp[i, j, k]):.6g} deg, C_T {self.ct[k]:.6g})")  # fmt: skip

        try:
            z = np.ascontiguousarray(ds[i, j, k], dtype="<u2")
        except (OSError, ValueError, RuntimeError) as exc:
            return None, f"cannot read {where()} ({exc}); the file is damaged: {REBUILD}"
        want = self._point_crc[(kind, source, metric)][flat]
        got = zlib.crc32(z)
        if got != want:
            return None, (f"{where()} does not match its checksum (crc32 {got:08x} read, {want:08x} stored); "
                          f"the file is damaged or was changed after the build: {REBUILD}")
        q = _decode_codes(z)
        if self._status_flat[flat] == STATUS_OK:
            bad = q == CODE_NAN
            if bad.any():
                pos = tuple(int(x) for x in np.argwhere(bad)[0])
                return None, (f"{where()}, an ok point (status 1), holds NaN (code {CODE_NAN}) at {list(pos)}; "
                              f"expected finite levels: {REBUILD}")
        return q, None

    def verify(self) -> dict:
        """Read and check every grid point's sphere of every dataset (levels of every source, the harmonics
        stored): its CRC-32 and, at ok points, its values (the header was verified at open). Bypasses the cache.

        Returns ``{"points", "datasets", "spheres", "seconds"}``; raises :class:`TableError` naming the bad
        datasets and points (the first three, and how many).
        """
        name = str(self.path)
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
        s = self._harmonic_source(source)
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
        vals = req
        cap = self.ridge_cap
        if cap is not None:  # ridge-aligned: the second coordinate is the offset from s at the clamped mu, C_T
            for name, x in zip(AXES[:3], req, strict=True):
                if not math.isfinite(x):
                    raise InputRangeError(f"{name}: {x!r}; expected a finite number")
            amu, act = self._axes3[0], self._axes3[2]
            s_ridge = _ridge_angle_1(min(max(req[0], amu[0]), amu[-1]), min(max(req[2], act[0]), act[-1]), cap)
            a = req[1]
            a_side = 1 if a > NODE_ALPHA_LIMIT else -1 if a < -NODE_ALPHA_LIMIT else 0
            a = min(max(a, -NODE_ALPHA_LIMIT), NODE_ALPHA_LIMIT)  # beyond the model's range: read at its edge
            vals = (req[0], _snap_1(a - s_ridge, self._axes3[1]), req[2])
        idx, ts, clamped, side = [], [], [], []
        for name, x, ax in zip(AXES[:3], vals, self._axes3, strict=True):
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
        cs0, cs1 = self._cell_strides
        cell = idx[0] * cs0 + idx[1] * cs1 + idx[2]
        if cap is not None:
            clamped[1] = s_ridge + clamped[1]
            side[1] = side[1] or a_side
        w = _Where(tuple(corners), tuple(clamped), req, tuple(side), tuple(failed), cell)
        self._where_memo = (req, w)
        return w

    def _lookup(self, w: _Where, values) -> Lookup:
        err = _NO_CHECK if self._cell_errors is None else self._cell_errors[w.cell]
        return Lookup(values, w.clamped[0], w.clamped[1], w.clamped[2], w.requested, w.side, any(w.side),
                      bool(w.failed), w.failed, err)  # fmt: skip

    def storage(self) -> dict:
        """How the points are stored: ``{"bytes_per_point", "step_db": {"total", "per_source"}, "max_error_db":
        {"total", "per_source"}}`` (the file's size over its grid points; the quantisation steps and their
        rounding bound, step / 2; None for a kind of source the table does not have)."""
        steps = {s: self._codec[("levels", s, self.metrics[0])][0] for s in self.sources} if self.metrics else {}
        tot = steps.get("total")
        per = max((v for s, v in steps.items() if s != "total"), default=None)
        return {"bytes_per_point": self.path.stat().st_size / max(len(self._status_flat), 1),
                "step_db": {"total": tot, "per_source": per},
                "max_error_db": {"total": None if tot is None else 0.5 * tot,
                                 "per_source": None if per is None else 0.5 * per}}  # fmt: skip

    def _second(self, mu, alpha_tpp, ct) -> tuple[np.ndarray, np.ndarray | bool]:
        """The second coordinate of states (float64 arrays) and whether alpha_TPP is beyond the model's range:
        alpha_TPP itself in a plain table (and False); in a ridge-aligned one the offset alpha_TPP - s(mu, C_T)
        at the clamped mu and C_T, alpha_TPP clamped to +-NODE_ALPHA_LIMIT first, within 1e-12 rad of a node
        snapped to it (what :meth:`_where` does state by state)."""
        if self.ridge_cap is None:
            return alpha_tpp, False
        amu, act, ax = self._axes3[0], self._axes3[2], self._axis2
        with np.errstate(invalid="ignore"):
            beyond = np.abs(alpha_tpp) > NODE_ALPHA_LIMIT
        a = np.clip(alpha_tpp, -NODE_ALPHA_LIMIT, NODE_ALPHA_LIMIT)
        d = a - ridge_angle(np.clip(mu, amu[0], amu[-1]), np.clip(ct, act[0], act[-1]), self.ridge_cap)
        n = ax.size
        i = np.searchsorted(ax, d, side="right")
        for j in (np.clip(i - 1, 0, n - 1), np.clip(i, 0, n - 1)):
            with np.errstate(invalid="ignore"):
                d = np.where(np.abs(d - ax[j]) <= _SNAP_RAD, ax[j], d)
        return d, beyond

    # ------------------------------------------------------------------------------------ the table's error
    def cell(self, mu, alpha_tpp, ct) -> tuple:
        """The grid cell (i_mu, i_alpha, i_ct) of a state, clamped to the grid as a look-up is: cell i of an
        axis spans nodes i and i + 1 (a state on a node belongs to the cell above it, the last node to the last
        cell; an axis of one node has one cell, 0)."""
        c = self._where(mu, alpha_tpp, ct).cell
        s0, s1 = self._cell_strides
        return (c // s0, (c % s0) // s1, c % s1)

    def interp_error(self, mu, alpha_tpp, ct) -> dict:
        """The build's measured interpolation error in the grid cell of each state (arrays of states, clamped
        to the grid as a look-up is): ``{metric: array [dB]}`` for :data:`CHECK_METRICS` (NaN where nothing
        was measured: ``Lookup.interp_error_db`` state by state, e.g. for a replay's series)."""
        x = list(np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (mu, alpha_tpp, ct))))
        x[1] = self._second(*x)[0]
        shape = x[0].shape
        if not self.check_cells:
            return {m: np.full(shape, np.nan) for m in CHECK_METRICS}
        idx = []
        for v, ax in zip(x, self._axes3, strict=True):
            a = np.asarray(ax)
            vv = np.clip(np.where(np.isfinite(v), v, a[0]), a[0], a[-1])
            idx.append(np.zeros(shape, np.intp) if a.size == 1 else
                       np.clip(np.searchsorted(a, vv, side="right") - 1, 0, a.size - 2))  # fmt: skip
        bad = ~(np.isfinite(x[0]) & np.isfinite(x[1]) & np.isfinite(x[2]))
        return {m: np.where(bad, np.nan, self.check_cells[m][tuple(idx)]) for m in CHECK_METRICS}

    def check_report(self, limits: dict | None = None) -> dict | None:
        """What the build's check points measured (None for a table built without ``[check]``): ``{"settings",
        "limits_db", "loud_db", "points", "points_ok", "cells", "cells_checked", "max_error_db",
        "p99_error_db", "above_limits": [{"cell", "mu", "alpha_tpp_deg", "ct", "ct_over_nominal", "count",
        "bvispl_db", "oaspl_db"}, ...]}`` with the cells whose error exceeds a limit (default: the limits the
        build stored, BVISPL 1.5 dB and OASPL 1 dB), the largest first."""
        if self.check is None:
            return None
        lim = dict(self.check.get("limits_db") or CHECK_LIMITS_DB)
        lim.update(limits or {})
        cells = self.check_cells
        count = cells["count"]
        pts = self._f.get(f"{CHECK_GROUP}/points")
        per_dir = {}
        n_pts = n_ok = 0
        if pts is not None:
            st = np.asarray(pts["status"][()]) if "status" in pts else np.zeros(0)
            n_pts, n_ok = int(st.size), int(np.sum(st == STATUS_OK))
            for m in CHECK_METRICS:
                e = np.asarray(pts[f"error/{m}"][()], dtype=np.float64) if f"error/{m}" in pts else np.zeros(0)
                per_dir[m] = e[np.isfinite(e)]
        above = []
        over = np.zeros(count.shape, dtype=bool)
        for m in CHECK_METRICS:
            with np.errstate(invalid="ignore"):
                over |= cells[m] > lim.get(m, math.inf)
        ct0 = float(self.attrs["nominal_ct"])

        def span(ax, i):
            return [float(ax[i]), float(ax[min(i + 1, ax.size - 1)])]

        for ijk in np.argwhere(over):
            i, j, k = (int(v) for v in ijk)
            ct = span(self.ct, k)
            if self.ridge_cap is None:
                alpha = {"alpha_tpp_deg": [math.degrees(v) for v in span(self._axis2, j)]}
            else:  # the alpha_TPP range of the cell's corners, and its offsets
                corner = self.node_alpha_tpp[i:i + 2, j:j + 2, k:k + 2]
                alpha = {"alpha_tpp_deg": [math.degrees(float(corner.min())), math.degrees(float(corner.max()))],
                         "alpha_offset_deg": [math.degrees(v) for v in span(self._axis2, j)]}
            above.append({"cell": [i, j, k], "mu": span(self.mu, i), **alpha, "ct": ct,
                          "ct_over_nominal": [v / ct0 for v in ct], "count": int(count[i, j, k]),
                          **{m: _nan_none(cells[m][i, j, k]) for m in CHECK_METRICS}})  # fmt: skip
        above.sort(key=lambda c: -max((c[m] or 0.0) / lim.get(m, math.inf) for m in CHECK_METRICS))
        return {
            "settings": self.check,
            "limits_db": {m: lim.get(m) for m in CHECK_METRICS},
            "loud_db": dict(self.check.get("loud_db") or CHECK_LOUD_DB),
            "points": n_pts,
            "points_ok": n_ok,
            "cells": int(count.size),
            "cells_checked": int(np.sum(count > 0)),
            "max_error_db": {m: _nan_none(np.nanmax(cells[m])) if np.any(np.isfinite(cells[m])) else None
                             for m in CHECK_METRICS},
            "p99_error_db": {m: float(np.percentile(v, 99)) if v.size else None for m, v in per_dir.items()},
            "loud_directions": {m: int(v.size) for m, v in per_dir.items()},
            "above_limits": above,
        }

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
        s = self._harmonic_source(source)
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
        s = self._harmonic_source(source)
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
        x[1], beyond = self._second(*x)
        outside = np.zeros(n, dtype=bool) | beyond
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

    Its checksums are verified (the header here, each point when first read). A table of format version 1
    or 2 is refused with the command that rebuilds it. ``require_checksums`` is kept for its callers (every
    table this reader opens carries checksums).
    """
    return Table(path, cache_bytes, require_checksums=require_checksums)
