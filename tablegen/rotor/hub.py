"""Rotor state from the airframe motion and controls: inflow, flapping and hub loads together.

Couples, for longitudinal flight, the hub-plane kinematics (eq. 3.14, App. C.19-C.21), the uniform
momentum inflow (D.14 with D.1-D.2, D.12, D.16-D.18), the flapping (quasi-steady 3.40-3.41, or a1, b1
given by a dynamic flapping model) and the rotor loads T_HP, H_HP (3.12-3.13). The inflow appears on
both sides (thrust depends on lambda_HP, lambda_HP on thrust), so lambda_HP is found by a secant
iteration on ``g(lambda_HP) = lambda_TPP(C_T(lambda_HP), alpha_TPP(lambda_HP)) + mu a1 - lambda_HP``;
each step solves D.14 exactly. The map is a contraction (more inflow -> less thrust -> less induced
inflow), and the iteration stops at an explicit tolerance or raises.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from tablegen.errors import ConvergenceError
from tablegen.rotor.flapping import flapping_quasi_steady
from tablegen.rotor.inflow import glauert_inflow
from tablegen.rotor.loads import load_scale, rotor_force_body, rotor_hforce_hp, rotor_thrust_hp

HUB_TOL = 1e-12


class RotorState(NamedTuple):
    """Rotor state in longitudinal flight (SI, radians; arrays broadcast over the inputs).

    mu_x: advance ratio relative to the hub plane (3.14); alpha_s: hub-plane angle of attack (positive
    tilted back); alpha_tpp: TPP angle of attack (D.17); mu: advance ratio relative to the TPP (D.12);
    lambda_hp / lambda_tpp: inflow ratios (positive down); a1, b1: flapping; thrust_hp, hforce_hp:
    T_HP (positive down) and H_HP (positive forward) [N]; ct: thrust coefficient normal to the TPP
    (D.1, D.13); airspeed [m/s].
    """

    mu_x: np.ndarray
    alpha_s: np.ndarray
    alpha_tpp: np.ndarray
    mu: np.ndarray
    lambda_hp: np.ndarray
    lambda_tpp: np.ndarray
    a1: np.ndarray
    b1: np.ndarray
    thrust_hp: np.ndarray
    hforce_hp: np.ndarray
    ct: np.ndarray
    airspeed: np.ndarray


def hub_plane_velocity(u, w, shaft_tilt):
    """Velocity components in the hub plane and along the shaft, eqs. (C.19) and (C.21) [m/s].

    ``V_xs = u cos(theta_S) - w sin(theta_S)`` (in the hub plane, forward) and
    ``V_zs = u sin(theta_S) + w cos(theta_S)`` (along k_S, down); mu_x = V_xs / (Omega R) is eq. (3.14).
    """
    cs, ss = np.cos(shaft_tilt), np.sin(shaft_tilt)
    return u * cs - w * ss, u * ss + w * cs


# 100 lines, 27 of them its docstring (each argument with its units): the equations of App. D in the seed's order, kept
# whole to read against it.
def rotor_state(
    rotor,
    rho,
    u,
    w,
    q,
    theta0,
    A1,
    B1,
    shaft_tilt,
    *,
    flapping=None,
    lambda_guess=None,
    tol: float = HUB_TOL,
    max_iter: int = 40,
) -> RotorState:
    """Solve the coupled inflow-flapping-thrust problem for a given airframe motion and controls.

    Parameters
    ----------
    rotor : tablegen.aircraft.RotorSpec
        Rotor description.
    rho : float
        Air density [kg/m^3].
    u, w : array_like
        Air-relative velocity of the CG in body axes [m/s] (u forward, w down; no wind: the body velocity).
    q : array_like
        Pitch rate [rad/s], positive nose up.
    theta0, A1, B1 : array_like
        Collective, lateral and longitudinal cyclic [rad] (eq. 3.1).
    shaft_tilt : float
        theta_S [rad], positive tilted back (the Bell 206B-3 has -5 deg).
    flapping : tuple (a1, b1, a1dot, b1dot), callable or None
        Flapping from a dynamic model [rad, rad/s]; a callable ``f(lambda_hp) -> (a1, b1, a1dot, b1dot)``
        when the flapping depends on the inflow being solved (first-order model); ``None`` uses the
        quasi-steady model (3.40-3.41).
    lambda_guess : array_like, optional
        Starting hub-plane inflow (e.g. the previous time step).

    Returns
    -------
    RotorState
    """
    u = np.asarray(u, dtype=float)
    w = np.asarray(w, dtype=float)
    vxs, vzs = hub_plane_velocity(u, w, shaft_tilt)
    vt = rotor.tip_speed
    mu_x = vxs / vt  # 3.14
    alpha_s = np.arctan2(vzs, np.maximum(vxs, 1e-9 * vt))
    airspeed = np.hypot(u, w)
    gamma = rotor.lock_number(rho)
    scale = load_scale(rho, rotor.chord, rotor.lift_slope, rotor.radius, rotor.omega, rotor.n_blades)
    tnorm = rho * rotor.disc_area * vt * vt
    twist, a0, omega = rotor.twist, rotor.precone, rotor.omega
    cd_cla = rotor.drag_coefficient / rotor.lift_slope

    def evaluate(lam_hp):
        if flapping is None:
            a1, b1 = flapping_quasi_steady(mu_x, lam_hp, theta0, A1, B1, twist, a0, q, gamma, omega)
            a1dot = b1dot = 0.0
        elif callable(flapping):
            a1, b1, a1dot, b1dot = flapping(lam_hp)
        else:
            a1, b1, a1dot, b1dot = flapping
        t_hp = rotor_thrust_hp(scale, mu_x, lam_hp, theta0, B1, twist, b1dot, omega)
        h_hp = rotor_hforce_hp(scale, mu_x, lam_hp, theta0, A1, B1, twist, a0, a1, b1, a1dot, b1dot, q, omega, cd_cla)
        t_tpp = -t_hp * np.cos(a1) - h_hp * np.sin(a1)  # D.1
        ct = t_tpp / tnorm  # D.13
        alpha_tpp = alpha_s + a1  # D.17
        mu = airspeed * np.cos(alpha_tpp) / vt  # D.12
        ct_pos = np.maximum(ct, 1e-7)
        lam_tpp = glauert_inflow(mu, alpha_tpp, ct_pos)  # D.14
        g = lam_tpp + mu * a1 - lam_hp  # D.18
        return g, (a1, b1, t_hp, h_hp, ct, alpha_tpp, mu, lam_tpp)

    if lambda_guess is None:
        lam0 = np.sqrt(0.5 * 0.004) * np.ones(np.broadcast_shapes(u.shape, np.shape(theta0), np.shape(q)))
    else:
        lam0 = np.asarray(lambda_guess, dtype=float) * 1.0
    g0, _ = evaluate(lam0)
    lam1 = lam0 + 0.5 * g0  # damped fixed-point step to start the secant
    for _ in range(max_iter):
        g1, extra = evaluate(lam1)
        if np.all(np.abs(g1) <= tol):
            a1, b1, t_hp, h_hp, ct, alpha_tpp, mu, lam_tpp = extra
            if np.any(ct <= 0):
                raise ConvergenceError(
                    f"rotor state: the rotor produces no positive thrust (C_T = {np.min(ct):.3g}) at "
                    f"theta0 = {np.degrees(np.min(theta0)):.3g} deg; expected a lifting rotor"
                )
            return RotorState(mu_x, alpha_s, alpha_tpp, mu, lam1, lam_tpp, a1, b1, t_hp, h_hp, ct, airspeed)
        dg = g1 - g0
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(np.abs(dg) > 1e-300, -g1 * (lam1 - lam0) / dg, 0.5 * g1)
        lam0, g0 = lam1, g1
        lam1 = lam1 + np.where(np.abs(g1) <= tol, 0.0, step)
    raise ConvergenceError(
        f"rotor state: hub-plane inflow did not converge in {max_iter} secant steps "
        f"(residual {np.max(np.abs(g1)):.2e} > {tol:.1e}) at u = {np.max(u):.3g} m/s, w = {np.max(w):.3g} m/s"
    )


# 87 lines, 32 of them its docstring (each argument with its units): one Newton iteration with its checks.
def controls_for_rotor_force(
    rotor,
    rho,
    u,
    w,
    q,
    force_x,
    force_z,
    shaft_tilt,
    *,
    A1=0.0,
    guess=None,
    rtol: float = 1e-10,
    max_iter: int = 30,
):
    """Collective and longitudinal cyclic that make the quasi-steady rotor deliver a given force.

    The online mapping of docs/architecture.md §4: from telemetry the rotor force is known (measured specific force
    times mass, minus weight and fuselage drag, eq. 3.11), but the swashplate usually is not. This solves
    ``F_x(theta0, B1) = force_x`` and ``F_z(theta0, B1) = force_z`` for the rotor force at the hub in body
    axes (eqs. 3.8-3.9 rotor terms, via :func:`tablegen.rotor.loads.rotor_force_body`), with the quasi-steady
    rotor of eqs. (3.12)-(3.13), (3.40)-(3.41) and (D.14) at the current pitch rate q. Vectorized Newton
    iteration on the 2x2 system with a finite-difference Jacobian.

    Parameters
    ----------
    rotor : tablegen.aircraft.RotorSpec
    rho : float
        Air density [kg/m^3].
    u, w, q : array_like
        Body-axis velocity [m/s] and pitch rate [rad/s].
    force_x, force_z : array_like
        Rotor force at the hub in body axes [N] (x forward, z down: a lifting rotor has force_z < 0).
    shaft_tilt : float
        theta_S [rad].
    A1 : array_like
        Lateral cyclic [rad] (0 in longitudinal flight).
    guess : tuple (theta0, B1), optional
        Starting controls [rad] (e.g. the previous sample).

    Returns
    -------
    theta0, B1 : numpy.ndarray
        [rad]
    state : RotorState
        The rotor state at the solution (a1, b1, alpha_TPP, mu, C_T, inflow).
    """
    fx_t = np.asarray(force_x, dtype=float)
    fz_t = np.asarray(force_z, dtype=float)
    shape = np.broadcast_shapes(np.shape(u), np.shape(w), np.shape(q), fx_t.shape, fz_t.shape)
    if guess is None:
        th = np.full(shape, 0.25)
        b1c = np.zeros(shape)
    else:
        th = np.broadcast_to(np.asarray(guess[0], float), shape).copy()
        b1c = np.broadcast_to(np.asarray(guess[1], float), shape).copy()
    scale = np.maximum(np.hypot(fx_t, fz_t), 1.0)
    lam = None
    eps = 1e-6

    def force(th_, b1_, lam_):
        st = rotor_state(rotor, rho, u, w, q, th_, A1, b1_, shaft_tilt, lambda_guess=lam_)
        fx, fz = rotor_force_body(st.thrust_hp, st.hforce_hp, shaft_tilt)
        return fx, fz, st

    for _ in range(max_iter):
        fx, fz, st = force(th, b1c, lam)
        lam = st.lambda_hp
        rx, rz = fx - fx_t, fz - fz_t
        if np.all(np.hypot(rx, rz) <= rtol * scale):
            return th, b1c, st
        fx1, fz1, _ = force(th + eps, b1c, lam)
        fx2, fz2, _ = force(th, b1c + eps, lam)
        j11, j21 = (fx1 - fx) / eps, (fz1 - fz) / eps
        j12, j22 = (fx2 - fx) / eps, (fz2 - fz) / eps
        det = j11 * j22 - j12 * j21
        with np.errstate(divide="ignore", invalid="ignore"):
            d_th = (j22 * rx - j12 * rz) / det
            d_b1 = (-j21 * rx + j11 * rz) / det
        d_th = np.clip(np.nan_to_num(d_th), -0.1, 0.1)
        d_b1 = np.clip(np.nan_to_num(d_b1), -0.1, 0.1)
        th, b1c = th - d_th, b1c - d_b1
    raise ConvergenceError(
        f"controls for rotor force: no converged collective/cyclic in {max_iter} Newton steps (force residual "
        f"{np.max(np.hypot(rx, rz)):.3g} N); the requested rotor force is probably outside what the rotor can "
        "deliver at this speed"
    )
