"""The online pipeline: state -> quasi-steady rotor -> table lookup -> observers -> propagation -> advisories.

One :class:`Pipeline` serves ``qsam replay`` (a whole state series at once, :meth:`Pipeline.run`) and the
live daemon (one sample at a time, :meth:`Pipeline.step`); every stage is a pure function of the service
modules (docs/architecture.md §4-6, docs/service.md):

1. :func:`service.qsam.map_states` / :func:`~service.qsam.map_sample`: rotor force -> controls -> quasi-steady
   flapping -> (mu, alpha_TPP, C_T), with ``outside_model`` flags;
2. :func:`service.observers.observer_geometry`: each observer as (azimuth, elevation, distance) in TPP axes;
3. :meth:`tablegen.table.Table.harmonics`: the 40 BPF harmonics of the total toward each observer at r_ref,
   clamped to the grid and flagged ``outside_envelope`` (never extrapolated);
4. :func:`service.propagation.propagate_harmonics` and :func:`~service.propagation.band_metrics`: spreading,
   ISO 9613-1 absorption per harmonic, optional ground reflection, then OASPL / LF / BVISPL / dBA rebuilt from
   the harmonics; the time a ground observer hears it is the emission time plus r / c;
5. :func:`service.advisories.step` per observer on BVISPL, with hysteresis and a remedy from the table's
   gradient at the current state.

A prediction is never made from stale data: a sample whose state rests on a stale input (attitude,
accelerometer, velocity) is marked ``stale`` and its levels are NaN. A state the rotor model cannot represent
(``outside_model``: e.g. a multicopter's thrust coefficient) gets no levels either. A state inside the model but
beyond the table's grid gets the levels of the nearest grid edge, flagged ``outside_envelope``; such levels never
raise or clear an advisory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from service.advisories import AdvisorySettings, AdvisoryState, may_change, remedy, step
from service.observers import observer_geometry, observer_geometry_one
from service.propagation import band_metrics, propagate_harmonics
from service.qsam import QsamModel, TablePoint, describe_reasons, map_sample, map_states
from tablegen.aircraft import load_aircraft_text
from tablegen.errors import ConfigError

#: State fields a prediction rests on; a sample where any is stale gives no prediction.
REQUIRED = ("theta", "q", "u", "w", "fx", "fz")
#: Metrics per observer in the outputs.
LEVELS = ("oaspl_db", "lf_db", "bvispl_db", "oaspl_dba")


def check_table_for_config(table, config) -> None:
    """Refuse a table built for another aircraft than the configuration names (one clear line)."""
    built_for = table.provenance.get("aircraft_name", "")
    if config.aircraft and built_for != config.aircraft:
        raise ConfigError(f"table {table.path}: built for the aircraft {built_for!r}; the configuration "
                          f"{config.path or ''} expects {config.aircraft!r} ([table] aircraft)")  # fmt: skip


@dataclass
class Predictions:
    """Predictions over a series (arrays (n,) or (n, n_observers)); ``events`` the advisory changes."""

    t: np.ndarray
    observers: tuple
    mu: np.ndarray
    alpha_tpp: np.ndarray
    ct: np.ndarray
    theta0: np.ndarray
    B1: np.ndarray
    a1: np.ndarray
    outside_model: np.ndarray
    outside_reason: np.ndarray
    outside_envelope: np.ndarray
    stale: np.ndarray
    azimuth: np.ndarray
    elevation: np.ndarray
    distance: np.ndarray
    t_heard: np.ndarray
    levels: dict
    advisory: np.ndarray
    events: list = field(default_factory=list)

    def __len__(self) -> int:
        return self.t.size


class Pipeline:
    """The pipeline of one table and one service configuration (module docstring).

    Parameters
    ----------
    table : tablegen.table.Table
        An open table (checked against ``config`` by :func:`check_table_for_config`).
    config : service.config.ServiceConfig
    """

    def __init__(self, table, config):
        check_table_for_config(table, config)
        self.table = table
        self.config = config
        prov = table.provenance
        self.aircraft = load_aircraft_text(prov["aircraft_toml"], f"{table.path} (aircraft_toml)")
        self.model = QsamModel.from_aircraft(self.aircraft, config.mass)
        self.r_ref = float(table.reference_radius)
        self.bpf = float(prov.get("bpf_hz") or self.aircraft.rotor.n_blades * self.aircraft.rotor.omega / (2 * math.pi))
        self.observers = tuple(config.observers)
        self.names = tuple(o.name for o in self.observers)
        self.settings = {o.name: AdvisorySettings(**{**_settings_dict(config.advisory),
                                                     "on_db": config.thresholds.get(o.name, config.advisory.on_db)})
                         for o in self.observers}  # fmt: skip
        self.ground_down = None
        if config.propagation.ground != "none" and config.ground_altitude is not None:
            ref_alt = config.reference.altitude if config.reference is not None else 0.0
            self.ground_down = -(config.ground_altitude - ref_alt)
        self._adv = {n: AdvisoryState() for n in self.names}
        self._last = None

    # ------------------------------------------------------------------ one sample at a time (live)
    def reset(self) -> None:
        self._adv = {n: AdvisoryState() for n in self.names}
        self._last = None

    def _levels_at(self, mu, alpha, ct, geo, i):
        """Harmonics toward every observer at one state -> propagated metrics; returns (metrics, outside)."""
        az, el = geo.azimuth[i], geo.elevation[i]
        ok = np.isfinite(az) & np.isfinite(el)
        outside = False
        if ok.all():  # the usual case: every observer has a direction
            look = self.table.harmonics(mu, alpha, ct, az, el)
            ms, outside = look.values, bool(look.outside_envelope)
        else:
            ms = np.full((len(self.names), 40), np.nan)
            if ok.any():
                look = self.table.harmonics(mu, alpha, ct, az[ok], el[ok])
                ms[ok] = look.values
                outside = bool(look.outside_envelope)
        prop = propagate_harmonics(ms, self.r_ref, geo.distance[i], self.bpf, self.config.propagation,
                                   image_distance=geo.image_distance[i] if self.ground_down is not None else None)
        return band_metrics(prop, self.bpf, harmonics=False), outside

    def _series_levels(self, tp, geo, valid):
        """The table read for all ``valid`` samples at once (samples in the same grid cell together), then the
        propagation: ``(mean squares (n, k, 40) [Pa^2], outside_envelope (n,), band metrics)``."""
        n, k = len(valid), len(self.names)
        ms = np.full((n, k, 40), np.nan)
        outside_env = np.zeros(n, dtype=bool)
        dir_ok = np.isfinite(geo.azimuth) & np.isfinite(geo.elevation)
        rows = np.nonzero(valid)[0]
        if rows.size:
            idx = self.table.directions(np.where(dir_ok[rows], geo.azimuth[rows], 0.0),
                                        np.where(dir_ok[rows], geo.elevation[rows], 0.0))  # fmt: skip
            vals, out_env, _ = self.table.harmonics_series(tp.mu[rows], tp.alpha_tpp[rows], tp.ct[rows], idx)
            vals[~dir_ok[rows]] = np.nan
            ms[rows] = vals
            outside_env[rows] = out_env
        prop = propagate_harmonics(ms, self.r_ref, geo.distance, self.bpf, self.config.propagation,
                                   image_distance=geo.image_distance if self.ground_down is not None else None)
        with np.errstate(invalid="ignore"):
            met = band_metrics(prop, self.bpf)
        return ms, outside_env, met

    def _advise(self, t, mu, alpha, ct, geo, i, bvispl):
        events = []
        for j, name in enumerate(self.names):
            offset = float(bvispl[j])
            st, cfg = self._adv[name], self.settings[name]
            if not may_change(st, offset, cfg):
                continue  # the advisory cannot change: no remedy to look up (advisories.step returns it as is)
            az, el = float(geo.azimuth[i, j]), float(geo.elevation[i, j])

            def actions(name=name, az=az, el=el, offset=offset):
                base = float(self.table.level(mu, alpha, ct, az, el, metric="bvispl_db").values)
                shift = offset - base  # propagation: constant for small changes of the state

                def level(m, a, c):
                    return float(self.table.level(m, a, c, az, el, metric="bvispl_db").values) + shift

                return remedy(level, mu, alpha, ct, self.settings[name])

            self._adv[name], ev = step(self._adv[name], t, offset, name, self.settings[name], actions)
            if ev is not None:
                events.append(ev)
        return events

    def _geometry_rows(self, t, geo, i) -> dict:
        """Per observer (azimuth, elevation [rad], distance [m], time heard [s], NaN for directions) at sample i."""
        c = self.config.propagation.speed_of_sound
        path = geo.path_distance
        return {name: (float(geo.azimuth[i, j]), float(geo.elevation[i, j]), float(geo.distance[i, j]),
                       float(t) + float(path[i, j]) / c if geo.ground[j] else math.nan)
                for j, name in enumerate(self.names)}  # fmt: skip

    def active_advisories(self) -> list[str]:
        return [s.message for s in self._adv.values() if s.active]

    # ------------------------------------------------------------------ a whole series (replay)
    def run(self, state, progress=None) -> Predictions:
        """Predictions at every sample of a :class:`service.state.State` (replay, as fast as possible)."""
        n = len(state)
        stale = np.zeros(n, dtype=bool)
        for name in REQUIRED:
            f = state.fields.get(name)
            stale |= np.ones(n, dtype=bool) if f is None else (np.asarray(f.stale, bool) | ~np.isfinite(f.values))
        rho = state.density
        tp = map_states(self.model, rho=rho, u=state.u, w=state.w, q=state.q, fx=state.fx, fz=state.fz,
                        omega=state.omega, theta0=_opt(state, "theta0"), B1=_opt(state, "B1"))  # fmt: skip
        position = None
        if all(x in state.fields for x in ("n", "e", "d")):
            position = np.stack([state.n, state.e, state.d], axis=1)
        heading = np.nan_to_num(_opt(state, "psi", 0.0))
        roll = np.nan_to_num(_opt(state, "phi", 0.0))
        kw = {"pitch": np.nan_to_num(state.theta), "tpp_tilt": np.nan_to_num(tp.tpp_tilt), "b1": np.nan_to_num(tp.b1),
              "heading": heading, "roll": roll, "track": _track(state, heading), "position": position,
              "default_distance": self.r_ref, "ground_down": self.ground_down}
        c = self.config.propagation.speed_of_sound
        # looked up where the table's observer moving with the hub has the same emission geometry
        geo = observer_geometry(self.observers, **kw, velocity=_air_velocity_ned(state), speed_of_sound=c)
        valid = ~stale & ~np.asarray(tp.outside_model, bool) & np.isfinite(tp.mu) & np.isfinite(tp.alpha_tpp) \
            & np.isfinite(tp.ct) & (np.nan_to_num(tp.ct) > 0)
        if progress is not None:
            progress(0, n)
        ms, outside_env, met = self._series_levels(tp, geo, valid)
        if progress is not None:
            progress(n, n)
        has = np.isfinite(ms[..., 0])
        levels = {m: np.where(has, np.asarray(getattr(met, m)), np.nan) for m in LEVELS}
        advisory = np.full(n, "", dtype=object)
        events = []
        self.reset()
        current = ""
        on = np.array([self.settings[name].on_db for name in self.names])
        maybe = np.any(np.nan_to_num(levels["bvispl_db"], nan=-np.inf) >= on[None, :], axis=1)
        for i in range(n):
            if not maybe[i] and not current:  # nothing active and nothing loud: no advisory can change
                continue
            if valid[i] and not outside_env[i]:  # clamped levels never raise or clear an advisory
                events += self._advise(float(state.t[i]), float(tp.mu[i]), float(tp.alpha_tpp[i]), float(tp.ct[i]),
                                       geo, i, levels["bvispl_db"][i])  # fmt: skip
                current = " | ".join(self.active_advisories())
            advisory[i] = current
        t_heard = np.where(geo.ground[None, :], state.t[:, None] + geo.path_distance / c, np.nan)
        return Predictions(
            t=np.asarray(state.t, float), observers=self.names, mu=tp.mu, alpha_tpp=tp.alpha_tpp, ct=tp.ct,
            theta0=tp.theta0, B1=tp.B1, a1=tp.a1, outside_model=np.asarray(tp.outside_model, bool),
            outside_reason=np.asarray(tp.outside_reason), outside_envelope=outside_env, stale=stale,
            azimuth=geo.azimuth, elevation=geo.elevation, distance=geo.distance, t_heard=t_heard, levels=levels,
            advisory=advisory, events=events,
        )  # fmt: skip

    # ------------------------------------------------------------------ one sample (live)
    def step(self, t, *, rho, u, w, q, fx, fz, theta, omega=None, theta0=None, B1=None, heading=0.0, roll=0.0,
             track=None, position=None, air_velocity=None):
        """One live prediction: a dict with the Q-SAM state, flags, per-observer ``levels``, ``geometry``
        (:meth:`_geometry_rows`) and advisory ``events`` (levels and geometry empty outside the model).

        ``air_velocity`` (north, east, down) [m/s] is the rotor's velocity through the air, sideslip included
        (the ground velocity minus the wind, as :meth:`run` takes it); without it, (u, 0, w) rotated to NED."""
        tp, out = self._map(t, rho=rho, u=u, w=w, q=q, fx=fx, fz=fz, omega=omega, theta0=theta0, B1=B1)
        if not (math.isfinite(tp.mu) and math.isfinite(tp.alpha_tpp) and math.isfinite(tp.ct) and tp.ct > 0):
            return out
        self._last = tp
        if tp.outside_model:
            return out
        pos = None if position is None else np.asarray(position, float).reshape(1, 3)
        geo = observer_geometry_one(self.observers, pitch=theta, tpp_tilt=tp.tpp_tilt, b1=tp.b1, heading=heading,
                                    roll=roll, track=track, position=pos, default_distance=self.r_ref,
                                    ground_down=self.ground_down,
                                    velocity=_live_air_velocity(air_velocity, u, w, theta, heading, roll),
                                    speed_of_sound=self.config.propagation.speed_of_sound)  # fmt: skip
        met, outside = self._levels_at(tp.mu, tp.alpha_tpp, tp.ct, geo, 0)
        out["geometry"] = self._geometry_rows(t, geo, 0)
        out["outside_envelope"] = outside
        cols = [np.asarray(getattr(met, m)).tolist() for m in LEVELS]
        out["levels"] = {name: dict(zip(LEVELS, (c[j] for c in cols), strict=True))
                         for j, name in enumerate(self.names)}
        if not outside:
            out["events"] = self._advise(float(t), tp.mu, tp.alpha_tpp, tp.ct, geo, 0, met.bvispl_db)
        out["advisory"] = " | ".join(self.active_advisories())
        return out

    def rehearse(self, t, **inputs) -> dict:
        """:meth:`step` without its effects: the advisory states and the solver's warm start are as before, so
        the next :meth:`step` gives what it would have given without this call (tests/test_pipeline_live.py).
        The daemon's pre-warm (service/daemon.py) runs it just before a periodic input's next sample is due,
        so that the sample's own prediction finds the code and the data in the caches."""
        adv, last = self._adv, self._last
        self._adv = dict(adv)  # AdvisoryState is immutable: a new dict keeps the old states
        try:
            return self.step(t, **inputs)
        finally:
            self._adv, self._last = adv, last

    def _map(self, t, *, rho, u, w, q, fx, fz, omega=None, theta0=None, B1=None):
        tp = map_sample(self.model, rho=rho, u=u, w=w, q=q, fx=fx, fz=fz, omega=omega, theta0=theta0, B1=B1,
                        previous=self._last)  # fmt: skip
        out = {"t": float(t), "mu": tp.mu, "alpha_tpp": tp.alpha_tpp, "ct": tp.ct, "theta0": tp.theta0,
               "B1": tp.B1, "a1": tp.a1, "outside_model": bool(tp.outside_model),
               "outside_reason": describe_reasons(int(tp.outside_reason)), "outside_envelope": False,
               "levels": {}, "geometry": {}, "events": []}  # fmt: skip
        return tp, out

    def state_only(self, t, *, rho, u, w, q, fx, fz, theta=None, omega=None, theta0=None, B1=None, **_geometry):
        """The Q-SAM state of a sample that gets no prediction (a stale one, for the record): :meth:`step`'s
        dict with empty levels; advisories and the solver's warm start are left as they are."""
        return self._map(t, rho=rho, u=u, w=w, q=q, fx=fx, fz=fz, omega=omega, theta0=theta0, B1=B1)[1]

    # ------------------------------------------------------------------ a burst of samples (live, behind)
    def step_many(self, samples) -> list[dict]:
        """:meth:`step` for several live samples in order, ``samples`` a sequence of ``(t, inputs)`` with the
        keyword arguments of :meth:`step`; returns one output dict per sample (the same keys and, to the
        rounding of the solvers, the same numbers; tests/test_pipeline_live.py).

        The daemon uses it when its input ring holds more than one sample: the rotor mapping, the geometry, the
        table read and the propagation are vectorised over the burst (as :meth:`run`), the advisories stepped
        sample by sample. It keeps the daemon's rate above its input's when the samples come faster than
        :meth:`step` alone can take them.
        """
        n = len(samples)
        if n == 0:
            return []
        if n == 1:
            return [self.step(samples[0][0], **samples[0][1])]
        t = np.array([float(x[0]) for x in samples])
        ins = [x[1] for x in samples]

        def col(key, default=np.nan):
            return np.array([float(default if d.get(key) is None else d[key]) for d in ins])

        controls = {}
        for key in ("theta0", "B1"):
            given = [d.get(key) is not None for d in ins]
            if all(given):
                controls[key] = col(key)
            elif any(given):  # some samples report the controls, some not: one at a time
                return [self.step(tt, **d) for tt, d in samples]
            else:
                controls[key] = None
        rho, u, w, q, fx, fz, theta = (col(k) for k in ("rho", "u", "w", "q", "fx", "fz", "theta"))
        omega = col("omega")
        heading, roll = col("heading", 0.0), col("roll", 0.0)
        track = np.where(np.isnan(tr := col("track")), heading, tr)  # as step(): the heading where not given
        guess = None
        if self._last is not None and math.isfinite(self._last.a1) and math.isfinite(self._last.lambda_tpp):
            guess = (self._last.a1, self._last.lambda_tpp)
        tp = map_states(self.model, rho=rho, u=u, w=w, q=q, fx=fx, fz=fz, omega=omega, theta0=controls["theta0"],
                        B1=controls["B1"], guess=guess, continuity=True)  # fmt: skip
        good = np.isfinite(tp.mu) & np.isfinite(tp.alpha_tpp) & np.isfinite(tp.ct) & (np.nan_to_num(tp.ct) > 0)
        valid = good & ~np.asarray(tp.outside_model, bool)
        has_pos = [d.get("position") is not None for d in ins]
        position = None
        if any(has_pos):
            position = np.array([np.asarray(d["position"], float).reshape(3) if h else np.full(3, np.nan)
                                 for d, h in zip(ins, has_pos, strict=True)])  # fmt: skip
        c = self.config.propagation.speed_of_sound
        geo = observer_geometry(self.observers, pitch=theta, tpp_tilt=np.nan_to_num(tp.tpp_tilt),
                                b1=np.nan_to_num(tp.b1), heading=heading, roll=roll, track=track, position=position,
                                default_distance=self.r_ref, ground_down=self.ground_down,
                                velocity=_live_air_velocity([d.get("air_velocity") for d in ins], u, w, theta, heading,
                                                            roll),
                                speed_of_sound=c)  # fmt: skip
        _, outside_env, met = self._series_levels(tp, geo, valid)
        mets = {m: np.asarray(getattr(met, m)) for m in LEVELS}
        outs = []
        last_good = None
        for i in range(n):
            out = {"t": float(t[i]), "mu": float(tp.mu[i]), "alpha_tpp": float(tp.alpha_tpp[i]), "ct": float(tp.ct[i]),
                   "theta0": float(tp.theta0[i]), "B1": float(tp.B1[i]), "a1": float(tp.a1[i]),
                   "outside_model": bool(tp.outside_model[i]),
                   "outside_reason": describe_reasons(int(tp.outside_reason[i])), "outside_envelope": False,
                   "levels": {}, "geometry": {}, "events": []}  # fmt: skip
            outs.append(out)
            if not good[i]:
                continue
            last_good = i
            if not valid[i]:
                continue
            out["outside_envelope"] = bool(outside_env[i])
            out["geometry"] = self._geometry_rows(t[i], geo, i)
            out["levels"] = {name: {m: float(mets[m][i, j]) for m in LEVELS} for j, name in enumerate(self.names)}
            if not outside_env[i]:
                out["events"] = self._advise(float(t[i]), float(tp.mu[i]), float(tp.alpha_tpp[i]), float(tp.ct[i]),
                                             geo, i, mets["bvispl_db"][i])  # fmt: skip
            out["advisory"] = " | ".join(self.active_advisories())
        if last_good is not None:  # the next sample's warm start, as step() leaves it
            self._last = TablePoint(**{f: getattr(tp, f)[last_good] for f in TablePoint.__dataclass_fields__})
        return outs


