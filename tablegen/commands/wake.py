"""``tablegen wake``: tip-vortex wake of a condition -- miss distance, BVI locations, plot (seed §3.3, §4.2)."""

from __future__ import annotations

import json
import math

from tablegen.commands._common import KT, add_aircraft_args, add_condition_args, condition_from_args
from tablegen.errors import InputRangeError


def register(sub) -> None:
    p = sub.add_parser(
        "wake",
        help="prescribed tip-vortex wake: miss distance to the TPP and BVI locations",
        description="Quasi-steady prescribed tip-vortex wake (seed eqs. 3.42-3.54) of a trimmed flight "
        "(--airspeed-kt, --flight-path-deg) or a table point (--mu, --alpha-tpp-deg, --ct): the miss "
        "distance of the wake to the blades over the outer half span, and the blade-vortex interaction "
        "traces (blade azimuth, radius). --plot draws the wake from above and from the side.",
    )
    add_aircraft_args(p)
    add_condition_args(p)
    p.add_argument("--turns", type=float, default=4.0, metavar="N", help="wake length in revolutions (default 4)")
    p.add_argument("--dpsi-deg", type=float, default=1.0, metavar="D",
                   help="blade azimuth step [deg], 360/D an integer (default 1)")
    p.add_argument("--max-interactions", type=int, default=8, metavar="K",
                   help="interaction traces listed, closest first (default 8)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE.png", help="draw the wake from above and from the side")
    p.set_defaults(func=run)


def run(args) -> int:
    from tablegen.aero import WakeOptions
    from tablegen.wake.interactions import wake_report

    if not (math.isfinite(args.dpsi_deg) and args.dpsi_deg > 0):
        raise InputRangeError(f"--dpsi-deg: {args.dpsi_deg}; expected > 0 deg")
    if args.max_interactions < 0:
        raise InputRangeError(f"--max-interactions: {args.max_interactions}; expected >= 0")
    options = WakeOptions(turns=args.turns, dpsi=math.radians(args.dpsi_deg))
    aircraft, cond, tr, _ = condition_from_args(args)
    rep = wake_report(cond, options)
    chord = aircraft.rotor.chord
    inter = [it.to_json(chord) for it in rep.interactions[: args.max_interactions]]
    out = {
        "mu": float(cond.mu),
        "alpha_tpp_deg": math.degrees(float(cond.alpha_tpp)),
        "ct": float(cond.ct),
        "inflow_tpp": float(cond.lambda_tpp),
        "turns": options.turns,
        "miss_distance_m": rep.miss_distance,
        "miss_distance_chords": rep.miss_distance / chord,
        "miss_psi_deg": math.degrees(rep.miss_psi),
        "miss_r_over_R": rep.miss_x,
        "mean_height_advancing_m": rep.mean_miss_advancing_front,
        "n_crossings": int(rep.crossings.psi.size),
        "interactions": inter,
    }
    if tr is not None:
        out = {"airspeed_kt": tr.airspeed / KT, "flight_path_deg": math.degrees(tr.flight_path), **out}
    if args.plot:
        from tablegen.wake.plot import plot_wake

        plot_wake(cond, args.plot, options, rep)
        out["plot"] = str(args.plot)
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    head = f"{aircraft.name}: "
    if tr is not None:
        head += f"{out['airspeed_kt']:.1f} kt, flight path {out['flight_path_deg']:+.1f} deg -> "
    print(head + f"mu = {out['mu']:.3f}, alpha_TPP = {out['alpha_tpp_deg']:+.2f} deg, C_T = {out['ct']:.5f}, "
          f"lambda_TPP = {out['inflow_tpp']:+.4f}")
    print(f"wake: {options.turns:g} turns, quasi-steady (seed eqs. 3.52-3.54), outer half span")
    print(f"closest miss distance: {out['miss_distance_m']:+.3f} m = {out['miss_distance_chords']:+.2f} chords "
          f"(vortex {'above' if out['miss_distance_m'] > 0 else 'below'} the blade) at psi = "
          f"{out['miss_psi_deg']:.0f} deg, r/R = {out['miss_r_over_R']:.2f}")
    print(f"mean vortex height above the blade on the advancing side: {out['mean_height_advancing_m']:+.3f} m")
    print("BVI interaction traces (closest first):")
    print("  side        psi range [deg]   r/R range    closest: psi [deg]  r/R   miss [c]  angle [deg]  age [deg]")
    for it in inter:
        print(f"  {it['side']:<10}  {it['psi_start_deg']:5.0f} -> {it['psi_end_deg']:5.0f}    "
              f"{it['r_over_R_min']:.2f}-{it['r_over_R_max']:.2f}            {it['psi_closest_deg']:5.0f}  "
              f"{it['r_over_R_closest']:.2f}  {it['miss_distance_chords']:+7.2f}  {it['crossing_angle_deg']:9.0f}"
              f"  {it['wake_age_deg']:9.0f}")
    if args.plot:
        print(f"plot: {args.plot}")
    return 0
