"""The Q-SAM table format (docs/table-format.md): its names, version and encoding, shared by the writer
(:mod:`tablegen.writer`) and the reader (:mod:`tablegen.table`).

numpy only (h5py where a file is hashed): the format's constants, the uint16 code of a stored sphere
(:func:`encode_sphere`, :func:`decode_sphere`), the checksums (:func:`point_checksum`,
:func:`header_digests`) and the nodes of a ridge-aligned grid (:func:`ridge_angle`, :func:`ridge_nodes`).
"""

from __future__ import annotations

import json
import math
import zlib

import numpy as np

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

#: Reference pressure of the harmonic levels [Pa].
P_REF = 20e-6

#: Floor of a harmonic mean square before its logarithm is taken [Pa^2] (-246 dB: a harmonic that is exactly 0).
MS_FLOOR = 1e-30

#: Floor of the stored levels and harmonic levels when read [dB re 20 uPa] (see tablegen.table_cache).
LEVEL_FLOOR_DB = 0.0

AXES = ("mu", "alpha_tpp", "ct", "azimuth", "elevation")

_AXIS_UNITS = {"mu": "1", "alpha_tpp": "rad", "ct": "1", "azimuth": "rad", "elevation": "rad"}

STATUS_OK, STATUS_FAILED = 1, 2

#: What a table's error message asks for when the file is damaged or old.
REBUILD = "rebuild it with tablegen build"
#: Root attributes every table carries (docs/table-format.md).
REQUIRED_ATTRS = (
    "format", "format_version", "complete", "created_utc", "code_version", "aircraft_name", "aircraft_toml",
    "aircraft_sha256", "grid_name", "grid_toml", "point_settings_json", "reference_radius_m", "density_kg_m3",
    "speed_of_sound_m_s", "n_blades", "bpf_hz", "rotor_radius_m", "tip_speed_m_s", "nominal_ct", "sources",
    "metrics", "n_harmonics", "bands_json", HARMONIC_SOURCES_ATTR, CHECKSUMS_ATTR,
)  # fmt: skip

#: Root attribute of a ridge-aligned table (docs/table-format.md, "Ridge-aligned grids"): the coordinate of its
#: second axis, "alpha_offset" (the dataset /axes/alpha_offset [rad]: delta = alpha_TPP - s(mu, C_T)). A plain
#: table has no such attribute: its second axis is alpha_TPP itself (/axes/alpha_tpp).
ALPHA_AXIS_ATTR = "alpha_axis"

ALPHA_OFFSET = "alpha_offset"

#: Root attribute of a ridge-aligned table: the cap of its zero-inflow angle s [rad].
RIDGE_CAP_ATTR = "ridge_cap_rad"

#: The cap of the zero-inflow angle when a grid file does not give one [deg].
DEFAULT_RIDGE_CAP_DEG = 15.0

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


def _text(v) -> str:
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if isinstance(v, np.ndarray) and v.shape == ():
        return _text(v[()])
    return str(v)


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
