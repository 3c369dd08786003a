"""``tablegen trim``: trimmed flight conditions (seed §3.5) as JSON or a readable table."""

from __future__ import annotations

import json
import math

from tablegen.commands._common import (
    KT,
    add_aircraft_args,
    aircraft_and_density,
    check_plot_target,
    inputs_of,
    parse_values,
)
from tablegen.errors import InputRangeError

#: The most trims one sweep runs (--airspeed-kt values x --flight-path-deg values), about two minutes.
MAX_TRIMS = 5000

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
    p.add_argument("--plot", metavar="FILE.png",
                   help="draw the trim controls, attitudes and alpha_TPP against advance ratio, one curve per "
                   "flight-path angle (like seed Fig. 3.21-3.22; needs matplotlib: extra [plot])")
    p.set_defaults(func=run)


def run(args) -> int:
    from tablegen.trim import trim

    speeds = parse_values(args.airspeed_kt, "--airspeed-kt", MAX_TRIMS)
    paths = parse_values(args.flight_path_deg, "--flight-path-deg", MAX_TRIMS)
    if speeds.size * paths.size > MAX_TRIMS:
        raise InputRangeError(f"--airspeed-kt x --flight-path-deg: {speeds.size} airspeeds x {paths.size} flight-path "
                              f"angles = {speeds.size * paths.size} trims; expected at most {MAX_TRIMS}")
    plot = check_plot_target(args.plot, inputs=inputs_of(args, "--aircraft"))
    aircraft, rho, _ = aircraft_and_density(args)
    records = []
    for g in paths:
        prev = None
        for v in speeds:
            prev = trim(aircraft, float(v) * KT, math.radians(float(g)), rho, guess=prev)
            records.append(prev.to_json())
    if plot is not None:
        with plot.writing() as path:
            plot_trim(records, aircraft.name, path)
    if args.json:
        print(json.dumps(records[0] if len(records) == 1 else records, indent=2))
        return 0
    print(f"{aircraft.name}: trimmed flight, rho = {rho:.4f} kg/m^3")
    rows = [[fmt.format(r[k]).strip() for k, _, fmt in COLUMNS] for r in records]
    widths = [max(len(h), *(len(row[i]) for row in rows)) for i, (_, h, _) in enumerate(COLUMNS)]
    print("  ".join(h.rjust(w) for (_, h, _), w in zip(COLUMNS, widths, strict=True)))
    for row in rows:
        print("  ".join(v.rjust(w) for v, w in zip(row, widths, strict=True)))
    if args.plot:
        print(f"plot -> {args.plot}")
    return 0


def plot_trim(records, name, path) -> None:
    """Trim sweep plot: controls, flapping, attitude and alpha_TPP vs mu, one line per flight-path angle."""
    from tablegen.plotting import pyplot

    plt = pyplot()
    panels = [("collective_deg", "collective theta0 [deg]"), ("long_cyclic_deg", "long. cyclic B1 [deg]"),
              ("a1_deg", "flapping a1 [deg]"), ("b1_deg", "flapping b1 [deg]"),
              ("pitch_deg", "pitch attitude [deg]"), ("alpha_tpp_deg", "alpha_TPP [deg]")]
    fig, axes = plt.subplots(3, 2, figsize=(10, 9), sharex=True)
    paths = sorted({round(r["flight_path_deg"], 6) for r in records})
    for g in paths:
        rs = [r for r in records if round(r["flight_path_deg"], 6) == g]
        mu = [r["mu"] for r in rs]
        for ax, (key, _) in zip(axes.flat, panels, strict=True):
            ax.plot(mu, [r[key] for r in rs], marker="o", ms=3, label=f"{g:+g} deg")
    for ax, (_, label) in zip(axes.flat, panels, strict=True):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("advance ratio mu [-]")
    axes[0, 0].legend(title="flight path", fontsize=8)
    fig.suptitle(f"{name}: trim (seed §3.5, cf. Fig. 3.21-3.22)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
