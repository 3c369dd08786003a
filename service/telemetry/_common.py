"""What every telemetry reader returns, and the vehicle clock they share (docs/architecture.md §4, §6).

A reader turns one recorded log into a :class:`TelemetryLog`: named :class:`Stream` objects of time-stamped
samples in SI units (radians, m/s, m/s^2, Pa, K, rad/s; NED and body FRD axes), the vehicle's parameters and
:class:`Counters` of what was read and what was dropped, by reason. Nothing here raises on missing data: a
stream that the log does not carry is simply absent.

Standard streams (fields; every one SI):

==================  =============================================================================
``attitude``        ``roll``, ``pitch``, ``yaw`` [rad]; ``p``, ``q``, ``r`` [rad/s] where the message has them
``gyro``            ``p``, ``q``, ``r`` [rad/s], body axes
``accel``           ``ax``, ``ay``, ``az`` [m/s^2]: specific force in body axes (z down: about -g at rest)
``velocity_ned``    ``vn``, ``ve``, ``vd`` [m/s]: ground velocity (``vd`` may be NaN when not measured)
``climb``           ``climb`` [m/s], positive up (a vertical speed reported on its own)
``position_ned``    ``n``, ``e``, ``d`` [m] from the vehicle's local origin
``global_position`` ``lat``, ``lon`` [rad], ``alt`` [m above mean sea level]
``airspeed``        ``airspeed`` [m/s] as the vehicle reports it (``VFR_HUD``)
``pressure``        ``pressure`` [Pa] static, ``temperature`` [K] (the sensor's; NaN when not reported)
``rotor_speed``     ``omega`` [rad/s]
``wind``            ``wn``, ``we``, ``wd`` [m/s]: velocity of the air mass over the ground, NED
``controls``        ``theta0``, ``A1``, ``B1`` [rad]: blade pitch controls where the log records them
``servo``           ``ch1`` ... [us]: servo/motor outputs (PWM)
``collective``      ``thr_in``, ``thr_out`` [0..1]: pilot and output collective of a helicopter (CTUN)
==================  =============================================================================

The clock is the vehicle's own (``time_boot_ms``, ``TimeUS``, ...), never a receive time. A record's time
must agree with its neighbours: a lone jump that the following records do not confirm is an *outlier*
(a damaged time stamp), dropped and counted, never a new time base (:func:`time_outliers`). A record whose
time goes back is dropped as a late packet, unless the clock does not come back within the next records
(a reboot): that starts a new *segment*, as does a confirmed jump forward of more than
:data:`FORWARD_JUMP_S`. Segments are laid end to end on one increasing timeline, one second apart
(:data:`SEGMENT_GAP_S`), so the streams' ``t`` never decreases; ``TelemetryLog.segments`` gives each
segment's span on it.

Before the clock rule, a record that repeats an earlier one of its segment (the same message type, time stamp
and values: a stretch or a record written twice, by a logger or a copy) is dropped and counted
``duplicate_record`` (:func:`repeated_records`), so that a repeat is never taken for a reboot.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

#: A record more than this far behind the latest time of its segment is a late packet or a reboot [s].
BACK_TOLERANCE_S = 1.0
#: Records looked at after a jump back to decide "late packet" (the clock comes back) or "reboot".
LOOKAHEAD = 256
#: Gap left between two segments on the timeline [s].
SEGMENT_GAP_S = 1.0
#: A confirmed clock jump forward beyond this starts a new segment (the live daemon, which cannot look at the
#: following records, drops such a record as ``time_jump``) [s].
FORWARD_JUMP_S = 3600.0
#: Records on each side of a record (in the log's order, all message types) that its time is compared with.
NEIGHBOURS = 16
#: A record further than this ahead of (behind) the records before it and of most records after it is a
#: time-stamp outlier [s] (the cross-type jitter of a log's clocks is well under it).
OUTLIER_TOLERANCE_S = BACK_TOLERANCE_S


@dataclass(frozen=True)
class Stream:
    """Time-stamped samples of one quantity group: ``t`` [s, log timeline] and SI ``fields`` of equal length."""

    source: str
    t: np.ndarray
    fields: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.fields[name]

    def __contains__(self, name: str) -> bool:
        return name in self.fields

    def __len__(self) -> int:
        return len(self.t)

    @property
    def median_interval(self) -> float:
        """Median time between samples [s] (NaN with fewer than two samples)."""
        return float(np.median(np.diff(self.t))) if len(self.t) > 1 else math.nan


@dataclass
class Counters:
    """What a reader read and dropped.

    ``read`` counts the vehicle's decoded records per message type; ``dropped`` counts records or bytes set
    aside, keyed ``(reason, message type)`` (the type is ``"-"`` for undecodable bytes); ``other_senders``
    counts MAVLink packets of other system/component ids, per ``(sysid, compid)``; ``lost`` counts packets
    the vehicle sent that are not in the log (MAVLink sequence-number gaps): ``"gaps"`` and ``"packets"``
    (modulo 256: a gap of more than 255 packets counts as less).
    """

    read: Counter = field(default_factory=Counter)
    dropped: Counter = field(default_factory=Counter)
    other_senders: Counter = field(default_factory=Counter)
    lost: Counter = field(default_factory=Counter)

    def drop(self, reason: str, kind: str = "-", n: int = 1) -> None:
        if n:
            self.dropped[(reason, kind)] += n

    def by_reason(self) -> dict[str, int]:
        out: Counter = Counter()
        for (reason, _), n in self.dropped.items():
            out[reason] += n
        return dict(out)

    @property
    def n_read(self) -> int:
        return sum(self.read.values())

    @property
    def n_dropped(self) -> int:
        return sum(self.dropped.values())

    def summary(self) -> str:
        reasons = ", ".join(f"{k} {v}" for k, v in sorted(self.by_reason().items())) or "none"
        text = f"{self.n_read} records read; dropped: {reasons}"
        if self.lost:
            text += f"; lost in transmission: {self.lost['packets']} packets in {self.lost['gaps']} gaps"
        if self.other_senders:
            text += "; other senders: " + ", ".join(f"{s}/{c}: {n}" for (s, c), n in
                                                    sorted(self.other_senders.items()))
        return text


@dataclass
class TelemetryLog:
    """One log read: streams (see the module docstring), parameters, segments and counters."""

    path: str
    format: str  # "tlog", "dataflash-bin", "dataflash-text", "ulog"
    vehicle: str
    streams: dict[str, Stream]
    params: dict[str, float]
    segments: list[tuple[float, float]]
    counters: Counters
    notes: list[str] = field(default_factory=list)

    def __contains__(self, name: str) -> bool:
        return name in self.streams

    def get(self, name: str) -> Stream | None:
        return self.streams.get(name)

    @property
    def duration(self) -> float:
        """Sum of the segments' spans [s]."""
        return float(sum(b - a for a, b in self.segments))

    def summary(self) -> str:
        names = ", ".join(f"{k} ({v.source}, {len(v)})" for k, v in self.streams.items())
        return (f"{self.path}: {self.format}, {self.vehicle}, {len(self.segments)} segment(s) over "
                f"{self.duration:.1f} s; streams: {names}; {self.counters.summary()}")