def _settings_dict(s: AdvisorySettings) -> dict:
    return {k: getattr(s, k) for k in ("on_db", "hysteresis_db", "hold_s", "alpha_step", "ct_step", "min_gain_db",
                                       "metric")}  # fmt: skip


def _opt(state, name, default=np.nan):
    f = state.fields.get(name)
    if f is None or f.source == "missing":
        return None if default is np.nan else np.full(len(state), default)
    return np.asarray(f.values, float)


def _track(state, heading):
    """Horizontal direction of the air-relative flight path from north [rad] (heading where unknown)."""
    if all(x in state.fields for x in ("vn", "ve")):
        vn = state.vn - np.nan_to_num(_opt(state, "wn", 0.0))
        ve = state.ve - np.nan_to_num(_opt(state, "we", 0.0))
        trk = np.arctan2(ve, vn)
        slow = ~np.isfinite(trk) | (np.hypot(vn, ve) < 1.0)
        return np.where(slow, heading, trk)
    return heading


def _body_to_ned(u, w, theta, psi, phi):
    """Air velocity (u, 0, w) in body axes as NED components (..., 3) [m/s] (Z-Y-X Euler angles, docs/frames.md).

    Python floats in (one live sample): a tuple of three floats out, computed with ``math`` (the same formula;
    numpy's per-call cost is most of the time at that size)."""
    if all(type(x) is float or type(x) is int for x in (u, w, theta, psi, phi)):
        ct, st, cp, sp = math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
        cf, sf = math.cos(phi), math.sin(phi)
        return (u * ct * cp + w * (cf * st * cp + sf * sp), u * ct * sp + w * (cf * st * sp - sf * cp),
                -u * st + w * cf * ct)
    u, w, th, ps, ph = (np.asarray(x, dtype=float) for x in (u, w, theta, psi, phi))
    ct, st, cp, sp, cf, sf = np.cos(th), np.sin(th), np.cos(ps), np.sin(ps), np.cos(ph), np.sin(ph)
    return np.stack(np.broadcast_arrays(u * ct * cp + w * (cf * st * cp + sf * sp),
                                        u * ct * sp + w * (cf * st * sp - sf * cp), -u * st + w * cf * ct), axis=-1)


