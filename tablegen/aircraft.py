"""Aircraft description: load, convert to SI once, validate, freeze.

An aircraft file (TOML, see ``configs/bell206b3.toml``) gives every parameter as
``{ value, unit, source }``. :func:`load_aircraft` converts each value to SI with an explicit unit table,
checks it against a physical range, and returns an immutable :class:`Aircraft`. Wrong units, missing or
unknown keys, negative masses and similar errors raise :class:`~tablegen.errors.ConfigError` naming the
key, the value and what was expected.

The model is a two-bladed teetering rotor (seed §3.2.1); other hub types are refused.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from tablegen.errors import ConfigError
from tablegen.files import parse_toml, read_toml


def _config_dir() -> Path:
    """The shipped configuration folder: the repository's ``configs/``, installed as ``tablegen.data``.

    An editable install maps ``tablegen.data`` to ``configs/`` and a wheel carries it inside the package
    (pyproject.toml ``package-dir``); both are read through :mod:`importlib.resources`. A source tree that is
    not installed at all (``PYTHONPATH=.``) falls back to ``configs/`` next to the package.
    """
    try:
        return Path(str(resources.files("tablegen.data")))
    except ModuleNotFoundError:
        return Path(__file__).resolve().parents[1] / "configs"


#: The shipped configuration files (aircraft, ``maneuvers/``; later ``grids/``, ``microphones/``).
CONFIG_DIR = _config_dir()
#: The aircraft the project ships: ``configs/bell206b3.toml``.
DEFAULT_AIRCRAFT = CONFIG_DIR / "bell206b3.toml"

# unit string -> (SI unit family, factor to SI)
_UNITS: dict[str, tuple[str, float]] = {
    "-": ("1", 1.0),
    "m": ("m", 1.0),
    "ft": ("m", 0.3048),
    "in": ("m", 0.0254),
    "kg": ("kg", 1.0),
    "lb": ("kg", 0.45359237),
    "deg": ("rad", math.pi / 180.0),
    "rad": ("rad", 1.0),
    "Hz": ("rad/s", 2.0 * math.pi),
    "rpm": ("rad/s", 2.0 * math.pi / 60.0),
    "rad/s": ("rad/s", 1.0),
    "1/rad": ("1/rad", 1.0),
    "1/deg": ("1/rad", 180.0 / math.pi),
    "kg m^2": ("kg m^2", 1.0),
    "slug ft^2": ("kg m^2", 14.5939029 * 0.3048**2),
    "N m": ("N m", 1.0),
    "ft lbf": ("N m", 1.35581795),
    "m^2": ("m^2", 1.0),
    "ft^2": ("m^2", 0.3048**2),
}


@dataclass(frozen=True)
class Param:
    """One parameter as read: SI value, the unit it was given in, and its source."""

    si: float
    unit: str
    source: str


#: Plausible tip speeds Omega R [m/s]. Full-scale helicopters run about 190-230 m/s (the shipped Bell 206B-3:
#: 6.51 Hz x 2 pi x 5.08 m = 208 m/s), small rotors and drones about 50-150 m/s. Below 30 m/s a
#: rotor of this size lifts almost nothing; above 300 m/s (hover tip Mach 0.88) the advancing tip is
#: supersonic at the model's advance ratios. A rotor_speed in the wrong unit (rad/s given as rpm: a factor
#: 9.5; Hz as rpm: 60) falls outside, where the per-key range of rotor_speed alone cannot tell.
TIP_SPEED_RANGE = (30.0, 300.0)

# key -> (SI family, low, high, description) ; bounds are in SI
_ROTOR_SPEC: dict[str, tuple[str, float, float, str]] = {
    "n_blades": ("1", 2, 2, "the number of blades (this model is a two-bladed teetering rotor)"),
    "radius": ("m", 0.1, 30.0, "the rotor radius"),
    "chord": ("m", 0.005, 2.0, "the blade chord"),
    "twist": ("rad", math.radians(-30.0), math.radians(10.0), "the linear twist, tip minus root"),
    "precone": ("rad", math.radians(-5.0), math.radians(10.0), "the precone angle"),
    "rotor_speed": ("rad/s", 1.0, 1500.0, "the rotor speed"),
    "thickness_ratio": ("1", 0.02, 0.30, "the blade section thickness ratio t/c"),
    "lift_slope": ("1/rad", 2.0, 7.5, "the section lift-curve slope"),
    "drag_coefficient": ("1", 0.003, 0.05, "the mean profile drag coefficient"),
    "root_cutout": ("1", 0.0, 0.5, "the root cut-out as a fraction of R"),
    "flap_inertia": ("kg m^2", 1e-6, 1e5, "the blade flapping moment of inertia"),
}
_AIRFRAME_SPEC: dict[str, tuple[str, float, float, str]] = {
    "mass": ("kg", 0.5, 50000.0, "the gross mass"),
    "pitch_inertia": ("kg m^2", 1e-4, 1e6, "the pitching moment of inertia"),
    "hub_x": ("m", -5.0, 5.0, "the hub position ahead of the CG"),
    "hub_z": ("m", -5.0, 5.0, "the hub position below the CG (negative = above)"),
    "shaft_tilt": ("rad", math.radians(-15.0), math.radians(15.0), "the shaft tilt (positive back)"),
    "flat_plate_area": ("m^2", 0.0, 20.0, "the equivalent flat-plate drag area"),
    "pitching_moment": ("N m", -1e6, 1e6, "the net fuselage pitching moment (positive nose up)"),
}


@dataclass(frozen=True)
class RotorSpec:
    """Main rotor of a two-bladed teetering rotor, SI units (seed §2.2.2, §3.2).

    Attributes
    ----------
    radius [m], n_blades [-], chord [m], twist [rad, tip minus root], precone [rad],
    omega [rad/s], lift_slope [1/rad], drag_coefficient [-], thickness_ratio [-],
    root_cutout [-, fraction of R], flap_inertia [kg m^2].
    """

    radius: float
    n_blades: int
    chord: float
    twist: float
    precone: float
    omega: float
    lift_slope: float
    drag_coefficient: float
    thickness_ratio: float
    root_cutout: float
    flap_inertia: float
    hub_type: str = "teetering"

    @property
    def tip_speed(self) -> float:
        """Omega R [m/s]."""
        return self.omega * self.radius

    @property
    def disc_area(self) -> float:
        """pi R^2 [m^2]."""
        return math.pi * self.radius**2

    @property
    def solidity(self) -> float:
        """N_b c / (pi R) [-]."""
        return self.n_blades * self.chord / (math.pi * self.radius)

    @property
    def blade_passing_frequency(self) -> float:
        """N_b Omega / (2 pi) [Hz]."""
        return self.n_blades * self.omega / (2.0 * math.pi)

    def lock_number(self, rho):
        """Lock number gamma = rho a c R^4 / I_beta [-] (seed nomenclature, eq. F.8) for density rho [kg/m^3]."""
        return rho * self.lift_slope * self.chord * self.radius**4 / self.flap_inertia


@dataclass(frozen=True)
class AirframeSpec:
    """Rigid fuselage for longitudinal flight, SI units (seed §3.2.2.1).

    Attributes
    ----------
    mass [kg], pitch_inertia [kg m^2], hub_x [m, hub ahead of CG], hub_z [m, hub below CG],
    shaft_tilt [rad, positive back], flat_plate_area [m^2], pitching_moment [N m, positive nose up].
    """

    mass: float
    pitch_inertia: float
    hub_x: float
    hub_z: float
    shaft_tilt: float
    flat_plate_area: float
    pitching_moment: float


@dataclass(frozen=True)
class Aircraft:
    """A validated, immutable aircraft description."""

    name: str
    rotor: RotorSpec
    airframe: AirframeSpec
    sources: dict[str, Param] = field(default_factory=dict, compare=False, repr=False)
    path: str = field(default="", compare=False)

    def with_changes(self, **changes: float) -> Aircraft:
        """A copy with some SI values replaced, e.g. ``with_changes(pitching_moment=0.0)``."""
        rotor = {k: v for k, v in changes.items() if k in RotorSpec.__dataclass_fields__}
        frame = {k: v for k, v in changes.items() if k in AirframeSpec.__dataclass_fields__}
        unknown = set(changes) - set(rotor) - set(frame)
        if unknown:
            raise ConfigError(f"with_changes: unknown parameter(s) {sorted(unknown)}")
        r = asdict(self.rotor) | rotor
        f = asdict(self.airframe) | frame
        return Aircraft(self.name, RotorSpec(**r), AirframeSpec(**f), self.sources, self.path)

    def to_dict(self) -> dict[str, Any]:
        """Plain dictionary of the SI values (for JSON and HDF5 attributes)."""
        return {"name": self.name, "rotor": asdict(self.rotor), "airframe": asdict(self.airframe)}


def _short(value) -> str:
    """A value as a message shows it: its repr, at most 60 characters."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _param(section: str, key: str, raw: Any, spec: tuple[str, float, float, str]) -> Param:
    family, lo, hi, what = spec
    where = f"{section}.{key}"
    if not isinstance(raw, dict) or "value" not in raw or "unit" not in raw:
        raise ConfigError(
            f"{where}: {_short(raw)} is not of the form {{ value = <number>, unit = \"<unit>\", source = \"...\" }}"
        )
    extra = sorted(set(raw) - {"value", "unit", "source"})
    if extra:
        raise ConfigError(f"{where}: unknown key(s) {extra} (= {_short(raw)}); a parameter has only value, unit and "
                          "source")
    value, unit = raw["value"], raw["unit"]
    source = raw.get("source", "")
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"{where}.value: {_short(value)} is not a finite number; expected {what} as a number")
    if not isinstance(unit, str):  # checked before it is looked up: a list or a table is not hashable
        allowed = sorted(u for u, (fam, _) in _UNITS.items() if fam == family)
        raise ConfigError(f"{where}.unit: {_short(unit)} is not a string; expected the name of a unit of {what}, "
                          f"one of {allowed}")
    if not isinstance(source, str):
        raise ConfigError(f"{where}.source: {_short(source)} is not a string; expected where the value comes from "
                          "(the seed, a report, or 'estimate: ...')")
    if unit not in _UNITS:
        raise ConfigError(f"{where}.unit: {unit!r} is not a known unit; expected one of {sorted(_UNITS)}")
    got_family, factor = _UNITS[unit]
    if got_family != family:
        allowed = sorted(u for u, (fam, _) in _UNITS.items() if fam == family)
        raise ConfigError(f"{where}.unit: {unit!r} is not a unit of {what}; expected one of {allowed}")
    if not isinstance(source, str) or not source.strip():
        raise ConfigError(f"{where}.source: every parameter needs its source (the seed, a report, or 'estimate: ...')")
    si = float(value) * factor
    if not lo <= si <= hi:
        lo_u, hi_u = lo / factor, hi / factor
        raise ConfigError(
            f"{where}: {value:g} {unit} is outside {lo_u:g} to {hi_u:g} {unit}, the valid range of {what}"
        )
    return Param(si, unit, source)