def _future_max(t: np.ndarray, width: int) -> np.ndarray:
    """``out[i] = max(t[i+1 : i+1+width])`` (-inf where nothing follows), by doubling; ``width`` a power of 2."""
    m = np.concatenate([t[1:], np.full(width, -np.inf)])
    w = 1
    while w < width:
        m = np.maximum(m[:-w], m[w:])
        w *= 2
    return m[: len(t)]


#: Rows of neighbour windows sorted at once by :func:`_neighbour_stats` (bounds its memory: rows x NEIGHBOURS).
_CHUNK = 1 << 15


def _neighbour_stats(x: np.ndarray, k: int):
    """Per position of ``x`` (finite times in the log's order): the second largest of the ``k`` values before
    it (-inf with none; the largest with one) and the median of the ``k`` values after it (NaN with none).

    The second largest, not the largest, so that one outlier among the records before does not hide the
    next one; the median of the following records, so that one outlier among them does not confirm a jump.
    Memory: ``_CHUNK`` x ``k`` values at a time, whatever the log's length.
    """
    n = len(x)
    pad = np.full(k, np.nan)
    xp = np.concatenate([pad, x, pad])
    hi2 = np.full(n, -np.inf)
    med_next = np.full(n, np.nan)
    for a in range(0, n, _CHUNK):
        b = min(n, a + _CHUNK)
        rows = np.arange(b - a)
        before = np.sort(np.lib.stride_tricks.sliding_window_view(xp[a:b + k - 1], k), axis=1)  # NaN last
        cb = k - np.isnan(before).sum(axis=1)
        hi2[a:b] = np.where(cb >= 2, before[rows, np.maximum(cb - 2, 0)],
                            np.where(cb == 1, before[:, 0], -np.inf))
        after = np.sort(np.lib.stride_tricks.sliding_window_view(xp[a + k + 1:b + 2 * k], k), axis=1)
        ca = k - np.isnan(after).sum(axis=1)
        lo, hi = np.maximum((ca - 1) // 2, 0), np.maximum(ca // 2, 0)
        med_next[a:b] = np.where(ca > 0, 0.5 * (after[rows, lo] + after[rows, hi]), np.nan)
    return hi2, med_next


def time_outliers(t, kind, *, tolerance: float = OUTLIER_TOLERANCE_S, neighbours: int = NEIGHBOURS) -> np.ndarray:
    """The timestamp-outlier rule every reader applies: per record 0 (its time agrees with its neighbours),
    1 (a lone jump forward) or 2 (a lone jump back); records without a time (NaN) are 0.

    ``t`` [s] and ``kind`` are the records' times and stream keys in the log's order (file or arrival order,
    all message types together). Two tests, either one makes an outlier:

    - within one kind: a record ahead of the next record of its kind and of the one after that, while the
      record before it is not (its neighbours agree with each other, it does not): a jump forward of any
      size, 1;
    - against the log's sequence: a record more than ``tolerance`` ahead of (behind) the records before it
      (their second largest time) that the following records do not confirm (it is also more than
      ``tolerance`` ahead of (behind) the median of the next ``neighbours`` records, or nothing follows): 1
      (2). A jump the following records confirm is a real clock change (a gap, a reboot) and is kept.

    A lone jump back within ``tolerance`` is left to the per-kind order rule of :func:`resolve_clock`.
    Arrays of ``len(t)`` x ``neighbours`` values at most are allocated, never anything sized by a time span.
    """
    t = np.asarray(t, dtype=float)
    kind = np.asarray(kind)
    out = np.zeros(len(t), np.int8)
    timed = np.flatnonzero(np.isfinite(t))
    if timed.size < 2:
        return out
    x = t[timed]
    # within one kind (stable: each kind's records stay in the log's order)
    order = np.argsort(kind[timed], kind="stable")
    ks, us = kind[timed][order], x[order]
    m = len(us)
    nxt1 = np.zeros(m, bool)
    nxt1[:-1] = ks[1:] == ks[:-1]
    nxt2 = np.zeros(m, bool)
    nxt2[:-2] = ks[2:] == ks[:-2]
    prv = np.zeros(m, bool)
    prv[1:] = ks[1:] == ks[:-1]
    u1 = np.concatenate([us[1:], [np.nan]])
    u2 = np.concatenate([us[2:], [np.nan, np.nan]])
    u0 = np.concatenate([[np.nan], us[:-1]])
    with np.errstate(invalid="ignore"):
        fwd = nxt1 & (us > u1) & (~nxt2 | (us > u2)) & (~prv | (u0 <= u1))
    lone = np.zeros(len(x), bool)
    lone[order[fwd]] = True
    out[timed[lone]] = 1
    # against the log's sequence, the kind's outliers set aside
    rest = timed[~lone]
    xr = t[rest]
    hi2, med_next = _neighbour_stats(xr, neighbours)
    unconfirmed_fwd = np.isnan(med_next) | (xr > med_next + tolerance)
    unconfirmed_back = np.isnan(med_next) | (xr < med_next - tolerance)
    ahead = (xr > hi2 + tolerance) & unconfirmed_fwd
    behind = (xr < hi2 - tolerance) & unconfirmed_back
    out[rest[ahead]] = 1
    out[rest[behind]] = 2
    return out


@dataclass
class Clock:
    """Result of :func:`resolve_clock`: per record ``keep``, ``segment`` and ``timeline`` [s]."""

    keep: np.ndarray
    segment: np.ndarray
    timeline: np.ndarray
    segments: list[tuple[float, float]]


def _earliest_equal(members: np.ndarray, *cols: np.ndarray) -> np.ndarray:
    """For each of ``members`` (record indices, increasing), the earliest member whose key columns ``cols``
    (arrays of ``len(members)`` integers) all equal its own (itself when none is earlier)."""
    if not len(members):
        return members.copy()
    order = np.lexsort((members, *cols[::-1]))  # cols[0] the primary key; equal keys in the log's order
    same = np.ones(len(order) - 1, bool)
    for c in cols:
        cs = c[order]
        same &= cs[1:] == cs[:-1]
    starts = np.concatenate([[True], ~same])
    first = order[starts][np.cumsum(starts) - 1]
    out = np.empty(len(members), np.int64)
    out[order] = members[first]
    return out


def _anchor_rank(untimed: np.ndarray, kind: np.ndarray, anchor_key: np.ndarray) -> np.ndarray:
    """Rank of each record without a time among the records of its kind since its anchor's time changed last
    (``anchor_key``: the anchor time's bits per record, in the log's order), 0, 1, ...: so that two records of
    one kind between the same time stamps are told apart by their place, not taken for a repeat."""
    n = len(kind)
    block = np.cumsum(np.concatenate([[0], anchor_key[1:] != anchor_key[:-1]])) if n else np.zeros(0, np.int64)
    idx = np.flatnonzero(untimed)
    rank = np.zeros(n, np.int64)
    if idx.size:
        order = np.lexsort((idx, kind[idx], block[idx]))
        b, k = block[idx][order], kind[idx][order]
        starts = np.concatenate([[True], (b[1:] != b[:-1]) | (k[1:] != k[:-1])])
        pos = np.arange(len(order))
        rank[idx[order]] = pos - np.maximum.accumulate(np.where(starts, pos, 0))
    return rank


def repeated_records(t, kind, values, distinct=False) -> np.ndarray:
    """The earlier record each record repeats, by index, or -1 (the repeat rule every reader applies).

    ``t`` [s] (NaN: the record has no time of its own), ``kind`` (stream key) and ``values`` (an integer id
    of the record's values: equal ids for equal values, :func:`content_ids`) of the records in the log's order.
    A record with a time repeats the earliest record of its kind with the same time and values. A record
    without a time is compared by its place instead: its kind, values and the value of the latest time stamp
    before it (or of the first one after it), and, unless it is ``distinct`` (bool, per record or for all: its
    values tell it apart from every other record of its kind, a MAVLink sequence number or a GPS time among
    them), its rank among the records of its kind between those stamps. So a repeated stretch is recognised
    whole, while two records of one kind and equal values between the same time stamps (a vehicle at rest in
    a log timed by GPS alone) are both kept. Whether a repeat and its original are in the same segment is
    :func:`resolve_clock`'s to check. Arrays of ``len(t)`` values, sorted once per key.
    """
    return _repeats(t, kind, values, distinct)[0]


def _repeats(t, kind, values, distinct=False) -> tuple[np.ndarray, np.ndarray]:
    """:func:`repeated_records`, and whether each repeat was found by the first time stamp after it and its
    original (so that their segments are those of the stamps after them)."""
    t = np.asarray(t, dtype=float)
    kind = np.asarray(kind, np.int64)
    vid = np.asarray(values, np.int64)
    n = len(t)
    distinct = np.broadcast_to(np.asarray(distinct, bool), (n,))
    orig = np.full(n, -1, np.int64)
    after = np.zeros(n, bool)
    if n < 2:
        return orig, after
    idx = np.arange(n)
    timed = np.isfinite(t)
    bits = np.where(timed, t, 0.0).view(np.int64)
    found = _earliest_equal(idx[timed], kind[timed], bits[timed], vid[timed])
    orig[timed] = np.where(found != idx[timed], found, -1)
    untimed = ~timed
    if untimed.any() and timed.any():
        prev = np.maximum.accumulate(np.where(timed, idx, -1))
        nxt = np.minimum.accumulate(np.where(timed, idx, n)[::-1])[::-1]
        for anchor, ok in ((prev, prev >= 0), (nxt, nxt < n)):
            key = np.where(ok, bits[np.clip(anchor, 0, n - 1)], np.iinfo(np.int64).min)
            ranked = untimed & ~distinct
            if anchor is nxt:  # ranked from the end: the same place before the next stamp
                rank = _anchor_rank(ranked[::-1], kind[::-1], key[::-1])[::-1]
            else:
                rank = _anchor_rank(ranked, kind, key)
            sel = untimed & ok
            m = idx[sel]
            found = _earliest_equal(m, kind[sel], key[sel], rank[sel], vid[sel])
            hit = (found != m) & (orig[m] < 0)
            orig[m[hit]] = found[hit]
            after[m[hit]] = anchor is nxt
    return orig, after


def content_ids(rows: np.ndarray) -> np.ndarray:
    """An integer id per row of ``rows`` (2-D, one row per record): equal ids for bit-identical rows."""
    rows = np.ascontiguousarray(np.asarray(rows, float).reshape(len(rows), -1))
    if not len(rows):
        return np.zeros(0, np.int64)
    keys = rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel()
    return np.unique(keys, return_inverse=True)[1].reshape(-1).astype(np.int64)


#: Times the repeat rule re-resolves the clock with repeats found across segments put back (a reboot's record
#: equal to one before it, a coincidence) before it keeps what it has.
_REPEAT_ROUNDS = 4


def resolve_clock(t, kind, counters: Counters, names=None, *, strict: bool = True,
                  late_reason: str | None = None, values=None, distinct=False) -> Clock:
    """Vehicle clock of records in the log's order: drop repeats, outliers and late packets, split at reboots,
    one timeline.

    Parameters
    ----------
    t : array_like
        The record's own vehicle time [s], NaN where the record has none (it then takes the time of the
        latest kept record before it; records before any timed record are dropped as ``no_clock``).
    kind : array_like of int
        Stream key per record (message type and instance): time must increase within one kind.
    counters : Counters
        Dropped records are counted here as ``duplicate_record`` (:func:`repeated_records`), ``time_outlier``
        (:func:`time_outliers`), ``late_packet``, ``time_backwards``, ``duplicate_time`` or ``no_clock``,
        under ``names[kind]`` when given.
    strict : bool
        Two records of one kind with the same time: the second is a duplicate (MAVLink, ULog) or kept (the
        dataflash logs' millisecond clock may repeat).
    late_reason : str, optional
        The reason a record behind the clock is counted under: ``"late_packet"`` (default with ``strict``:
        a MAVLink stream, where packets arrive late) or ``"time_outlier"`` (default otherwise; logs written
        on board have no late packets).
    values : array_like of int, optional
        An id of each record's values (:func:`content_ids`): with it, a record that repeats an earlier record
        of its segment (:func:`repeated_records`) is dropped before the clock rule. A repeat found in a later
        segment than its original (a reboot's record equal to one before the reboot) is put back.
    distinct : bool or array_like of bool
        Records whose values tell them apart from every other record of their kind (:func:`repeated_records`).
    """
    t = np.asarray(t, dtype=float)
    kind = np.asarray(kind)
    n = len(t)
    rep = np.zeros(n, bool)
    if values is not None and n:
        orig, after = _repeats(t, kind, values, distinct)
        rep = orig >= 0
    keep, seg, local, reasons = _clock_core(t, kind, strict, ~rep)
    idx = np.arange(n)
    for _ in range(_REPEAT_ROUNDS):
        if not rep.any():
            break
        # a repeat is one of its original's segment: that of the latest kept record at or before each (of the
        # first kept time stamp at or after each, for a repeat found by the stamp after it)
        latest = np.maximum.accumulate(np.where(keep, idx, -1))
        seg_before = np.where(latest >= 0, seg[np.clip(latest, 0, None)], 0)
        nxt = np.minimum.accumulate(np.where(keep & np.isfinite(t), idx, n)[::-1])[::-1]
        seg_after = np.where(nxt < n, seg[np.clip(nxt, None, n - 1)], seg.max(initial=0))
        o = np.clip(orig, 0, None)
        elsewhere = rep & (np.where(after, seg_after != seg_after[o], seg_before != seg_before[o]))
        if not elsewhere.any():
            break
        rep &= ~elsewhere
        keep, seg, local, reasons = _clock_core(t, kind, strict, ~rep)
    reasons[rep] = 7
    late = late_reason or ("late_packet" if strict else "time_outlier")
    labels = {7: "duplicate_record", 1: late, 2: "time_backwards", 3: "duplicate_time", 5: "no_clock",
              6: "time_outlier"}
    for code, label in labels.items():
        idx = np.flatnonzero(reasons == code)
        if idx.size:
            kinds, counts = np.unique(kind[idx], return_counts=True)
            for kk, c in zip(kinds.tolist(), counts.tolist(), strict=True):
                counters.drop(label, names[kk] if names is not None else str(kk), c)
    timeline = np.full(n, np.nan)
    spans: list[tuple[float, float]] = []
    kept = np.flatnonzero(keep)  # in the log's order, so their segments never decrease
    if kept.size:
        ks, lk = seg[kept], local[kept]
        starts = np.flatnonzero(np.concatenate([[True], ks[1:] != ks[:-1]]))
        lo, hi = np.minimum.reduceat(lk, starts), np.maximum.reduceat(lk, starts)
        offsets = np.zeros(len(starts))
        for j in range(1, len(starts)):
            offsets[j] = hi[j - 1] + offsets[j - 1] + SEGMENT_GAP_S - lo[j]
        timeline[kept] = lk + np.repeat(offsets, np.diff(np.append(starts, len(kept))))
        spans = [(float(a + o), float(b + o)) for a, b, o in zip(lo, hi, offsets, strict=True)]
    return Clock(keep, seg, timeline, spans)


def _clock_core(t: np.ndarray, kind: np.ndarray, strict: bool, active: np.ndarray):
    """The clock rule on the ``active`` records (the others are passed over, as if not in the log):
    per record ``keep``, ``segment``, own time and reason code (0 kept, 1 behind the clock, 2 backwards,
    3 duplicate, 5 no clock, 6 outlier; inactive records 0 and not kept)."""
    n = len(t)
    keep = np.zeros(n, bool)
    seg = np.zeros(n, np.int64)
    local = np.full(n, np.nan)
    reasons = np.zeros(n, np.int8)
    on = np.flatnonzero(active)
    ta, ka = t[on], kind[on]
    lone = time_outliers(ta, ka)
    ra = np.zeros(len(on), np.int8)
    ra[lone == 1] = 6
    ra[lone == 2] = 1
    timed = np.flatnonzero(np.isfinite(ta) & (lone == 0))
    fut = np.full(len(on), -np.inf)
    fut[timed] = _future_max(ta[timed], LOOKAHEAD)
    keep_a = np.zeros(len(on), bool)
    seg_a = np.zeros(len(on), np.int64)
    local_a = np.full(len(on), np.nan)
    last: dict = {}
    seg_max = -math.inf
    segment = -1
    carried = math.nan
    tl = ta.tolist()
    kl = ka.tolist()
    fl = fut.tolist()
    ll = lone.tolist()
    for i in range(len(on)):
        if ll[i]:
            continue
        ti = tl[i]
        if ti != ti:  # NaN: no own clock
            if segment < 0:
                ra[i] = 5
                continue
            keep_a[i] = True
            seg_a[i] = segment
            local_a[i] = carried
            continue
        k = kl[i]
        if segment < 0:
            segment, seg_max = 0, ti
        elif ti < seg_max - BACK_TOLERANCE_S:
            if fl[i] >= seg_max - BACK_TOLERANCE_S or fl[i] == -math.inf:
                ra[i] = 1
                continue
            segment += 1
            seg_max = ti
            last = {}
        elif ti > seg_max + FORWARD_JUMP_S:  # confirmed (not an outlier): a new time base
            segment += 1
            seg_max = ti
            last = {}
        prev = last.get(k)
        if prev is not None and (ti < prev or (strict and ti == prev)):
            ra[i] = 2 if ti < prev else 3
            continue
        last[k] = ti
        if ti > seg_max:
            seg_max = ti
        carried = ti
        keep_a[i] = True
        seg_a[i] = segment
        local_a[i] = ti
    keep[on], seg[on], local[on], reasons[on] = keep_a, seg_a, local_a, ra
    return keep, seg, local, reasons


class Records:
    """Rows of each message type in arrival order, collected before the clock is resolved.

    ``add(name, t, row)`` appends a record (``t`` [s] or NaN) and its field values; :meth:`finish` resolves
    the clock (repeated records dropped by their values, :func:`resolve_clock`) and returns, per message type,
    ``(timeline, segment, columns)`` of the kept rows.
    """

    def __init__(self) -> None:
        self.t: list[float] = []
        self.kind: list[int] = []
        self.kind_ids: dict[str, int] = {}
        self.rows: dict[str, list] = {}
        self.seq: dict[str, list[int]] = {}
        self.columns: dict[str, tuple[str, ...]] = {}
        self.number: list[int] = []

    def add(self, name: str, t: float, row: tuple, columns: tuple[str, ...], kind: str | None = None,
            number: int | None = None) -> None:
        """``number``: one that tells the record apart from the others of its kind (a MAVLink sequence number),
        compared with its values by the repeat rule (:func:`repeated_records`, ``distinct``)."""
        key = kind or name
        kid = self.kind_ids.setdefault(key, len(self.kind_ids))
        if name not in self.rows:
            self.rows[name], self.seq[name], self.columns[name] = [], [], columns
        self.seq[name].append(len(self.t))
        self.rows[name].append(row)
        self.t.append(t)
        self.kind.append(kid)
        self.number.append(-1 if number is None else number)

    def finish(self, counters: Counters, *, strict: bool = True):
        names = {v: k for k, v in self.kind_ids.items()}
        data, seqs = {}, {}
        vid = np.zeros(len(self.t), np.int64)
        number = np.array(self.number, np.int64)
        base = 0
        for name, rows in self.rows.items():
            seqs[name] = np.array(self.seq[name], np.int64)
            data[name] = np.array(rows, dtype=float).reshape(len(rows), -1)
            ids = content_ids(np.column_stack([data[name], number[seqs[name]]]))
            vid[seqs[name]] = ids + base  # the repeat rule compares the values: one id space for all types
            base += int(ids.max(initial=-1)) + 1
        clock = resolve_clock(np.array(self.t, float), np.array(self.kind, np.int64), counters, names,
                              strict=strict, values=vid, distinct=number >= 0)
        out = {}
        for name in self.rows:
            seq = seqs[name]
            k = clock.keep[seq]
            rows = data[name][k]
            cols = {c: rows[:, j] for j, c in enumerate(self.columns[name])}
            out[name] = (clock.timeline[seq][k], clock.segment[seq][k], cols)
        return out, clock.segments


#: Physical plausibility bounds of every converted SI value, per stream and field: ``(low, high)``, inclusive.
#: Wide enough for any flight of this aircraft class (and for the crash of a small multicopter: 10 g, 2000
#: deg/s), so that a value outside is damage (a flipped bit, a damaged format letter), not flight.
#: Roll and yaw are accepted within +-2 pi (ArduPilot logs yaw as 0..360 deg) and then wrapped into
#: [-pi, pi); pitch within +-pi/2. Fields not listed (servo outputs, the collective) are not checked.
PI_TOL = math.pi + 1e-6
PLAUSIBLE: dict[str, dict[str, tuple[float, float]]] = {
    "attitude": {"roll": (-2 * PI_TOL, 2 * PI_TOL), "pitch": (-math.pi / 2 - 1e-3, math.pi / 2 + 1e-3),
                 "yaw": (-2 * PI_TOL, 2 * PI_TOL), "p": (-70.0, 70.0), "q": (-70.0, 70.0), "r": (-70.0, 70.0)},
    "gyro": {"p": (-70.0, 70.0), "q": (-70.0, 70.0), "r": (-70.0, 70.0)},
    "accel": {k: (-50 * 9.80665, 50 * 9.80665) for k in ("ax", "ay", "az")},
    "velocity_ned": {k: (-200.0, 200.0) for k in ("vn", "ve", "vd")},
    "climb": {"climb": (-200.0, 200.0)},
    "position_ned": {"n": (-2e6, 2e6), "e": (-2e6, 2e6), "d": (-2e4, 2e4)},
    "global_position": {"lat": (-math.pi / 2 - 1e-9, math.pi / 2 + 1e-9), "lon": (-PI_TOL, PI_TOL),
                        "alt": (-500.0, 2e4)},
    "airspeed": {"airspeed": (-20.0, 200.0)},
    "pressure": {"pressure": (1000.0, 120000.0), "temperature": (173.0, 373.0)},
    "rotor_speed": {"omega": (0.0, 3000.0)},
    "wind": {k: (-100.0, 100.0) for k in ("wn", "we", "wd")},
    "controls": {k: (-math.pi / 2, math.pi / 2) for k in ("theta0", "A1", "B1")},
}
#: A stream with more than this fraction of one field's values implausible (and at least
#: :data:`BAD_FORMAT_MIN` of them) is a damaged format: dropped whole.
BAD_FORMAT_FRACTION = 0.5
BAD_FORMAT_MIN = 10


def check_plausible(log: TelemetryLog) -> None:
    """The plausibility rule every reader's streams go through (:func:`service.telemetry.read_log`), in place.

    A sample (one time of a stream) with a value outside :data:`PLAUSIBLE` (or infinite) is dropped and
    counted ``implausible_value`` under ``SOURCE.stream``; a stream where more than
    :data:`BAD_FORMAT_FRACTION` of one field's finite values (and at least :data:`BAD_FORMAT_MIN`) are
    implausible (a damaged format: a wrong scale or type) is dropped whole, its samples counted
    ``bad_format``, and the log notes say so. NaN values (not measured) are left as they are. Roll and yaw
    are then wrapped into [-pi, pi). A value that is plausible but wrong cannot be told from a right one.
    """
    for name in list(log.streams):
        bounds = PLAUSIBLE.get(name)
        if not bounds:
            continue
        s = log.streams[name]
        key = f"{s.source}.{name}"
        bad = np.zeros(len(s), bool)
        worst = None
        for fld, (lo, hi) in bounds.items():
            v = s.fields.get(fld)
            if v is None:
                continue
            v = np.asarray(v, float)
            with np.errstate(invalid="ignore"):
                out = ~np.isnan(v) & ~((v >= lo) & (v <= hi))
            finite = int((~np.isnan(v)).sum())
            if out.sum() >= BAD_FORMAT_MIN and out.sum() > BAD_FORMAT_FRACTION * finite:
                worst = (fld, int(out.sum()), finite)
            bad |= out
        if worst is not None:
            log.counters.drop("bad_format", key, len(s))
            fld, nb, nf = worst
            log.notes.append(f"{key}: {nb} of {nf} {fld} values are physically implausible (a damaged format): "
                             "the stream is not used")
            del log.streams[name]
            continue
        fields = s.fields
        if bad.any():
            log.counters.drop("implausible_value", key, int(bad.sum()))
            fields = {k: np.asarray(v)[~bad] for k, v in fields.items()}
        if name == "attitude":
            fields = dict(fields)
            for fld in ("roll", "yaw"):
                if fld in fields:
                    fields[fld] = (np.asarray(fields[fld], float) + np.pi) % (2 * np.pi) - np.pi
        if bad.any() or name == "attitude":
            log.streams[name] = Stream(s.source, s.t[~bad], fields)
