"""Cockpit advisories with hysteresis (docs/architecture.md §6, docs/service.md).

One small pure state machine per (observer, metric): :func:`step` takes the previous :class:`AdvisoryState`, the
time and the level toward the observer, and returns the new state and an event (raised / cleared) or None.

- raised when the level reaches ``on_db`` and the advisory has been clear for at least ``hold_s``;
- cleared when the level falls to ``on_db - hysteresis_db`` or below and it has been raised for at least
  ``hold_s``; between the two thresholds nothing changes. With both a hysteresis band and a minimum hold time
  a level that hovers around the threshold cannot make the advisory chatter;
- a NaN level (a flagged or missing sample) changes nothing.

The remedy is not a fixed string: :func:`remedy` takes finite differences of the table's level at the current
table point (a caller-supplied ``level(mu, alpha_tpp, ct) -> dB``, e.g. BVISPL toward the observer read from
the table) in alpha_TPP and C_T, keeps the changes that lower the level by at least ``min_gain_db``, and words
them for the pilot: alpha_TPP down = "shallower descent or less aft cyclic" (the TPP tilts forward relative to
the flight path), alpha_TPP up = "steeper descent or more aft cyclic", C_T up = "more collective", C_T down =
"less collective" (docs/frames.md signs). The better one comes first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from tablegen.errors import InputRangeError

PHRASES = {
    ("alpha", -1): "shallower descent or less aft cyclic",
    ("alpha", +1): "steeper descent or more aft cyclic",
    ("ct", +1): "more collective",
    ("ct", -1): "less collective",
}


@dataclass(frozen=True)
class AdvisorySettings:
    """Thresholds [dB], minimum hold time [s], and the steps of the remedy's finite differences: alpha_step [rad],
    ct_step (fraction of C_T), min_gain_db (smallest reduction worth suggesting)."""

    on_db: float
    hysteresis_db: float = 3.0
    hold_s: float = 5.0
    alpha_step: float = math.radians(1.0)
    ct_step: float = 0.05
    min_gain_db: float = 0.2
    metric: str = "BVI"

    def __post_init__(self):
        for key in ("on_db", "hysteresis_db", "hold_s", "alpha_step", "ct_step", "min_gain_db"):
            v = getattr(self, key)
            if not math.isfinite(v):
                raise InputRangeError(f"{key}: {v}; expected a finite number")
        if self.hysteresis_db < 0 or self.hold_s < 0 or self.alpha_step <= 0 or not 0 < self.ct_step < 1:
            raise InputRangeError(
                f"advisory settings: hysteresis_db {self.hysteresis_db}, hold_s {self.hold_s}, alpha_step "
                f"{self.alpha_step}, ct_step {self.ct_step}; expected hysteresis >= 0, hold >= 0, alpha_step > 0, "
                "0 < ct_step < 1")

    @property
    def off_db(self) -> float:
        return self.on_db - self.hysteresis_db


@dataclass(frozen=True)
class AdvisoryState:
    """active; since: time of the last change [s] (-inf: never); message of the active advisory."""

    active: bool = False
    since: float = -math.inf
    message: str = ""


@dataclass(frozen=True)
class AdvisoryEvent:
    kind: str  # "raised" or "cleared"
    observer: str
    time: float
    level_db: float
    message: str


def remedy(level, mu, alpha_tpp, ct, settings: AdvisorySettings):
    """Pilot actions that lower ``level(mu, alpha_tpp, ct)`` [dB], best first, as ``[(phrase, gain_db), ...]``.

    One-sided finite differences in both directions of alpha_TPP (``settings.alpha_step``) and C_T
    (``settings.ct_step`` times C_T) at fixed mu; per variable the better direction is kept if it lowers the level
    by at least ``settings.min_gain_db``.
    """
    base = level(mu, alpha_tpp, ct)
    if not math.isfinite(base):
        return []
    out = []
    da, dc = settings.alpha_step, settings.ct_step * ct
    for var, trials in (("alpha", ((-1, (mu, alpha_tpp - da, ct)), (+1, (mu, alpha_tpp + da, ct)))),
                        ("ct", ((+1, (mu, alpha_tpp, ct + dc)), (-1, (mu, alpha_tpp, ct - dc))))):
        best = None
        for sign, args in trials:
            gain = base - level(*args)
            if math.isfinite(gain) and (best is None or gain > best[1]):
                best = (sign, gain)
        if best is not None and best[1] >= settings.min_gain_db:
            out.append((PHRASES[(var, best[0])], best[1]))
    out.sort(key=lambda x: -x[1])
    return out


def message(observer: str, level_db: float, actions, metric: str = "BVI") -> str:
    """``"BVI toward <observer> high (87 dB) - shallower descent or less aft cyclic, or more collective"``."""
    text = f"{metric} toward {observer} high ({level_db:.0f} dB)"
    if actions:
        text += " - " + ", or ".join(a for a, _ in actions)
    return text


def may_change(state: AdvisoryState, level_db: float, settings: AdvisorySettings) -> bool:
    """Whether this level could raise (inactive, at or above ``on_db``) or clear (active, at or below
    ``off_db``) the advisory; :func:`step` changes it only then, and once the hold time has passed."""
    if not math.isfinite(level_db):
        return False
    return level_db <= settings.off_db if state.active else level_db >= settings.on_db


def step(state: AdvisoryState, t: float, level_db: float, observer: str, settings: AdvisorySettings,
         actions=None):
    """Advance one observer's advisory to time t [s] with the level toward it [dB].

    ``actions``: the remedy at this sample (:func:`remedy`), or a callable returning it (evaluated only when the
    advisory is raised). Returns ``(new_state, event or None)``.
    """
    if not may_change(state, level_db, settings) or t - state.since < settings.hold_s:
        return state, None
    if not state.active:
        acts = actions() if callable(actions) else (actions or [])
        text = message(observer, level_db, acts, settings.metric)
        return AdvisoryState(True, t, text), AdvisoryEvent("raised", observer, t, level_db, text)
    text = f"{settings.metric} toward {observer} cleared ({level_db:.0f} dB)"
    return AdvisoryState(False, t, ""), AdvisoryEvent("cleared", observer, t, level_db, text)


def run(times, levels, observer: str, settings: AdvisorySettings, actions=None):
    """Drive :func:`step` over a series (replay); returns the final state and the list of events."""
    state, events = AdvisoryState(), []
    for t, lv in zip(times, levels, strict=True):
        state, ev = step(state, float(t), float(lv), observer, settings, actions)
        if ev is not None:
            events.append(ev)
    return state, events
