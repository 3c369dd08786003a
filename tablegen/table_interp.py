"""Interpolation of the table reader (docs/table-format.md, "Reading a table"; the rules in the docstring of
:mod:`tablegen.table`): the trilinear weights of a rotor state on the grid (:class:`StateGrid`) and the
bilinear weights of directions on the sphere (:class:`SphereGrid`, :class:`SphereIndex`). numpy only.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, field

import numpy as np

from tablegen.errors import InputRangeError
from tablegen.table_format import AXES, NODE_ALPHA_LIMIT, STATUS_OK, ridge_angle

#: Up to this many directions are indexed on Python floats (:meth:`Table.directions`).
SMALL_DIRECTIONS = 16

DIRECTIONS_NOT_FINITE = "directions: azimuth and elevation must be finite numbers [rad]"

#: A state's offset within this of a node's [rad] is read as the node's (the round-off of s + delta - s).
_SNAP_RAD = 1e-12


def _elevation_error(bad):
    raise InputRangeError(f"elevation: {math.degrees(bad):.6g} deg; expected -90 to +90 deg")


def _ridge_angle_1(mu: float, ct: float, cap: float) -> float:
    """:func:`ridge_angle` of one state on Python floats (the per-call path)."""
    return cap if mu <= 0.0 else min(math.atan(ct / (2.0 * mu * mu)), cap)


def _snap_1(x: float, ax: list) -> float:
    i = bisect_right(ax, x)
    for j in (i - 1, i):
        if 0 <= j < len(ax) and abs(x - ax[j]) <= _SNAP_RAD:
            return ax[j]
    return x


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
class _Where:
    """Trilinear weights at one state (the 8 corners, zero weights dropped)."""

    corners: tuple  # ((flat point index, weight), ...)
    clamped: tuple
    requested: tuple
    side: tuple
    failed: tuple = field(default=())
    cell: int = 0  # flat index of the grid cell (i_mu, i_alpha, i_ct) of the clamped state


class StateGrid:
    """The (mu, alpha, C_T) grid of a table for interpolation in the rotor state: its axes (``axes3``, Python
    floats; the second is alpha_TPP or, with ``ridge_cap`` [rad], the offset from s(mu, C_T)), point strides,
    cell strides and point status (flat, C order)."""

    def __init__(self, axes3: list, axis2: np.ndarray, strides: tuple, cell_strides: tuple, status_flat: list,
                 ridge_cap: float | None):  # fmt: skip
        self._axes3, self._axis2, self._strides = axes3, axis2, strides
        self._cell_strides, self._status_flat, self.ridge_cap = cell_strides, status_flat, ridge_cap

    def where(self, req: tuple) -> _Where:
        """Trilinear weights of the 8 grid points around a state ``req`` = (mu, alpha_TPP [rad], C_T) of
        Python floats, the state clamped to the grid (in a ridge-aligned table the offset from s(mu, C_T) at the
        clamped mu and C_T), the failed corners with weight > 0 and the grid cell (module docstring)."""
        for name, x in zip(AXES[:3], req, strict=True):
            if not math.isfinite(x):
                raise InputRangeError(f"{name}: {x!r}; expected a finite number")
        vals = req
        cap = self.ridge_cap
        if cap is not None:  # ridge-aligned: the second coordinate is the offset from s at the clamped mu, C_T
            amu, act = self._axes3[0], self._axes3[2]
            s_ridge = _ridge_angle_1(min(max(req[0], amu[0]), amu[-1]), min(max(req[2], act[0]), act[-1]), cap)
            a = req[1]
            a_side = 1 if a > NODE_ALPHA_LIMIT else -1 if a < -NODE_ALPHA_LIMIT else 0
            a = min(max(a, -NODE_ALPHA_LIMIT), NODE_ALPHA_LIMIT)  # beyond the model's range: read at its edge
            vals = (req[0], _snap_1(a - s_ridge, self._axes3[1]), req[2])
        idx, ts, clamped, side = [], [], [], []
        for x, ax in zip(vals, self._axes3, strict=True):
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
        return w

    def second(self, mu, alpha_tpp, ct) -> tuple[np.ndarray, np.ndarray | bool]:
        """The second coordinate of states (float64 arrays) and whether alpha_TPP is beyond the model's range:
        alpha_TPP itself in a plain table (and False); in a ridge-aligned one the offset alpha_TPP - s(mu, C_T)
        at the clamped mu and C_T, alpha_TPP clamped to +-NODE_ALPHA_LIMIT first, within 1e-12 rad of a node
        snapped to it (what :meth:`where` does state by state)."""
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


class SphereGrid:
    """The table's sphere of directions for bilinear interpolation: azimuth (periodic) and elevation (pole to
    pole) axes [rad]."""

    def __init__(self, azimuth: np.ndarray, elevation: np.ndarray):
        self.elevation = elevation
        self._n_az, self._n_el = azimuth.size, elevation.size
        self._az_ext = np.append(azimuth, azimuth[0] + 2 * math.pi)
        self._az_list, self._el_list = self._az_ext.tolist(), np.asarray(elevation, float).tolist()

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
