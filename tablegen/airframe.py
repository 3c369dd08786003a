"""Forces and moments on the rigid airframe in longitudinal flight (seed §3.2.2.1, App. B).

Pure, vectorized functions; body axes (x forward along the waterline, z down), SI units.
"""

from __future__ import annotations

import numpy as np

from tablegen.atmosphere import G0
from tablegen.rotor.loads import rotor_force_body


def fuselage_drag(rho, airspeed, flat_plate_area):
    """Fuselage drag D = 1/2 rho V^2 f [N], seed eq. (3.11); acts along the free stream, through the CG."""
    return 0.5 * rho * np.asarray(airspeed) ** 2 * flat_plate_area


def body_loads(airframe, rho, u, w, theta_b, thrust_hp, hforce_hp):
    """Sum of external forces X, Z [N] and pitching moment M [N m] about the CG, seed eqs. (3.8)-(3.10).

    Drag acts along the free stream: ``-D (u, w) / V``, which is the seed's ``-D cos(gamma_D + theta_B)``,
    ``-D sin(gamma_D + theta_B)`` for no wind.

    The moment of the rotor force about the CG is taken as ``M = z_H F_x - x_H F_z`` with the hub at
    ``(x_H, z_H)`` from the CG in body axes (eq. C.3: x_H > 0 ahead, z_H > 0 below). The OCR text of
    eqs. (3.10) and (3.26) has the opposite overall sign, which would make an upward thrust aft of the CG
    pitch the nose *up*; that contradicts the seed's own §5.3.1 ("the thrust vector causes a nose-down
    moment about the center of gravity" for a CG forward of the mast), so the physical sign is used.

    Parameters
    ----------
    airframe : tablegen.aircraft.AirframeSpec
    rho : float
        Air density [kg/m^3].
    u, w : array_like
        Body-axis velocity [m/s].
    theta_b : array_like
        Pitch attitude [rad], positive nose up.
    thrust_hp, hforce_hp : array_like
        Rotor loads in shaft axes (T_HP positive down, H_HP positive forward) [N].
    """
    weight = airframe.mass * G0
    v = np.hypot(u, w)
    drag = fuselage_drag(rho, v, airframe.flat_plate_area)
    with np.errstate(invalid="ignore", divide="ignore"):
        dx = np.where(v > 0, -drag * u / np.where(v > 0, v, 1.0), 0.0)
        dz = np.where(v > 0, -drag * w / np.where(v > 0, v, 1.0), 0.0)
    fx, fz = rotor_force_body(thrust_hp, hforce_hp, airframe.shaft_tilt)
    x = fx + dx - weight * np.sin(theta_b)
    z = fz + dz + weight * np.cos(theta_b)
    m = airframe.hub_z * fx - airframe.hub_x * fz + airframe.pitching_moment
    return x, z, m
