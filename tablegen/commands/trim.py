"""``tablegen trim``: trimmed flight conditions (seed §3.5) as JSON or a readable table."""

from __future__ import annotations

import json
import math

from tablegen.commands._common import KT, add_aircraft_args, aircraft_and_density, parse_values

COLUMNS = [
    ("airspeed_kt", "V [kt]", "{:7.1f}"),
    ("flight_path_deg", "gamma [deg]", "{:11.1f}"),
    ("mu", "mu", "{:6.3f}"),
    ("ct", "C_T", "{:8.5f}"),
    ("alpha_tpp_deg", "a_TPP [deg]", "{:11.2f}"),
    ("collective_deg", "th0 [deg]", "{:9.2f}"),
    ("long_cyclic_deg", "B1 [deg]", "{:8.2f}"),
    ("a1_deg", "a1 [deg]", "{:8.2f}"),
    ("b1_deg", "b1 [deg]", "{:8.2f}"),
    ("pitch_deg", "theta [deg]", "{:11.2f}"),
    ("inflow_tpp", "lam_TPP", "{:8.4f}"),
    ("power_kw", "P [kW]", "{:7.1f}"),
]


def register(sub) -> None:
    p = sub.add_parser("trim", help="trim the aircraft for an airspeed and flight-path angle (or a sweep)",
                       description="Trim of the longitudinal model (seed §3.5): pitch attitude, collective, "
                       "longitudinal cyclic, flapping, TPP angle of attack, C_T and inflow. "
                       "Lists ('40,60,80') and ranges ('40:110:10') give a sweep.")
    add_aircraft_args(p)
    p.add_argument("--airspeed-kt", required=True, metavar="V", help="airspeed [kt]: a value, list or range")
    p.add_argument("--flight-path-deg", default="0", metavar="G",
                   help="flight-path angle [deg], negative = descent: a value, list or range (default 0)")
    p.add_argument("--json", action="store_true", help="print JSON (one object, or an array for a sweep)")
    p.set_defaults(func=run)


def run(args) -> int:
    from tablegen.trim import trim

    aircraft, rho, _ = aircraft_and_density(args)
    speeds = parse_values(args.airspeed_kt, "--airspeed-kt")
    paths = parse_values(args.flight_path_deg, "--flight-path-deg")
    records = []
    for g in paths:
        prev = None
        for v in speeds:
            prev = trim(aircraft, float(v) * KT, math.radians(float(g)), rho, guess=prev)
            records.append(prev.to_json())
    if args.json:
        print(json.dumps(records[0] if len(records) == 1 else records, indent=2))
        return 0
    print(f"{aircraft.name}: trimmed flight, rho = {rho:.4f} kg/m^3")
    rows = [[fmt.format(r[k]).strip() for k, _, fmt in COLUMNS] for r in records]
    widths = [max(len(h), *(len(row[i]) for row in rows)) for i, (_, h, _) in enumerate(COLUMNS)]
    print("  ".join(h.rjust(w) for (_, h, _), w in zip(COLUMNS, widths, strict=True)))
    for row in rows:
        print("  ".join(v.rjust(w) for v, w in zip(row, widths, strict=True)))
    return 0
