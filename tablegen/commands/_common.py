"""Argument helpers shared by the sub-commands (units converted here, once, at the edge)."""

from __future__ import annotations

import argparse
import math

import numpy as np

from tablegen.aircraft import DEFAULT_AIRCRAFT, load_aircraft
from tablegen.atmosphere import isa
from tablegen.errors import InputRangeError
from tablegen.units import KT


def add_aircraft_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--aircraft", default=str(DEFAULT_AIRCRAFT), metavar="FILE.toml",
                   help="aircraft description (default: the shipped Bell 206B-3, configs/bell206b3.toml)")
    p.add_argument("--altitude-m", type=float, default=0.0, metavar="H",
                   help="pressure altitude for the ISA density [m] (default 0)")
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


def check_output_dir(name: str, path) -> None:
    """Refuse an output file (``--plot``, ``--out``) whose directory does not exist, before any work is done."""
    from pathlib import Path

    if path is not None and not Path(path).parent.exists():
        raise InputRangeError(f"{name}: directory {str(Path(path).parent)!r} does not exist")


def check_plot_target(path) -> None:
    """Refuse ``--plot FILE.png`` before any work: its directory must exist and matplotlib be installed."""
    if path is not None:
        from tablegen.plotting import pyplot

        check_output_dir("--plot", path)
        pyplot()


def parse_values(text: str, name: str) -> np.ndarray:
    """``"75"``, ``"40,60,80"`` or a range ``"40:110:10"`` (start:stop:step, stop included)."""
    try:
        if ":" in text:
            parts = [float(v) for v in text.split(":")]
            if len(parts) != 3 or parts[2] <= 0 or parts[1] < parts[0]:
                raise ValueError
            n = math.floor((parts[1] - parts[0]) / parts[2] + 1e-9) + 1
            return parts[0] + parts[2] * np.arange(n)
        values = np.array([float(v) for v in text.split(",") if v.strip()])
        if values.size == 0:
            raise ValueError
        return values
    except ValueError:
        raise InputRangeError(f"{name}: {text!r} is not a number, a list 'a,b,c' or a range 'start:stop:step' "
                              "with step > 0") from None
