"""Manoeuvre files: control time histories relative to trim (``configs/maneuvers/*.toml``).

Format::

    name = "longitudinal-cyclic-climb-4425"
    description = "..."       # optional
    source = "seed §5.3.2"    # optional
    duration_s = 5.0

    [initial]                 # trimmed starting condition
    airspeed_kt = 75.0
    flight_path_deg = 0.0     # optional (0); negative = descent
    altitude_m = 45.0         # optional (0)

    [aircraft]                # optional SI overrides of the aircraft file (e.g. the net pitching moment)
    pitching_moment = { value = 0.0, unit = "N m" }     # source optional (the manoeuvre file)

    [controls.long_cyclic]    # piecewise-linear, degrees relative to the trim value
    t_s = [0.0, 3.0, 5.0]
    delta_deg = [0.0, -6.0, -6.0]

Controls: ``collective`` (theta0), ``long_cyclic`` (B1; negative = aft stick, nose up), ``lat_cyclic`` (A1).
Outside the given times the first/last value is held.

Validation (:func:`load_maneuver`): every table and key is checked, at every level -- a key that is not
one of the above is refused with the known keys listed and the closest one suggested (a misspelled
``flight_path = -6.0`` is an error, never a silently different manoeuvre), a wrong type (a number where a
table or a string is expected, a table, list or bool where a number is expected), a missing required key
and an out-of-range value each raise :class:`~tablegen.errors.ConfigError`, one line naming the file, the
key path and the value. The aircraft overrides are checked like the aircraft file's parameters
(:func:`tablegen.aircraft._param`), and :meth:`Maneuver.apply` checks the overridden rotor's tip speed and
chord as :func:`tablegen.aircraft.aircraft_from_dict` does. The microphone files of
:mod:`tablegen.maneuver_noise` use the same helpers.
"""

from __future__ import annotations

import difflib
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tablegen import files
from tablegen.aircraft import _AIRFRAME_SPEC, _ROTOR_SPEC, TIP_SPEED_RANGE, Aircraft, _param
from tablegen.errors import ConfigError
from tablegen.units import KT

_CONTROLS = ("collective", "long_cyclic", "lat_cyclic")


@dataclass(frozen=True)
class ControlHistory:
    """Piecewise-linear control offset: times [s] and offsets [rad]."""

    t: tuple
    delta: tuple

    def __call__(self, t):
        return np.interp(t, self.t, self.delta)


@dataclass(frozen=True)
class Maneuver:
    """A parsed manoeuvre (SI units)."""

    name: str
    description: str
    duration: float
    airspeed: float
    flight_path: float
    altitude: float
    controls: dict = field(default_factory=dict)
    aircraft_changes: dict = field(default_factory=dict)
    path: str = ""

    def apply(self, aircraft: Aircraft) -> Aircraft:
        """The aircraft with the manoeuvre's [aircraft] overrides; the overridden rotor must still pass the
        aircraft file's checks of its tip speed and chord (a ConfigError naming the manoeuvre file)."""
        if not self.aircraft_changes:
            return aircraft
        out = aircraft.with_changes(**self.aircraft_changes)
        r, where = out.rotor, f"{Path(self.path).name or self.name}: aircraft"
        tip = r.omega * r.radius
        if not TIP_SPEED_RANGE[0] <= tip <= TIP_SPEED_RANGE[1]:
            raise ConfigError(f"{where}: rotor_speed {r.omega:g} rad/s and radius {r.radius:g} m give a tip speed "
                              f"Omega R of {tip:.4g} m/s; expected {TIP_SPEED_RANGE[0]:g} to "
                              f"{TIP_SPEED_RANGE[1]:g} m/s")
        if r.chord >= 0.5 * r.radius:
            raise ConfigError(f"{where}: chord {r.chord:g} m is not below half the radius ({r.radius:g} m)")
        return out

    def offset(self, control: str):
        return self.controls.get(control, ControlHistory((0.0,), (0.0,)))