def _live_air_velocity(given, u, w, theta, psi, phi):
    """The velocity through the air of live samples, NED [m/s]: ``given`` (one sample's (n, e, d), or a list of
    them or None per sample) where it is finite, else (u, 0, w) rotated to NED (:func:`_body_to_ned`) -- the
    rule of :func:`_air_velocity_ned` for the replay."""
    if given is None or isinstance(given, tuple):  # one sample
        if given is not None and all(math.isfinite(x) for x in given):
            return given
        return _body_to_ned(u, w, theta, psi, phi)
    body = _body_to_ned(u, w, theta, psi, phi)
    v = np.array([(math.nan,) * 3 if g is None else g for g in given], dtype=float).reshape(-1, 3)
    return np.where(np.all(np.isfinite(v), axis=1)[:, None], v, body)


def _air_velocity_ned(state):
    """The rotor's velocity relative to the air, NED (n, 3) [m/s]: ground velocity minus wind where known, else
    the body-axis air velocity rotated to NED."""
    if all(x in state.fields for x in ("vn", "ve", "vd")) and state.source("vn") != "missing":
        wind = [np.nan_to_num(_opt(state, k, 0.0)) for k in ("wn", "we", "wd")]
        return np.stack([state.vn - wind[0], state.ve - wind[1], state.vd - wind[2]], axis=1)
    return _body_to_ned(np.nan_to_num(state.u), np.nan_to_num(state.w),
                        *(np.nan_to_num(_opt(state, k, 0.0)) for k in ("theta", "psi", "phi")))  # fmt: skip