def aircraft_from_dict(data: dict[str, Any], path: str = "") -> Aircraft:
    """Validate a parsed aircraft file (see :func:`load_aircraft`)."""
    if not isinstance(data, dict):
        raise ConfigError(f"aircraft: {_short(data)} is not a table; expected name, [rotor] and [airframe]")
    if not isinstance(data.get("name"), str) or not data["name"].strip():
        raise ConfigError("name: missing; expected a string naming the aircraft")
    sources: dict[str, Param] = {}
    sections = {}
    for section, spec in (("rotor", _ROTOR_SPEC), ("airframe", _AIRFRAME_SPEC)):
        table = data.get(section)
        if not isinstance(table, dict):
            raise ConfigError(f"{section}: missing table [{section}]")
        extra = set(table) - set(spec) - ({"hub_type"} if section == "rotor" else set())
        if extra:
            raise ConfigError(f"{section}: unknown key(s) {sorted(extra)}; expected only {sorted(spec)}")
        values = {}
        for key, kspec in spec.items():
            if key not in table:
                raise ConfigError(f"{section}.{key}: missing; expected {kspec[3]} as {{ value, unit, source }}")
            p = _param(section, key, table[key], kspec)
            sources[f"{section}.{key}"] = p
            values[key] = p.si
        sections[section] = (table, values)
    unknown_top = set(data) - {"name", "rotor", "airframe"}
    if unknown_top:
        raise ConfigError(f"unknown top-level key(s) {sorted(unknown_top)}; expected name, [rotor], [airframe]")
    rtable, rv = sections["rotor"]
    hub_type = rtable.get("hub_type", "")
    if hub_type != "teetering":
        raise ConfigError(f"rotor.hub_type: {_short(hub_type)}; this model supports only \"teetering\" (seed §3.2.1)")
    rotor = RotorSpec(
        radius=rv["radius"],
        n_blades=int(rv["n_blades"]),
        chord=rv["chord"],
        twist=rv["twist"],
        precone=rv["precone"],
        omega=rv["rotor_speed"],
        lift_slope=rv["lift_slope"],
        drag_coefficient=rv["drag_coefficient"],
        thickness_ratio=rv["thickness_ratio"],
        root_cutout=rv["root_cutout"],
        flap_inertia=rv["flap_inertia"],
        hub_type=hub_type,
    )
    tip_speed = rotor.omega * rotor.radius
    if not TIP_SPEED_RANGE[0] <= tip_speed <= TIP_SPEED_RANGE[1]:
        p = sources["rotor.rotor_speed"]
        given = p.si / _UNITS[p.unit][1]
        raise ConfigError(
            f"rotor.rotor_speed: {given:g} {p.unit} gives a tip speed Omega R of {tip_speed:.4g} m/s with the "
            f"radius of {rotor.radius:g} m; expected {TIP_SPEED_RANGE[0]:g} to {TIP_SPEED_RANGE[1]:g} m/s "
            f"(hover tip Mach {TIP_SPEED_RANGE[0] / 340.3:.2f} to {TIP_SPEED_RANGE[1] / 340.3:.2f} at sea level); "
            f"is the value in another unit (rpm, rad/s, Hz)?")
    if rotor.chord >= 0.5 * rotor.radius:
        raise ConfigError(f"rotor.chord: {rotor.chord:g} m is not below half the radius ({rotor.radius:g} m)")
    airframe = AirframeSpec(**sections["airframe"][1])
    return Aircraft(str(data["name"]), rotor, airframe, sources, path)


