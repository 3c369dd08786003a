"""Validation of a Q-SAM table at open (docs/table-format.md, "Reading a table", "Integrity"): the reader's
first job, before any look-up. Older tables (versions 1 and 2, float32) are refused with the ``tablegen build``
command that rebuilds them. numpy and h5py only (the online service opens tables through it).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from types import MappingProxyType

import numpy as np

import tablegen.table_format as fmt
from tablegen.errors import InputRangeError, TableError
from tablegen.files import input_problem

#: Shipped grid names (``tablegen build --grid NAME``), for the rebuild command of an old table.
SHIPPED_GRIDS = ("quick", "default")

_ANGLE_TOL = 1e-9


#: How long the default table takes to build here (docs/table-format.md, "Building a table"), said where a
#: table is missing.
DEFAULT_BUILD_TIME = "about 55 minutes on 2 cores"


def _item(key: str) -> str:
    """A :func:`tablegen.table_format.header_digests` key in words."""
    path, _, attr = key.partition("@")
    if not attr:
        return f"dataset {path}"
    return f"root attribute {attr}" if path == "/" else f"attribute {attr!r} of {path}"


def _rebuild_command(attrs, name: str) -> str:
    """The ``tablegen build`` command that rebuilds a table from what it says it was built from."""
    grid = fmt._text(attrs["grid_name"]) if "grid_name" in attrs else ""
    aircraft = fmt._text(attrs["aircraft_name"]) if "aircraft_name" in attrs else ""
    cmd = f"tablegen build --aircraft AIRCRAFT.toml --grid {grid if grid in SHIPPED_GRIDS else 'GRID.toml'} " \
          f"--out {name} --force"  # fmt: skip
    built = ", ".join(x for x in (f"grid {grid!r}" if grid else "", f"aircraft {aircraft!r}" if aircraft else "") if x)
    return f"{cmd}" + (f" (it was built for {built}; AIRCRAFT.toml is that aircraft's file)" if built else "")


def _names(v) -> tuple[str, ...]:
    if isinstance(v, str | bytes):
        return (fmt._text(v),)
    return tuple(fmt._text(x) for x in np.asarray(v).ravel())


class TableFile:
    """An open Q-SAM table file, validated at open (the base of :class:`tablegen.table.Table`): its header, axes,
    names, rotor state, status and check read and checked; its checksums verified (the header here, each point
    when first read, :mod:`tablegen.table_cache`). Raises :class:`TableError` with one line naming the file and
    the problem when it cannot be used. :meth:`close` closes the file.

    Its attributes (read at open) are listed in the docstring of :class:`tablegen.table.Table`.
    """

    def __init__(self, path, cache_bytes: int):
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
                             f"{fmt.FORMAT} version {fmt.FORMAT_VERSION} file") from None

    def _read_header(self, name: str) -> None:
        """The root attributes (format, version, completeness, the required ones), then the rest in order."""
        f = self._f
        a = f.attrs
        kind = fmt._text(a["format"]) if "format" in a else None
        if kind != fmt.FORMAT:
            found = "no 'format' attribute" if kind is None else f"format {kind!r}"
            raise TableError(f"table {name!r}: not a Q-SAM table ({found}); expected format {fmt.FORMAT!r}")
        ver = fmt._plain(a["format_version"]) if "format_version" in a else None
        if isinstance(ver, int) and not isinstance(ver, bool) and ver in fmt.OLD_VERSIONS:
            raise TableError(f"table {name!r}: format_version {ver} is an older layout (float32, about 1.5 MB a "
                             f"point) that this reader no longer opens; expected format_version {fmt.FORMAT_VERSION}: "
                             f"rebuild it: {_rebuild_command(a, name)}")
        if not (isinstance(ver, int) and not isinstance(ver, bool) and ver in fmt.READ_VERSIONS):
            raise TableError(f"table {name!r}: format_version {ver!r} is not supported; this reader supports "
                             f"format_version {fmt.FORMAT_VERSION}")
        self.format_version = ver
        #: every table this reader opens carries checksums: verified at open and at each point's first read
        self.checksums = True
        complete = fmt._plain(a["complete"]) if "complete" in a else None
        if complete is not True and not (isinstance(complete, int) and complete == 1):
            found = "no 'complete' attribute" if complete is None else f"complete = {complete!r}"
            raise TableError(f"table {name!r}: incomplete ({found}); the build did not finish, expected "
                             "complete = True")
        missing = [k for k in fmt.REQUIRED_ATTRS if k not in a]
        if missing:
            raise TableError(f"table {name!r}: root attribute(s) {', '.join(missing)} missing; expected every "
                             f"attribute of format version {ver}")
        self.attrs = {k: fmt._plain(v) for k, v in a.items()}
        self._read_alpha_axis(name)
        self._read_axes(name)
        self._read_points(name)
        self._verify_header(name)
        self._check_state(name)
        self._read_check(name)

    def _read_axes(self, name: str) -> None:
        """The five axes, checked: finite, strictly increasing, the sphere's azimuth in [0, 2 pi) and elevation
        from pole to pole; the alpha_TPP of every node."""
        f = self._f
        axes = {}
        for ax in fmt.AXES:
            key = f"axes/{fmt.ALPHA_OFFSET if ax == 'alpha_tpp' and self.ridge_cap is not None else ax}"
            if key not in f or not hasattr(f[key], "shape"):
                raise TableError(f"table {name!r}: dataset /{key} missing; expected the five axes "
                                 f"{', '.join(key.split('/')[1] if a == 'alpha_tpp' else a for a in fmt.AXES)}")
            ds = f[key]
            unit = fmt._text(ds.attrs.get("unit", ""))
            if unit != fmt._AXIS_UNITS[ax]:
                raise TableError(f"table {name!r}: /{key} has unit {unit!r}; expected {fmt._AXIS_UNITS[ax]!r}")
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
        self.mu, self._axis2, self.ct, self.azimuth, self.elevation = (axes[k] for k in fmt.AXES)
        ridge = self.ridge_cap is not None
        self.alpha_tpp = None if ridge else self._axis2
        self.alpha_offset = self._axis2 if ridge else None
        self.node_alpha_tpp = fmt.ridge_nodes(self.mu, self._axis2, self.ct, self.ridge_cap) if ridge else \
            np.broadcast_to(self._axis2[None, :, None], (self.mu.size, self._axis2.size, self.ct.size)).copy()
        self.shape = tuple(axes[k].size for k in fmt.AXES)
        n3 = self.shape[:3]
        self._axes3 = [self.mu.tolist(), self._axis2.tolist(), self.ct.tolist()]
        self._strides = (n3[1] * n3[2], n3[2], 1)

    def _read_points(self, name: str) -> None:
        """The names, the point datasets and their encodings, the rotor state, status and reasons (small: read
        now) and the per-point CRC-32 values."""
        n3 = self.shape[:3]
        self.sources = _names(self.attrs["sources"])
        self.metrics = _names(self.attrs["metrics"])
        self.harmonic_sources = _names(self.attrs[fmt.HARMONIC_SOURCES_ATTR])
        stray = [x for x in self.harmonic_sources if x not in self.sources]
        if stray:
            raise TableError(f"table {name!r}: root attribute {fmt.HARMONIC_SOURCES_ATTR} names {stray[0]!r}, not a "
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
                             for k in fmt.STATE_NAMES}  # fmt: skip
        status = np.asarray(self._dataset(name, "state/status", n3)[()])
        bad = ~np.isin(status, (fmt.STATUS_OK, fmt.STATUS_FAILED))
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
            path = f"{fmt.CHECKSUM_GROUP}/{kind}/{s}" + (f"/{m}" if m else "")
            ds = self._dataset(name, path, n3)
            if ds.dtype != np.uint32:
                raise TableError(f"table {name!r}: dataset /{path} has type {ds.dtype}; expected uint32 "
                                 "CRC-32 values")
            self._point_crc[key] = np.asarray(ds[()], dtype=np.uint32).ravel().tolist()

    def _check_state(self, name: str) -> None:
        """At every ok point, a finite rotor state (miss_distance may be NaN: no vortex crosses the blade)."""
        ok = self.status == fmt.STATUS_OK
        for k, v in self.state_arrays.items():
            # miss_distance is NaN at an ok point where no vortex crosses the blade
            bad = ok & (np.isinf(v) if k == "miss_distance" else ~np.isfinite(v))
            if np.any(bad):
                idx = tuple(int(i) for i in np.argwhere(bad)[0])
                raise TableError(f"table {name!r}: /state/{k} is {float(v[idx])!r} at point {idx}, an ok point "
                                 "(status 1); expected a finite value")

    def _read_alpha_axis(self, name: str) -> None:
        """The coordinate of the second axis: alpha_TPP (no attribute) or, with ``alpha_axis = "alpha_offset"``
        and ``ridge_cap_rad``, the offset from the zero-inflow angle (a ridge-aligned table)."""
        a = self.attrs
        self.ridge_cap = None
        self.alpha_axis = "alpha_tpp"
        if fmt.ALPHA_AXIS_ATTR not in a:
            if fmt.RIDGE_CAP_ATTR in a:
                raise TableError(f"table {name!r}: root attribute {fmt.RIDGE_CAP_ATTR} without {fmt.ALPHA_AXIS_ATTR}; "
                                 f"expected both (a ridge-aligned table) or neither")
            return
        kind = a[fmt.ALPHA_AXIS_ATTR]
        if kind != fmt.ALPHA_OFFSET:
            raise TableError(f"table {name!r}: root attribute {fmt.ALPHA_AXIS_ATTR} is {kind!r}; expected "
                             f"{fmt.ALPHA_OFFSET!r} (a ridge-aligned table) or no such attribute")
        cap = a.get(fmt.RIDGE_CAP_ATTR)
        if not (isinstance(cap, float | int) and not isinstance(cap, bool) and 0.0 < cap <= 0.5 * math.pi):
            raise TableError(f"table {name!r}: root attribute {fmt.RIDGE_CAP_ATTR} is {cap!r}; expected the cap of the "
                             "zero-inflow angle in (0, pi/2] rad in a ridge-aligned table")
        self.ridge_cap = float(cap)
        self.alpha_axis = fmt.ALPHA_OFFSET

    def _point_dataset(self, name, key, path, shape) -> None:
        """A levels or harmonics dataset: its shape, uint16 codes, and its encoding attributes (checked)."""
        ds = self._dataset(name, path, shape)
        if ds.dtype != np.uint16:
            raise TableError(f"table {name!r}: dataset /{path} has type {ds.dtype}; expected uint16 codes "
                             f"(format version {fmt.FORMAT_VERSION})")
        enc = fmt._text(ds.attrs.get("encoding", ""))
        if enc != fmt.ENCODING:
            raise TableError(f"table {name!r}: dataset /{path} has encoding {enc!r}; expected {fmt.ENCODING!r}")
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
        if fmt.CHECK_ATTR not in self.attrs:
            if fmt.CHECK_GROUP in self._f:
                raise TableError(f"table {name!r}: group /{fmt.CHECK_GROUP} without the root attribute "
                                 f"{fmt.CHECK_ATTR}; "
                                 "expected both or neither")
            return
        try:
            check = json.loads(self.attrs[fmt.CHECK_ATTR])
        except (TypeError, ValueError, RecursionError):
            check = None
        if not isinstance(check, dict):
            raise TableError(f"table {name!r}: root attribute {fmt.CHECK_ATTR} is not the JSON object tablegen build "
                             f"writes; {fmt.REBUILD}")
        cells = {}
        for key in (*fmt.CHECK_METRICS, "count"):
            path = f"{fmt.CHECK_GROUP}/cells/{key}"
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
        flat = [cells[m].ravel().tolist() for m in fmt.CHECK_METRICS]
        self._cell_errors = [MappingProxyType(dict(zip(fmt.CHECK_METRICS, vals, strict=True)))
                             for vals in zip(*flat, strict=True)]  # fmt: skip

    def _verify_header(self, name: str) -> None:
        """Every attribute and small dataset against ``checksums_json``."""
        try:
            stored = json.loads(fmt._text(self._f.attrs[fmt.CHECKSUMS_ATTR]))
            good = (isinstance(stored, dict) and stored.get("algorithm") == fmt.CHECKSUM_ALGORITHM
                    and isinstance(stored.get("digests"), dict))  # fmt: skip
        except (ValueError, RecursionError):
            good = False
        if not good:
            raise TableError(f"table {name!r}: root attribute {fmt.CHECKSUMS_ATTR} is not the checksum record tablegen "
                             f"build writes (damaged?); expected a JSON object with algorithm "
                             f"{fmt.CHECKSUM_ALGORITHM!r} and its digests: {fmt.REBUILD}")
        want = stored["digests"]
        have = fmt.header_digests(self._f)
        for key, crc in have.items():
            if key not in want:
                raise TableError(f"table {name!r}: {_item(key)} is not covered by the table's checksums (added "
                                 "after the build?); expected only what tablegen build writes")
            if want[key] != crc:
                raise TableError(f"table {name!r}: {_item(key)} does not match its checksum (crc32 {crc} read, "
                                 f"{want[key]!s:.8} stored); the file is damaged or was changed after the build: "
                                 f"{fmt.REBUILD}")
        for key in want:
            if key not in have:
                raise TableError(f"table {name!r}: {_item(key)} missing; expected every item of the table's "
                                 f"checksums: {fmt.REBUILD}")

    def _dataset(self, name, key, shape):
        f = self._f
        if key not in f or not hasattr(f[key], "shape"):
            raise TableError(f"table {name!r}: dataset /{key} missing; expected it in a {fmt.FORMAT} version "
                             f"{fmt.FORMAT_VERSION} file")
        ds = f[key]
        if tuple(ds.shape) != tuple(shape):
            raise TableError(f"table {name!r}: dataset /{key} has shape {tuple(ds.shape)}; expected {tuple(shape)}")
        return ds

    def close(self) -> None:
        """Close the file."""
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
