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

# the format's names are the contract's, re-exported here under their short names for the writer and reader
from qsam_contract import MS_FLOOR, P_REF  # noqa: F401
from qsam_contract import TABLE_ALPHA_AXIS_ATTR as ALPHA_AXIS_ATTR  # noqa: F401
from qsam_contract import TABLE_ALPHA_OFFSET as ALPHA_OFFSET  # noqa: F401
from qsam_contract import TABLE_AXES as AXES  # noqa: F401
from qsam_contract import TABLE_CHECK_ATTR as CHECK_ATTR  # noqa: F401
from qsam_contract import TABLE_CHECK_GROUP as CHECK_GROUP  # noqa: F401
from qsam_contract import TABLE_CHECKSUM_ALGORITHM as CHECKSUM_ALGORITHM  # noqa: F401
from qsam_contract import TABLE_CHECKSUM_GROUP as CHECKSUM_GROUP  # noqa: F401
from qsam_contract import TABLE_CHECKSUMS_ATTR as CHECKSUMS_ATTR
from qsam_contract import TABLE_CODE_MAX as CODE_MAX
from qsam_contract import TABLE_CODE_NAN as CODE_NAN
from qsam_contract import TABLE_ENCODING as ENCODING  # noqa: F401
from qsam_contract import TABLE_FORMAT as FORMAT  # noqa: F401
from qsam_contract import TABLE_FORMAT_VERSION as FORMAT_VERSION  # noqa: F401
from qsam_contract import TABLE_HARMONIC_SOURCES_ATTR as HARMONIC_SOURCES_ATTR  # noqa: F401
from qsam_contract import TABLE_OLD_VERSIONS as OLD_VERSIONS  # noqa: F401
from qsam_contract import TABLE_POINT_GROUPS as POINT_GROUPS
from qsam_contract import TABLE_REQUIRED_ATTRS as REQUIRED_ATTRS  # noqa: F401
from qsam_contract import TABLE_RIDGE_CAP_ATTR as RIDGE_CAP_ATTR  # noqa: F401
from qsam_contract import TABLE_STATE_NAMES as STATE_NAMES  # noqa: F401
from qsam_contract import TABLE_STATUS_FAILED as STATUS_FAILED  # noqa: F401
from qsam_contract import TABLE_STATUS_OK as STATUS_OK  # noqa: F401

#: Format versions this reader opens. Versions 1 and 2 (float32 levels and mean squares, about 1.5 MB a
#: point) are refused with the command that rebuilds them.
READ_VERSIONS = (3,)

#: gzip level of the point datasets the build writes (with the shuffle filter; one chunk per point's sphere).
GZIP_LEVEL = 6

#: Quantisation steps the build writes [dB]: the total at 0.08 dB (rounding error <= 0.04 dB), the per-source
#: split at 0.5 dB (<= 0.25 dB); the offset is the reader's floor, 0 dB (docs/table-format.md).
TOTAL_STEP_DB = 0.08

SOURCE_STEP_DB = 0.5

#: The build's own interpolation check (docs/table-format.md, "The table's own error"): the metrics it
#: measures (of the total), the loud directions it counts (the direct level at r_ref at least this) and the
#: limits ``tablegen info`` lists the cells above [dB].
CHECK_METRICS = ("bvispl_db", "oaspl_db")

CHECK_LOUD_DB = {"bvispl_db": 80.0, "oaspl_db": 85.0}

CHECK_LIMITS_DB = {"bvispl_db": 1.5, "oaspl_db": 1.0}

#: Floor of the stored levels and harmonic levels when read [dB re 20 uPa] (see tablegen.table_cache).
LEVEL_FLOOR_DB = 0.0

_AXIS_UNITS = {"mu": "1", "alpha_tpp": "rad", "ct": "1", "azimuth": "rad", "elevation": "rad"}

#: What a table's error message asks for when the file is damaged or old.
REBUILD = "rebuild it with tablegen build"

#: The cap of the zero-inflow angle when a grid file does not give one [deg].
DEFAULT_RIDGE_CAP_DEG = 15.0

#: The model's alpha_TPP range [rad] (tablegen.rotor.tpp.ALPHA_MAX, +-30 deg; a test keeps the two equal): a
#: ridge-aligned node whose s + delta lies beyond it is computed at its edge (clipped), and a state beyond it is
#: read at the edge and flagged outside, as a plain table clamps alpha_TPP to its axis.
NODE_ALPHA_LIMIT = math.radians(30.0)


def ridge_angle(mu, ct, cap):
    """The zero-inflow TPP angle of momentum theory s(mu, C_T) = min(atan(C_T / (2 mu^2)), cap) [rad] (cap at
    mu = 0), where the wake stays in the rotor plane and the BVI is strongest: the origin of a ridge-aligned
    table's offset axis. numpy arrays (broadcast) or floats; C_T > 0.

    From Glauert's inflow (seed eq. D.14, as tablegen.rotor.tpp writes it: lambda_TPP = lambda_i - mu tan
    alpha_TPP with lambda_i = C_T / (2 sqrt(mu^2 + lambda_TPP^2)), eq. D.11): lambda_TPP = 0 gives lambda_i =
    C_T / (2 mu) and tan alpha_TPP = C_T / (2 mu^2). tests/test_ridge_grid.py checks that the model's own
    condition there has lambda_TPP ~ 0."""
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
    return ridge_alpha(mu[:, None, None], offset[None, :, None], ct[None, None, :], cap)


def ridge_alpha(mu, offset, ct, cap):
    """alpha_TPP [rad] of states given by their offset: clip(s(mu, C_T) + offset, +-NODE_ALPHA_LIMIT), arrays
    broadcast (the nodes of :func:`ridge_nodes`, and the build's check states)."""
    a = ridge_angle(mu, ct, float(cap)) + np.asarray(offset, dtype=np.float64)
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
