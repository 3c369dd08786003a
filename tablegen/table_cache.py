"""The point cache of the table reader: each grid point's stored sphere read from the file when first needed,
verified (its CRC-32; no NaN code at an ok point), decoded to dB and kept in a least-recently-used cache bounded
in bytes (docs/table-format.md, "Reading a table", "Integrity"). numpy only (the file is h5py's).
"""

from __future__ import annotations

import math
import threading
import time
import zlib
from collections import OrderedDict

import numpy as np

from tablegen.errors import TableError
from tablegen.table_format import CODE_NAN, LEVEL_FLOOR_DB, REBUILD, STATUS_OK, _decode_codes

#: Default bound of the point cache [bytes]: 64 MiB holds about 6,000 level spheres of 72 x 37 directions or
#: about 150 harmonic spheres (72 x 37 x 40 float32).
DEFAULT_CACHE_BYTES = 64 * 2**20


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


class PointCache:
    """The grid points' spheres of an open table file (:class:`tablegen.table_open.TableFile`), read, verified
    and decoded on first use, then cached (:class:`_LRU`, ``max_bytes``; thread-safe)."""

    def __init__(self, file, max_bytes: int):
        self._file = file
        self.lru = _LRU(max_bytes)
        self._name = str(file.path)
        self._ds, self._codec, self._point_crc = file._ds, file._codec, file._point_crc
        self._status_flat, self._strides = file._status_flat, file._strides
        self._n_az, self._n_el = file.shape[3:]

    def slab(self, kind: str, source: str, metric, flat: int) -> np.ndarray:
        """One grid point's sphere, flat: (n_az * n_el,) levels [dB] or (n_az * n_el, 40) harmonic levels
        10 log10(ms / p_ref^2) [dB], float32, decoded from the stored codes; the pole rows averaged over
        azimuth; cached (LRU, bounded in bytes)."""
        key = (kind, source, metric, flat)
        v = self.lru.get(key)
        if v is not None:
            return v
        q, problem = self.read_point(kind, source, metric, flat)
        if problem:
            raise TableError(f"table {self._name!r}: {problem}")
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
        self.lru.put(key, a)
        return a

    def read_point(self, kind: str, source: str, metric, flat: int):
        """One grid point's sphere as stored, verified: its CRC-32 and, at an ok point, no NaN code. Returns
        ``(codes q (uint16, (n_az, n_el[, 40])), None)`` or ``(None, what is wrong)`` (a phrase naming the dataset
        and the point)."""
        i, rest = divmod(flat, self._strides[0])
        j, k = divmod(rest, self._strides[1])
        ds = self._ds[(kind, source, metric)]
        t = self._file

        def where():
            return (f"{ds.name} at point ({i}, {j}, {k}) (mu {t.mu[i]:.6g}, alpha_TPP "
                    f"{math.degrees(t.node_alpha_tpp[i, j, k]):.6g} deg, C_T {t.ct[k]:.6g})")  # fmt: skip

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
        name = self._name
        t0 = time.perf_counter()
        n_points = len(self._status_flat)
        problems = []
        for kind, s, m in self._ds:
            for flat in range(n_points):
                _, problem = self.read_point(kind, s, m, flat)
                if problem:
                    problems.append(problem.removesuffix(f": {REBUILD}"))
        n = n_points * len(self._ds)
        if problems:
            more = f"; and {len(problems) - 3} more" if len(problems) > 3 else ""
            raise TableError(f"table {name!r}: {len(problems)} of {n} point spheres are bad: "
                             f"{'; '.join(problems[:3])}{more}; {REBUILD}")
        return {"points": n_points, "datasets": len(self._ds), "spheres": n,
                "seconds": round(time.perf_counter() - t0, 3)}  # fmt: skip
