"""Sensitivity of the trim to the estimated (unpublished) Bell 206B-3 parameters.

For each parameter marked "estimate" in configs/bell206b3.toml, trims at 75 kt level flight and at
60 kt / -6 deg with the value scaled by the factors below, and prints the change of alpha_TPP, collective,
longitudinal cyclic and pitch attitude. The pitch inertia does not enter the trim; its effect is shown
on the peak pitch rate of the cyclic pull-up (configs/maneuvers/cyclic-climb-4425.toml).

    python bench/bench_sensitivity.py
"""

from __future__ import annotations

import math

import numpy as np

from tablegen.aircraft import load_aircraft
from tablegen.dynamics import Controls, initial_state, simulate
from tablegen.trim import KT, trim

CASES = [
    ("lift_slope", 0.9, 1.1),
    ("drag_coefficient", 0.7, 1.3),
    ("flap_inertia", 0.8, 1.2),
    ("flat_plate_area", 0.7, 1.3),
    ("hub_x", -0.10, +0.10),  # additive [m]
    ("hub_z", -0.30, +0.30),  # additive [m]
]


def summary(a, v, g):
    t = trim(a, v * KT, math.radians(g))
    return np.degrees([t.alpha_tpp, t.theta0, t.B1, t.pitch])


def main() -> None:
    base = load_aircraft()
    for v, g in ((75, 0.0), (60, -6.0)):
        ref = summary(base, v, g)
        print(f"\n{v} kt, flight path {g:+.0f} deg: alpha_TPP {ref[0]:.2f}, collective {ref[1]:.2f}, "
              f"B1 {ref[2]:.2f}, pitch {ref[3]:.2f} deg")
        print(f"  {'parameter':18s} {'change':>10s}   d alpha_TPP   d collective   d B1    d pitch  [deg]")
        for key, lo, hi in CASES:
            for delta in (lo, hi):
                cur = getattr(base.rotor, key, None)
                cur = getattr(base.airframe, key) if cur is None else cur
                additive = key in ("hub_x", "hub_z")
                new = cur + delta if additive else cur * delta
                d = summary(base.with_changes(**{key: new}), v, g) - ref
                label = f"{delta:+.2f} m" if additive else f"x{delta:.2f}"
                print(f"  {key:18s} {label:>10s}   {d[0]:+10.3f}   {d[1]:+11.3f}   {d[2]:+6.3f}  {d[3]:+7.3f}")
    print("\npitch inertia (cyclic pull-up, -2 deg/s aft cyclic for 1.5 s): peak pitch rate")
    tr = trim(base, 75 * KT, 0.0)
    for f in (0.7, 1.0, 1.3):
        a = base.with_changes(pitch_inertia=base.airframe.pitch_inertia * f)
        c = Controls(theta0=lambda t: tr.theta0, B1=lambda t: tr.B1 - math.radians(2.0) * min(t, 1.5))
        s = simulate(a, 1.225, initial_state(tr), c, 3.0, flapping="quasi-steady", dt=0.01)
        print(f"  Iyy x{f:.1f}: {np.degrees(s.column('q')).max():6.2f} deg/s")


if __name__ == "__main__":
    main()
