"""Tip-vortex strength from the maximum bound circulation of the blade (seed §3.3.2.1).

The trailed vorticity of the outer blade rolls up into one tip vortex whose circulation equals the
maximum bound circulation of the blade (seed assumption, §3.3.1; Leishman PHA §10.4). The bound
circulation follows from the lift by Kutta-Joukowski, eq. (3.42): ``Gamma_b = 1/2 V c C_l = L' / (rho V)``.
With the low-frequency strip loads (eqs. E.1-E.6) ``Gamma_b(x)`` is quadratic in x and its maximum lies
at the station of eq. (3.43).

References
----------
.. [1] Seed dissertation, eqs. (3.42)-(3.43), (E.1)-(E.6).
.. [2] Leishman, J. G., *Principles of Helicopter Aerodynamics*, 2nd ed., 2006, §10.4 (tip-vortex
       strength, roll-up of the trailed wake).
"""

from __future__ import annotations

import numpy as np

from tablegen.errors import InputRangeError


def x_gamma_max(
    psi,
    theta0,
    A1,
    B1,
    twist,
    mu_x,
    mu_y=0.0,
    a1=0.0,
    b1=0.0,
    q_over_omega=0.0,
    p_cos_over_omega=0.0,
    a1dot_over_omega=0.0,
    b1dot_over_omega=0.0,
):
    """Radial station of maximum bound circulation, seed eq. (3.43) (unclipped) [-].

    ``x = [-theta0 - (q/Omega - A1 + theta_TW mu_y + b1 + a1dot/Omega) cos(psi)
    - (p cos(theta_S)/Omega - B1 + theta_TW mu_x - a1 + b1dot/Omega) sin(psi)] / (2 theta_TW)``

    Re-derived and confirmed: ``d/dx (u_T theta - u_P) = 0`` with u_T, u_P from eqs. (E.1)-(E.2), beta
    from (E.3)-(E.4), theta from (E.5); the inflow lambda is uniform, as in the dynamics model.

    Parameters
    ----------
    psi : array_like
        Blade azimuth [rad].
    theta0, A1, B1 : array_like
        Collective and cyclic pitch [rad] (eq. 3.1).
    twist : float
        Linear twist theta_TW [rad] (tip minus root); must be non-zero (no interior maximum otherwise).
    mu_x, mu_y : array_like
        Advance ratios [-].
    a1, b1 : array_like
        Flapping [rad].
    q_over_omega, p_cos_over_omega, a1dot_over_omega, b1dot_over_omega : array_like
        Pitch and roll rate and flapping rates over Omega [-].

    Returns
    -------
    ndarray
        x = r/R of the stationary point of Gamma_b(x) [-].
    """
    if twist == 0:
        raise InputRangeError("wake: twist = 0: eq. (3.43) needs a non-zero linear twist [rad]")
    c, s = np.cos(psi), np.sin(psi)
    num = (
        -np.asarray(theta0)
        - (q_over_omega - A1 + twist * mu_y + b1 + a1dot_over_omega) * c
        - (p_cos_over_omega - B1 + twist * mu_x - a1 + b1dot_over_omega) * s
    )
    return num / (2.0 * twist)


def bound_circulation(lift, rho, velocity):
    """Bound circulation Gamma_b = L' / (rho V) [m^2/s], Kutta-Joukowski, seed eq. (3.42).

    Parameters
    ----------
    lift : array_like
        Section lift per unit span [N/m].
    rho : float
        Air density [kg/m^3].
    velocity : array_like
        Section speed V = Omega R u_T [m/s]; sections with ``|V|`` below 1e-9 m/s get 0.
    """
    v = np.asarray(velocity, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.abs(v) > 1e-9, np.asarray(lift) / (rho * v), 0.0)


def tip_vortex_strength(condition, psi, x_root=None):
    """Tip-vortex circulation of a blade at azimuth psi in a TPP table point, seed eqs. (3.42)-(3.43).

    Gamma_v(psi) = max over the blade of the bound circulation of the low-frequency (uniform-inflow)
    strip loads of ``condition.section_loads``; the maximum is at eq. (3.43) clipped to the aerodynamic
    blade ``[x_root, 1]`` (for a twisted blade the circulation is concave in x, so the clipped station is
    the maximum; both ends are checked as well, which also covers theta_TW >= 0).

    Parameters
    ----------
    condition : tablegen.rotor.tpp.TPPCondition
        The table point (a1 = b1 = 0, q = 0 in TPP axes).
    psi : array_like
        Blade azimuth(s) [rad]; blade k of the rotor uses its own azimuth.
    x_root : float, optional
        Inner end of the aerodynamic blade [-]; default ``condition.rotor.root_cutout``.

    Returns
    -------
    gamma : ndarray
        Circulation [m^2/s] (positive for upward lift).
    x_max : ndarray
        Station of the maximum [-].
    """
    rotor = condition.rotor
    psi = np.asarray(psi, dtype=float)
    x0 = float(rotor.root_cutout if x_root is None else x_root)
    cand = [np.full(psi.shape, 1.0), np.full(psi.shape, x0)]
    if rotor.twist != 0:
        xs = x_gamma_max(psi, condition.theta0, condition.A1, condition.B1, rotor.twist, condition.mu)
        cand.insert(0, np.clip(xs, x0, 1.0))
    xs = np.stack(cand)
    loads = condition.section_loads(psi[None], xs, inflow="uniform")
    gam = bound_circulation(loads.lift, condition.rho, rotor.tip_speed * loads.u_t)
    k = np.argmax(gam, axis=0)
    take = np.take_along_axis
    return take(gam, k[None], 0)[0], take(xs, k[None], 0)[0]