def load_aircraft(path: str | Path = DEFAULT_AIRCRAFT) -> Aircraft:
    """Read, convert and validate an aircraft file.

    Parameters
    ----------
    path : str or Path
        TOML file with ``name``, ``[rotor]`` and ``[airframe]`` tables of ``{ value, unit, source }``.

    Returns
    -------
    Aircraft
        Immutable, SI-unit description.
    """
    return read_aircraft(path)[0]


def read_aircraft(path: str | Path = DEFAULT_AIRCRAFT) -> tuple[Aircraft, str]:
    """:func:`load_aircraft` and the file's text as read (one read: what a table build stores and hashes).

    The file is read by :func:`tablegen.files.read_toml`: a regular file (a FIFO, a directory or a device is
    refused without being opened for a blocking read), at most :data:`tablegen.files.MAX_CONFIG_BYTES`, UTF-8,
    valid TOML; otherwise one ConfigError line naming ``--aircraft`` and the file.
    """
    data, text = read_toml("--aircraft", path, expected="a TOML aircraft file such as configs/bell206b3.toml")
    return aircraft_from_dict(data, str(Path(path))), text


def load_aircraft_text(text: str, name: str = "aircraft text") -> Aircraft:
    """Validate an aircraft description given as TOML text (e.g. the ``aircraft_toml`` stored in a table).

    ``name`` is where the text comes from, used in error messages and as :attr:`Aircraft.path`.
    """
    if not isinstance(text, str):
        raise ConfigError(f"{name}: {type(text).__name__}; expected the TOML text of an aircraft file")
    return aircraft_from_dict(parse_toml(name, text), name)
