"""Rotor loads of a two-bladed teetering rotor in longitudinal flight (seed §3.2.2.1, App. E).

Sign convention of the seed (App. D.1, E.12), kept here: T_HP is positive *down* along k_S and H_HP
positive *forward* along i_S, so T_HP < 0 for a lifting rotor. The strip loads return the physical
lift (up) and drag (opposing rotation) per unit span.

Quasi-steady strip theory with a linear lift curve, no reverse flow, no compressibility (seed
§3.2.1). The closed forms integrate from the hub to the tip (x = 0..1) as the seed does; the factor
``N_b / 2`` makes explicit that the seed's closed forms (E.14, E.16, E.30) are the sum over the two
blades of a teetering rotor.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


def load_scale(rho, chord, lift_slope, radius, omega, n_blades=2):
    """``(N_b/2) 1/2 rho c C_La R (Omega R)^2`` [N], the common factor of eqs. (3.12)-(3.13)."""
    return 0.5 * n_blades * 0.5 * rho * chord * lift_slope * radius * (omega * radius) ** 2


def rotor_thrust_hp(scale, mu, lam, theta0, B1, twist, b1dot, omega):
    """Rotor thrust along k_S (positive down) T_HP [N], seed eq. (3.13) / (E.14), longitudinal flight.

    ``T_HP = K {-(2/3 + mu^2) theta0 - (1/2 + mu^2/2) theta_TW + mu B1 + lambda_HP - 1/2 mu b1dot/Omega}``
    (A1 does not appear: C_T_HP = 0).
    """
    return scale * (
        -(2.0 / 3.0 + mu * mu) * theta0
        - (0.5 + 0.5 * mu * mu) * twist
        + mu * B1
        + lam
        - 0.5 * mu * b1dot / omega
    )


def rotor_hforce_hp(scale, mu, lam, theta0, A1, B1, twist, a0, a1, b1, a1dot, b1dot, q, omega, cd_over_cla):
    """In-plane H-force along i_S (positive forward) H_HP [N], seed eq. (3.12) / (E.16), longitudinal flight.

    Coefficients A..E of the seed's longitudinal reduction of E.16 (higher harmonics neglected).
    """
    qo, a1o, b1o = q / omega, a1dot / omega, b1dot / omega
    A = -mu * lam - (2.0 / 3.0) * a1 + (1.0 / 3.0) * b1o
    B = -0.5 * mu * lam - 0.5 * a1 + 0.25 * b1o
    C = 0.125 * mu * qo + (1.0 / 3.0) * a0 + 0.125 * mu * a1o
    D = -0.5 * lam - 0.5 * mu * a1 + 0.375 * mu * b1o
    E = (
        (1.0 / 3.0) * qo * a0
        + 1.5 * lam * a1
        + 0.125 * mu * qo * b1
        - 0.5 * mu * a0 * a0
        - 0.5 * mu * a1 * a1
        + (1.0 / 3.0) * a0 * b1
        - lam * b1o
        + (1.0 / 3.0) * a1o * a0
        + 0.125 * mu * a1o * b1
        + 0.125 * mu * b1o * a1
        - cd_over_cla * mu
    )
    return scale * (theta0 * A + twist * B - A1 * C - B1 * D + E)


def rotor_torque(scale, radius, mu, lam, theta0, A1, B1, twist, a0, a1, b1, a1dot, b1dot, q, omega, cd_over_cla):
    """Rotor torque Q_HP [N m], seed eq. (E.30), longitudinal flight (higher harmonics neglected).

    Positive Q_HP is the aerodynamic torque the engine must supply (induced + profile).
    """
    qo, a1o, b1o = q / omega, a1dot / omega, b1dot / omega
    A = (2.0 / 3.0) * lam - (1.0 / 3.0) * mu * b1o
    B = 0.5 * lam - 0.25 * mu * b1o
    C = -0.25 * qo + (1.0 / 3.0) * mu * a0 - (0.125 * mu * mu + 0.25) * b1 - 0.25 * a1o
    D = 0.5 * mu * lam - (0.125 * mu * mu - 0.25) * a1 - 0.25 * b1o
    E = (
        -lam * lam
        - 0.25 * qo * qo
        + (2.0 / 3.0) * mu * qo * a0
        + mu * lam * a1
        - 0.5 * qo * b1
        - 0.5 * mu * mu * a0 * a0
        - (0.375 * mu * mu + 0.25) * a1 * a1
        - (0.125 * mu * mu + 0.25) * b1 * b1
        + (2.0 / 3.0) * mu * a0 * b1
        - 0.5 * qo * a1o
        + (2.0 / 3.0) * mu * a1o * a0
        - 0.5 * a1o * b1
        + 0.5 * b1o * a1
        - 0.25 * a1o * a1o
        - 0.25 * b1o * b1o
        + cd_over_cla * (0.5 + 0.5 * mu * mu)
    )
    return scale * radius * (theta0 * A + twist * B - A1 * C - B1 * D + E)


def rotor_force_body(thrust_hp, hforce_hp, shaft_tilt):
    """Rotor force at the hub in body axes (Fx forward, Fz down) [N], from T^{S/B} (eq. A.6).

    ``Fx = T_HP sin(theta_S) + H_HP cos(theta_S)``, ``Fz = T_HP cos(theta_S) - H_HP sin(theta_S)``, the
    rotor terms of eqs. (3.8)-(3.9).
    """
    cs, ss = np.cos(shaft_tilt), np.sin(shaft_tilt)
    return thrust_hp * ss + hforce_hp * cs, thrust_hp * cs - hforce_hp * ss


class SectionLoads(NamedTuple):
    """Strip loads of one blade section (arrays broadcast over azimuth and span).

    lift [N/m] on the blade, normal to it, up; drag [N/m] on the blade, in the plane, opposing the
    rotation; theta [rad] pitch; u_t, u_p non-dimensional tangential and perpendicular velocities
    (eqs. E.1-E.2, u_p positive down through the disc); alpha [rad] angle of attack theta - u_p/u_t.
    """

    lift: np.ndarray
    drag: np.ndarray
    theta: np.ndarray
    u_t: np.ndarray
    u_p: np.ndarray
    alpha: np.ndarray


def strip_loads(
    psi,
    x,
    *,
    rho,
    chord,
    lift_slope,
    drag_coefficient,
    omega,
    radius,
    mu,
    lam,
    theta0,
    A1,
    B1,
    twist,
    a0,
    a1=0.0,
    b1=0.0,
    a1dot=0.0,
    b1dot=0.0,
    q=0.0,
) -> SectionLoads:
    """Quasi-steady strip loads per unit span at blade azimuth psi and radial station x = r/R.

    Velocities, seed eqs. (E.1)-(E.2) for longitudinal flight (mu_y = p = 0)::

        u_T = x + mu sin(psi)
        u_P = lambda - x q/Omega cos(psi) + mu cos(psi) beta + x betadot/Omega

    with beta, betadot from eqs. (3.2)-(3.3) and theta from eq. (3.1). Loads, eqs. (E.6) and (E.8)
    divided by dr = R dx::

        lift = 1/2 rho c C_La (Omega R)^2 (u_T^2 theta - u_P u_T)          (= -dF_P/dr)
        drag = 1/2 rho c C_La (Omega R)^2 (u_T u_P theta - u_P^2 + C_D/C_La u_T^2)   (= dF_T/dr)

    Parameters
    ----------
    psi : array_like
        Blade azimuth [rad] (0 over the tail, 90 deg on the advancing, starboard side).
    x : array_like
        Radial station r/R [-].
    lam : array_like
        Local inflow ratio through the hub plane (uniform, or a distribution broadcast with psi, x) [-].
    Other parameters are as in :mod:`tablegen.rotor.flapping` (SI, radians).

    Returns
    -------
    SectionLoads
    """
    psi = np.asarray(psi, dtype=float)
    x = np.asarray(x, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    beta = a0 - a1 * c - b1 * s
    betadot = -(a1dot + b1 * omega) * c - (b1dot - a1 * omega) * s
    u_t = x + mu * s
    u_p = lam - x * (q / omega) * c + mu * c * beta + x * betadot / omega
    theta = theta0 - A1 * c - B1 * s + twist * x
    k = 0.5 * rho * chord * lift_slope * (omega * radius) ** 2
    lift = k * (u_t * u_t * theta - u_p * u_t)
    drag = k * (u_t * u_p * theta - u_p * u_p + drag_coefficient / lift_slope * u_t * u_t)
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha = theta - u_p / u_t
    return SectionLoads(lift, drag, theta, u_t, u_p, alpha)
