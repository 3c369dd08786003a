"""Argument helpers shared by the sub-commands (units converted here, once, at the edge)."""

from __future__ import annotations

import argparse
import math

import numpy as np

from tablegen.aircraft import DEFAULT_AIRCRAFT, load_aircraft
from tablegen.atmosphere import isa
from tablegen.errors import InputRangeError
from tablegen.units import KT


def add_aircraft_args(p: argparse.ArgumentParser, altitude_help: str | None = None) -> None:
    """``--aircraft``, ``--altitude-m`` (``altitude_help``: its help where the command reads it otherwise) and
    ``--isa-dt``."""
    p.add_argument("--aircraft", default=str(DEFAULT_AIRCRAFT), metavar="FILE.toml",
                   help="aircraft description (default: the shipped Bell 206B-3, configs/bell206b3.toml)")
    p.add_argument("--altitude-m", type=float, default=0.0, metavar="H",
                   help=altitude_help or "pressure altitude for the ISA density [m] (default 0)")
    p.add_argument("--isa-dt", type=float, default=0.0, metavar="DT",
                   help="temperature offset from ISA [K] (default 0)")


def add_condition_args(p: argparse.ArgumentParser) -> None:
    """Flight condition: ``--airspeed-kt V --flight-path-deg G`` (trimmed) or ``--mu M --alpha-tpp-deg A --ct C``."""
    g = p.add_argument_group("flight condition (either a trimmed flight or a table point)")
    g.add_argument("--airspeed-kt", type=float, metavar="V", help="true airspeed [kt] (trimmed flight)")
    g.add_argument("--flight-path-deg", type=float, default=0.0, metavar="G",
                   help="flight-path angle [deg], negative = descent (default 0)")
    g.add_argument("--mu", type=float, metavar="M", help="advance ratio relative to the TPP (table point)")
    g.add_argument("--alpha-tpp-deg", type=float, metavar="A", help="TPP angle of attack [deg], positive tilted back")
    g.add_argument("--ct", type=float, metavar="C", help="thrust coefficient T / (rho A (Omega R)^2)")


def aircraft_and_density(args):
    aircraft = load_aircraft(args.aircraft)
    atm = isa(args.altitude_m, args.isa_dt)
    return aircraft, float(atm.density), atm


def condition_from_args(args):
    """Return ``(aircraft, tpp_condition, trim_result_or_None, atmosphere)`` from the parsed options."""
    from tablegen.rotor.tpp import tpp_condition
    from tablegen.trim import trim

    aircraft, rho, atm = aircraft_and_density(args)
    table = [args.mu, args.alpha_tpp_deg, args.ct]
    if args.airspeed_kt is not None:
        if any(v is not None for v in table):
            raise InputRangeError("give either --airspeed-kt/--flight-path-deg or --mu/--alpha-tpp-deg/--ct, not both")
        tr = trim(aircraft, args.airspeed_kt * KT, math.radians(args.flight_path_deg), rho)
        return aircraft, tr.tpp_condition(), tr, atm
    if any(v is None for v in table):
        raise InputRangeError("flight condition: give --airspeed-kt V [--flight-path-deg G], "
                              "or all three of --mu M --alpha-tpp-deg A --ct C")
    cond = tpp_condition(aircraft, args.mu, math.radians(args.alpha_tpp_deg), args.ct, rho)
    return aircraft, cond, None, atm


def check_output_dir(name: str, path, suffix: str = ".csv", inputs=()):
    """Refuse an output file (``--out``, ``--csv``, ``--plot``) before any work is done and return it as a
    :class:`tablegen.files.Output` (None for no path): not a directory, in an existing directory that takes a
    new file, and none of the command's ``inputs`` ((option, path) pairs); see :mod:`tablegen.files`."""
    from tablegen.files import output

    return output(name, path, inputs=inputs, example="out" + suffix)


def check_plot_target(path, name: str = "--plot", inputs=()):
    """Refuse ``--plot FILE.png`` before any work: a file name ending in ``.png`` (matplotlib would
    otherwise add ``.png`` to a bare name and the command report a file that does not exist), a writable
    output (:func:`check_output_dir`), and matplotlib installed. Returns the :class:`tablegen.files.Output`."""
    from pathlib import Path

    if path is None:
        return None
    if Path(path).is_dir():
        return check_output_dir(name, path, ".png", inputs)
    if Path(path).suffix.lower() != ".png":
        raise InputRangeError(f"{name}: {str(path)!r} does not end in .png; expected a PNG file name such as "
                              f"{str(Path(path).with_suffix('.png'))!r}")
    out = check_output_dir(name, path, ".png", inputs)
    from tablegen.plotting import pyplot

    pyplot()
    return out


def inputs_of(args, *options: str) -> list:
    """``(option, path)`` of the files a command reads, from its parsed ``args`` (``--aircraft`` ->
    ``args.aircraft``); the outputs are checked against them."""
    pairs = []
    for opt in options:
        value = getattr(args, opt.lstrip("-").replace("-", "_"), None)
        if value is not None:
            pairs.append((opt, value))
    return pairs


def check_size(name: str, value, count: float, limit: int, what: str) -> None:
    """Refuse an option whose work or memory grows beyond a documented ``limit`` before anything is allocated.

    ``count`` is what ``value`` (the option as the user gave it) asks for, in units of ``what``; e.g.
    ``check_size("--dpsi-deg", 1e-6, 3.6e8, MAX_STEPS_PER_REV, "azimuth steps per revolution")`` raises
    ``--dpsi-deg: 1e-06 gives 360000000 azimuth steps per revolution; expected at most 3600``.
    """
    if not (math.isfinite(count) and count <= limit):
        raise InputRangeError(f"{name}: {value:g} gives {count:.6g} {what}; expected at most {limit}")


#: The most values one list or range option gives (``parse_values``), checked before an array is made.
MAX_VALUES = 10_000


def parse_values(text: str, name: str, max_count: int = MAX_VALUES) -> np.ndarray:
    """``"75"``, ``"40,60,80"`` or a range ``"40:110:10"`` (start:stop:step, stop included); at most
    ``max_count`` values, refused before any array is made (``0:1e12:1e-9`` would ask for terabytes)."""
    bad = InputRangeError(f"{name}: {text!r} is not a number, a list 'a,b,c' or a range 'start:stop:step' with "
                          "step > 0")
    try:
        if ":" in text:
            parts = [float(v) for v in text.split(":")]
        else:
            values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise bad from None
    if ":" in text:
        if len(parts) != 3 or not all(math.isfinite(v) for v in parts) or parts[2] <= 0 or parts[1] < parts[0]:
            raise bad
        count = (parts[1] - parts[0]) / parts[2] + 1.0
    else:
        if not values or not all(math.isfinite(v) for v in values):
            raise bad
        count = len(values)
    if not (math.isfinite(count) and count <= max_count):
        raise InputRangeError(f"{name}: {text!r} gives {count:.6g} values; expected at most {max_count} (a coarser "
                              "step or a shorter range)")
    if ":" in text:
        return parts[0] + parts[2] * np.arange(math.floor(count - 1.0 + 1e-9) + 1)
    return np.array(values)