def _show(value) -> str:
    """A value as a message shows it: its repr, shortened to one readable piece."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _check_keys(where: str, table: dict, known, required=()) -> None:
    """Refuse a key of ``table`` that is not in ``known`` (naming the known ones and the closest one) and a
    ``required`` key that is missing. ``where`` is the file and key path of the table (``"f.toml: initial"``;
    ``"f.toml:"`` for the top level)."""
    known = list(known)
    prefix = f"{where}." if not where.endswith(":") else f"{where} "
    for key in table:
        if key not in known:
            close = difflib.get_close_matches(str(key), known, n=1, cutoff=0.6)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ConfigError(f"{prefix}{key}: unknown key (= {_show(table[key])}); expected only "
                              f"{', '.join(known)}{hint}")
    for key in required:
        if key not in table:
            raise ConfigError(f"{prefix}{key}: missing; expected {required[key]}")


def _table(where: str, value, what: str) -> dict:
    """``value`` as a TOML table, or a ConfigError naming ``where``, the value and ``what`` was expected."""
    if not isinstance(value, dict):
        raise ConfigError(f"{where}: {_show(value)} is not a table; expected {what}")
    return value


def _string(where: str, value, what: str, empty: bool = True) -> str:
    if not isinstance(value, str) or (not empty and not value.strip()):
        raise ConfigError(f"{where}: {_show(value)} is not a{'' if empty else ' non-empty'} string; expected {what}")
    return value


def _num(where, value, lo, hi, unit):
    if value is None:
        raise ConfigError(f"{where}: missing; expected a number in {lo:g}..{hi:g} {unit}")
    if not _is_number(value) or not math.isfinite(value):
        raise ConfigError(f"{where}: {_show(value)} is not a finite number; expected a number in {lo:g}..{hi:g} "
                          f"{unit}")
    if not lo <= value <= hi:
        raise ConfigError(f"{where}: {value:g} {unit} is outside {lo:g}..{hi:g} {unit}")
    return float(value)


def _numbers(where, value, lo, hi, unit) -> list[float]:
    """A non-empty TOML list of finite numbers within lo..hi."""
    if not isinstance(value, list) or not value:
        raise ConfigError(f"{where}: {_show(value)} is not a non-empty list; expected a list of numbers in "
                          f"{lo:g}..{hi:g} {unit}")
    return [_num(f"{where}[{i}]", v, lo, hi, unit) for i, v in enumerate(value)]


def read_toml(path: str | Path, option: str, example: str) -> tuple[Path, dict]:
    """Read a UTF-8 TOML file given by the command-line ``option`` (:func:`tablegen.files.read_toml`): a missing
    file, one that is not a regular file (a FIFO, a directory, a device), too large, unreadable, not UTF-8, not
    TOML or nested too deeply is a ConfigError naming the option and the file."""
    data, _ = files.read_toml(option, path, expected=f"a TOML file such as {example}")
    return Path(path), data


#: Keys of a manoeuvre file: top level, [initial], [controls.<name>] and an [aircraft] parameter.
_TOP_KEYS = ("name", "description", "source", "duration_s", "initial", "aircraft", "controls")
_INITIAL_KEYS = ("airspeed_kt", "flight_path_deg", "altitude_m")
_CONTROL_KEYS = ("t_s", "delta_deg")
_PARAM_KEYS = ("value", "unit", "source")
_PARAM_FORM = '{ value = <number>, unit = "<unit>", source = "..." }'


def load_maneuver(path: str | Path) -> Maneuver:
    """Read and validate a manoeuvre file (errors name the file, the key path, the value and the expectation)."""
    p, d = read_toml(path, "--maneuver", "configs/maneuvers/<name>.toml")
    f = f"{p.name}:"
    _check_keys(f, d, _TOP_KEYS, {"name": "a non-empty string naming the manoeuvre",
                                  "duration_s": "the manoeuvre's length, a number in 0.01..600 s",
                                  "initial": "a table [initial] with airspeed_kt (and flight_path_deg, altitude_m)"})
    name = _string(f"{f} name", d["name"], "a non-empty string naming the manoeuvre", empty=False)
    description = _string(f"{f} description", d.get("description", ""), "a string describing the manoeuvre")
    _string(f"{f} source", d.get("source", ""), "a string naming where the manoeuvre comes from")
    duration = _num(f"{f} duration_s", d["duration_s"], 0.01, 600.0, "s")

    ini = _table(f"{f} initial", d["initial"], "a table [initial] with airspeed_kt, flight_path_deg, altitude_m")
    _check_keys(f"{f} initial", ini, _INITIAL_KEYS, {"airspeed_kt": "the trimmed starting airspeed, a number in "
                                                                   "2..200 kt"})
    airspeed = _num(f"{f} initial.airspeed_kt", ini["airspeed_kt"], 2.0, 200.0, "kt") * KT
    gamma = math.radians(_num(f"{f} initial.flight_path_deg", ini.get("flight_path_deg", 0.0), -30, 30, "deg"))
    alt = _num(f"{f} initial.altitude_m", ini.get("altitude_m", 0.0), -500.0, 6000.0, "m")

    controls = {}
    ctab = _table(f"{f} controls", d.get("controls", {}),
                  f"[controls.<name>] tables with t_s and delta_deg, <name> one of {', '.join(_CONTROLS)}")
    _check_keys(f"{f} controls", ctab, _CONTROLS)
    for cname, spec in ctab.items():
        where = f"{f} controls.{cname}"
        _table(where, spec, "a table with t_s and delta_deg, two lists of the same length")
        need = {"t_s": "a list of times in 0..600 s, strictly increasing",
                "delta_deg": "a list of offsets from trim in -20..20 deg, one per time"}
        _check_keys(where, spec, _CONTROL_KEYS, need)
        tt = _numbers(f"{where}.t_s", spec["t_s"], 0.0, 600.0, "s")
        if any(b <= a for a, b in itertools.pairwise(tt)):
            raise ConfigError(f"{where}.t_s: {tt} must be strictly increasing")
        de = [math.radians(v) for v in _numbers(f"{where}.delta_deg", spec["delta_deg"], -20.0, 20.0, "deg")]
        if len(de) != len(tt):
            raise ConfigError(f"{where}: t_s has {len(tt)} times and delta_deg {len(de)} offsets; expected two "
                              "lists of the same length")
        controls[cname] = ControlHistory(tuple(tt), tuple(de))

    changes = {}
    specs = {**_ROTOR_SPEC, **_AIRFRAME_SPEC}
    atab = _table(f"{f} aircraft", d.get("aircraft", {}), f"a table [aircraft] of parameters {_PARAM_FORM}")
    _check_keys(f"{f} aircraft", atab, specs)
    for key, raw in atab.items():
        where = f"{f} aircraft.{key}"
        _table(where, raw, f"{specs[key][3]} as {_PARAM_FORM}")
        _check_keys(where, raw, _PARAM_KEYS, {"value": f"a number ({specs[key][3]})",
                                             "unit": f"the unit of {specs[key][3]}"})
        raw = dict(raw) | {"source": raw.get("source", f"manoeuvre file {p.name}")}
        try:
            changes[key] = _param("aircraft", key, raw, specs[key]).si
        except ConfigError as exc:
            raise ConfigError(f"{f} {exc}") from None
    if "n_blades" in changes:
        changes["n_blades"] = int(changes["n_blades"])
    if "rotor_speed" in changes:
        changes["omega"] = changes.pop("rotor_speed")
    return Maneuver(name, description, duration, airspeed, gamma, alt, controls, changes, str(p))
