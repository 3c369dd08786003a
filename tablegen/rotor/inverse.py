"""The quasi-steady rotor run backwards: from a rotor force to the flapping, inflow and table point.

The online mapping of docs/architecture.md §4 (steps 2-5) as one small Newton problem with an analytic
Jacobian. It solves the same equations as :func:`tablegen.rotor.hub.controls_for_rotor_force` (the quasi-steady
rotor of seed eqs. 3.12-3.13, 3.40-3.41, D.1, D.12-D.18, longitudinal flight), in about 1 % of the time.

Reduction (re-derived here; the seed solves the forward problem only). The rotor force at the hub is known in
body axes, so its shaft-axis components are known by the rotation of eq. (A.6) inverted:
``T_HP = F_x sin(theta_S) + F_z cos(theta_S)``, ``H_HP = F_x cos(theta_S) - F_z sin(theta_S)``. Take as the two
unknowns the longitudinal flapping a1 and the TPP inflow L = lambda_TPP. Then, per sample,

- alpha_TPP = alpha_S + a1 (D.17), mu = V cos(alpha_TPP) / (Omega R) (D.12), mu tan(alpha_TPP) = V sin(alpha_TPP)
  / (Omega R);
- the thrust normal to the TPP is T = -T_HP cos(a1) - H_HP sin(a1) (D.1), C_T = T / (rho A (Omega R)^2) (D.13);
- lambda_HP = L + mu a1 (D.18);
- the thrust equation (3.13, b1dot = 0) and the quasi-steady a1 equation (3.40) are *linear* in (theta0, B1)
  for given (a1, lambda_HP): a 2x2 system with the constant matrix
  ``M = [[-(2/3 + mu_x^2), mu_x], [8/3 mu_x, -(1 + 3/2 mu_x^2)]]``, whose determinant
  ``2/3 - 2/3 mu_x^2 + 3/2 mu_x^4`` is positive for every mu_x, is solved in closed form;
- b1 follows from (3.41) alone (it does not depend on theta0, B1 or the inflow).

Two residuals remain:

- r1 = L + mu tan(alpha_TPP) - C_T / (2 sqrt(mu^2 + L^2))       (Glauert, D.14, sign as in docs/frames.md)
- r2 = H_HP(theta0, B1, lambda_HP, a1, b1) / K - H_HP,target / K  (the H-force, 3.12 = E.16; K = load_scale)

and, where the vehicle reports its swashplate (theta0 and B1 given), r2 is replaced by the quasi-steady
flapping equation itself, r2 = a1 - a1_qs(theta0, B1, lambda_HP) (3.40), so the flapping follows the reported
controls while the thrust (hence C_T and the inflow) still comes from the measured force.

The Jacobian d(r1, r2)/d(a1, L) is analytic (derived by the chain rule through alpha_TPP(a1), mu(a1), C_T(a1),
lambda_HP(a1, L) and the closed-form theta0(a1, L), B1(a1, L); see :func:`_residuals`), so one Newton step costs
one evaluation. From the previous sample (live) the iteration converges in 2-3 steps; from the closed-form
start (a1 = 0, the alpha = 0 inflow of D.21) in 4-6.

Two entry points: :func:`solve_rotor_force` vectorized over arrays (a whole log) and
:func:`solve_rotor_force_scalar` on Python floats (one live sample, no numpy overhead). Neither raises on
bad input: a sample whose iteration does not converge (non-finite input, a force the rotor cannot produce)
comes back with ``converged = False`` and whatever values the last iterate had.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

#: Newton tolerance on both (non-dimensional) residuals.
SOLVE_TOL = 1e-11
#: Newton iteration limit.
SOLVE_MAX_ITER = 30
# step limits [rad] and [-] (keep a far-off start from jumping to a lower momentum root)
_MAX_DA1 = 0.1
_MAX_DL = 0.05


class RotorSolution(NamedTuple):
    """Quasi-steady rotor for a given rotor force (arrays, or floats from the scalar path). SI, radians.

    theta0, B1: collective and longitudinal cyclic (solved, or the reported ones); a1, b1: flapping;
    alpha_s: hub-plane angle of attack; alpha_tpp: TPP angle of attack (D.17); mu: advance ratio relative to
    the TPP (D.12); mu_x: relative to the hub plane (3.14); ct: thrust coefficient normal to the TPP (D.13);
    thrust: that thrust [N] (positive up); lambda_tpp, lambda_hp: inflow ratios (positive down);
    converged: Newton reached the tolerance with a physical momentum root; unique: the root is on the branch
    where the thrust follows the disc (:func:`_slope` < 0; False near zero thrust, where the force does not
    determine the flapping uniquely); iterations; residual: max |r|.
    """

    theta0: object
    B1: object
    a1: object
    b1: object
    alpha_s: object
    alpha_tpp: object
    mu: object
    mu_x: object
    ct: object
    thrust: object
    lambda_tpp: object
    lambda_hp: object
    converged: object
    unique: object
    iterations: object
    residual: object


def _residuals(a1, L, p, cos, sin, sqrt):
    """Residuals r1, r2 and their analytic Jacobian at (a1, L). Generic over numpy arrays and floats.

    ``p`` = (mu_x, alpha_s, vr, t_k, h_k, kct, twist, a0, A1, qo, lock, cdc, b1, th_rep, b1_rep, rep) with
    vr = V/(Omega R), t_k = T_HP/K, h_k = H_HP/K, kct = K/(rho A (Omega R)^2) = sigma a / 4 (N_b/2 blades
    pairs), qo = q/Omega, cdc = C_D/C_La. ``rep`` (bool or bool array) selects the reported-controls residual.

    Derivatives (chain rule; subscripts a = d/da1, L = d/dL):
      mu_a = -mt,  mt_a = mu  (mt = mu tan alpha_TPP = vr sin alpha_TPP)
      lam = L + mu a1:  lam_a = mu - a1 mt,  lam_L = 1
      C_T = kct (-t_k cos a1 - h_k sin a1):  ct_a = kct (t_k sin a1 - h_k cos a1)
      r1_L = 1 + C_T L / (2 s^3),  r1_a = mu - ct_a / (2 s) - C_T mu mt / (2 s^3),  s = sqrt(mu^2 + L^2)
      rT = t_k + (1 + mu_x^2) tw / 2 - lam,  ra = a1 (1 - mu_x^2/2) - 2 mu_x tw + 2 mu_x lam + 16/lock qo
      (theta0, B1) = M^-1 (rT, ra)  ->  linear in (rT, ra), rT_a = -lam_a, ra_a = (1 - mu_x^2/2) + 2 mu_x lam_a
      H/K = theta0 A + tw B - A1 C - B1 D + E (3.12 = E.16, longitudinal), with
      dH/dtheta0 = A, dH/dB1 = -D, dH/dlam = -mu_x theta0 - mu_x tw/2 + B1/2 + 3/2 a1,
      dH/da1 (explicit) = -2/3 theta0 - tw/2 + mu_x B1/2 + 3/2 lam - mu_x a1
    """
    mux, als, vr, t_k, h_k, kct, tw, a0, A1, qo, lock, cdc, b1, th_rep, b1_rep, _rep = p
    alpha = als + a1
    ca, sa = cos(alpha), sin(alpha)
    mu = vr * ca
    mt = vr * sa
    c1, s1 = cos(a1), sin(a1)
    ct = kct * (-t_k * c1 - h_k * s1)
    ct_a = kct * (t_k * s1 - h_k * c1)
    s2 = mu * mu + L * L
    s = sqrt(s2)
    s3 = s2 * s
    r1 = L + mt - 0.5 * ct / s
    r1_L = 1.0 + 0.5 * ct * L / s3
    r1_a = mu - 0.5 * ct_a / s - 0.5 * ct * mu * mt / s3
    lam = L + mu * a1
    lam_a = mu - a1 * mt
    mux2 = mux * mux
    # closed-form theta0, B1 from the thrust (3.13) and a1 (3.40) equations
    m11 = -(2.0 / 3.0 + mux2)
    m12 = mux
    m21 = (8.0 / 3.0) * mux
    m22 = -(1.0 + 1.5 * mux2)
    det = m11 * m22 - m12 * m21
    rT = t_k + 0.5 * (1.0 + mux2) * tw - lam
    fa = 1.0 - 0.5 * mux2
    ra = a1 * fa - 2.0 * mux * tw + 2.0 * mux * lam + 16.0 / lock * qo
    th = (m22 * rT - m12 * ra) / det
    bb = (-m21 * rT + m11 * ra) / det
    rT_a, rT_L = -lam_a, -1.0
    ra_a, ra_L = fa + 2.0 * mux * lam_a, 2.0 * mux
    th_a = (m22 * rT_a - m12 * ra_a) / det
    th_L = (m22 * rT_L - m12 * ra_L) / det
    bb_a = (-m21 * rT_a + m11 * ra_a) / det
    bb_L = (-m21 * rT_L + m11 * ra_L) / det
    # H-force (3.12 = E.16, longitudinal reduction, rates zero)
    cA = -mux * lam - (2.0 / 3.0) * a1
    cB = -0.5 * mux * lam - 0.5 * a1
    cC = 0.125 * mux * qo + a0 / 3.0
    cD = -0.5 * lam - 0.5 * mux * a1
    cE = (qo * a0 / 3.0 + 1.5 * lam * a1 + 0.125 * mux * qo * b1 - 0.5 * mux * a0 * a0 - 0.5 * mux * a1 * a1
          + a0 * b1 / 3.0 - cdc * mux)
    hk = th * cA + tw * cB - A1 * cC - bb * cD + cE
    h_lam = -mux * th - 0.5 * mux * tw + 0.5 * bb + 1.5 * a1
    h_a1 = -(2.0 / 3.0) * th - 0.5 * tw + 0.5 * mux * bb + 1.5 * lam - mux * a1
    r2h = hk - h_k
    r2h_a = cA * th_a - cD * bb_a + h_lam * lam_a + h_a1
    r2h_L = cA * th_L - cD * bb_L + h_lam
    # reported controls: r2 = a1 - a1_qs(theta0, B1, lambda_HP), eq. (3.40)
    a1qs = ((8.0 / 3.0) * mux * th_rep + 2.0 * mux * tw - (1.0 + 1.5 * mux2) * b1_rep - 2.0 * mux * lam
            - 16.0 / lock * qo) / fa
    r2c = a1 - a1qs
    g = 2.0 * mux / fa
    r2c_a = 1.0 + g * lam_a
    r2c_L = g
    return (r1, r2h, r2c, r1_a, r1_L, r2h_a, r2h_L, r2c_a, r2c_L,
            (th, bb, lam, ct, alpha, mu))


def _constants(rotor, rho, omega, u, w, shaft_tilt, thrust_hp, hforce_hp, q, A1, cos, sin, sqrt, atan2, vmax):
    vt = omega * rotor.radius
    vxs = u * cos(shaft_tilt) - w * sin(shaft_tilt)  # C.19
    vzs = u * sin(shaft_tilt) + w * cos(shaft_tilt)  # C.21
    mux = vxs / vt  # 3.14
    als = atan2(vzs, vmax(vxs, 1e-9 * vt))  # as tablegen.rotor.hub.rotor_state
    vr = sqrt(u * u + w * w) / vt
    k = 0.5 * rotor.n_blades * 0.5 * rho * rotor.chord * rotor.lift_slope * rotor.radius * vt * vt  # load_scale
    kct = 0.25 * rotor.n_blades * rotor.chord * rotor.lift_slope / (math.pi * rotor.radius)
    lock = rho * rotor.lift_slope * rotor.chord * rotor.radius**4 / rotor.flap_inertia  # F.8
    qo = q / omega
    h = 1.0 + 0.5 * mux * mux
    b1 = ((4.0 / 3.0) * (mux * rotor.precone + 0.75 * h * A1) - qo) / h  # 3.41
    return vt, mux, als, vr, thrust_hp / k, hforce_hp / k, kct, lock, qo, b1


def _start(mux, als, vr, t_k, kct, cos, sin, sqrt):
    """Closed-form start: a1 = 0 and the alpha = 0 Glauert inflow (D.21) shifted by -mu tan(alpha_S)."""
    mu = vr * cos(als)
    ct = -kct * t_k
    return 0.0 * mux, sqrt(0.5 * (sqrt(mu**4 + ct * ct) - mu * mu)) - vr * sin(als)


def _slope(r1_a, r1_L, r2h_a, r2h_L):
    """d r2 / d a1 along the Glauert solution (r1 = 0): ``r2_a - r2_L r1_a / r1_L``.

    The H-force equation has two roots in a1 (H is quadratic in a1 once theta0, B1 are eliminated); on the
    physical one the thrust follows the disc, a TPP tilted further back gives less forward H-force, so this
    slope is negative; on the other it is positive. Near zero thrust (a push-over) the two merge.
    """
    return r2h_a - r2h_L * r1_a / r1_L


def _other_root(a1, L, p, cos, sin, sqrt, delta=1e-4):
    """Estimate of the other root of the reduced H-force equation: ``a1 - 2 f'(a1) / f''`` (f quadratic in a1)."""
    r = _residuals(a1, L, p, cos, sin, sqrt)
    g1 = _slope(r[3], r[4], r[5], r[6])
    L2 = L - r[3] / r[4] * delta
    r2 = _residuals(a1 + delta, L2, p, cos, sin, sqrt)
    g2 = _slope(r2[3], r2[4], r2[5], r2[6])
    curv = (g2 - g1) / delta
    a1n = a1 - 2.0 * g1 / curv
    return a1n, L - r[3] / r[4] * (a1n - a1)


def _newton_vec(a1, L, p, rep, tol, max_iter, iters):
    for _ in range(max_iter + 1):
        r1, r2h, r2c, r1_a, r1_L, r2h_a, r2h_L, r2c_a, r2c_L, extra = _residuals(a1, L, p, np.cos, np.sin, np.sqrt)
        r2 = np.where(rep, r2c, r2h)
        res = np.maximum(np.abs(r1), np.abs(r2))
        done = res <= tol  # False for NaN
        if np.all(done | ~np.isfinite(res)):
            break
        j21 = np.where(rep, r2c_a, r2h_a)
        j22 = np.where(rep, r2c_L, r2h_L)
        det = r1_a * j22 - r1_L * j21
        da = np.clip((j22 * r1 - r1_L * r2) / det, -_MAX_DA1, _MAX_DA1)
        dl = np.clip((-j21 * r1 + r1_a * r2) / det, -_MAX_DL, _MAX_DL)
        step = ~done
        a1 = np.where(step, a1 - da, a1)
        L = np.where(step, L - dl, L)
        iters += step
    return a1, L, res, done, _slope(r1_a, r1_L, r2h_a, r2h_L), extra


# 83 lines, 28 of them its docstring (each argument with its units): one solve of eqs. (3.12)-(3.13),
# (3.40)-(3.41), (D.1), (D.12)-(D.18) with its checks.
def solve_rotor_force(rotor, rho, u, w, q, thrust_hp, hforce_hp, shaft_tilt, *, omega=None, A1=0.0,
                      theta0=None, B1=None, guess=None, tol: float = SOLVE_TOL,
                      max_iter: int = SOLVE_MAX_ITER) -> RotorSolution:
    """Quasi-steady rotor that delivers a given hub force, vectorized (analytic-Jacobian Newton, see module doc).

    Solves seed eqs. (3.12)-(3.13), (3.40)-(3.41), (D.1), (D.12)-(D.18) (as re-derived in docs/frames.md) for
    the flapping a1, b1, the inflow and the controls theta0, B1 that make the rotor deliver ``T_HP, H_HP`` at the
    current pitch rate q; or, where ``theta0`` and ``B1`` are finite (reported by the vehicle), the flapping
    of those controls with the thrust of the given force. Never raises: see ``converged``.

    Parameters
    ----------
    rotor : tablegen.aircraft.RotorSpec
    rho : array_like
        Air density [kg/m^3].
    u, w, q : array_like
        Air-relative CG velocity in body axes [m/s] and pitch rate [rad/s] (the hub moves with the CG, as in
        tablegen.dynamics).
    thrust_hp, hforce_hp : array_like
        Rotor force in shaft axes [N] (seed signs: T_HP positive down, H_HP positive forward).
    shaft_tilt : float
        theta_S [rad], positive tilted back.
    omega : array_like, optional
        Rotor speed [rad/s] (telemetry); the rotor's nominal speed by default.
    A1 : array_like
        Lateral cyclic [rad].
    theta0, B1 : array_like, optional
        Reported controls [rad]; NaN where not reported.
    guess : (a1, lambda_tpp), optional
        Starting point (e.g. the previous solution).
    """
    omega = rotor.omega if omega is None else omega
    arrs = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in
                                 (rho, omega, u, w, q, thrust_hp, hforce_hp, A1)))
    shape = arrs[0].shape
    rho, omega, u, w, q, t_hp, h_hp, A1 = (np.array(a, dtype=float).ravel() for a in arrs)
    n = rho.size
    if theta0 is None or B1 is None:
        th_rep = np.full(n, np.nan)
        b1_rep = np.full(n, np.nan)
    else:
        th_rep = np.broadcast_to(np.asarray(theta0, float), shape).ravel()
        b1_rep = np.broadcast_to(np.asarray(B1, float), shape).ravel()
    rep = np.isfinite(th_rep) & np.isfinite(b1_rep)
    with np.errstate(all="ignore"):
        vt, mux, als, vr, t_k, h_k, kct, lock, qo, b1 = _constants(
            rotor, rho, omega, u, w, shaft_tilt, t_hp, h_hp, q, A1, np.cos, np.sin, np.sqrt, np.arctan2, np.maximum)
        p = (mux, als, vr, t_k, h_k, kct, rotor.twist, rotor.precone, A1, qo, lock,
             rotor.drag_coefficient / rotor.lift_slope, b1, th_rep, b1_rep, rep)
        cold = np.ones(n, dtype=bool)
        if guess is None:
            a1, L = _start(mux, als, vr, t_k, kct, np.cos, np.sin, np.sqrt)
        else:
            a1 = np.array(np.broadcast_to(np.asarray(guess[0], float), shape), dtype=float).ravel()
            L = np.array(np.broadcast_to(np.asarray(guess[1], float), shape), dtype=float).ravel()
            bad = ~(np.isfinite(a1) & np.isfinite(L))
            cold = bad
            if np.any(bad):
                a0_, l0_ = _start(mux, als, vr, t_k, kct, np.cos, np.sin, np.sqrt)
                a1[bad], L[bad] = a0_[bad], l0_[bad]
        iters = np.zeros(n, dtype=np.int64)
        flipped = np.zeros(n, dtype=bool)
        a1, L, res, done, slope, extra = _newton_vec(a1, L, p, rep, tol, max_iter, iters)
        wrong = done & ~rep & (slope > 0) & cold
        if np.any(wrong):  # a cold start found the other root of the H-force equation: try the physical one
            a1n, Ln = _other_root(a1, L, p, np.cos, np.sin, np.sqrt)
            a1n, Ln = np.where(wrong, a1n, a1), np.where(wrong, Ln, L)
            b = _newton_vec(a1n, Ln, p, rep, tol, max_iter, iters)
            take = wrong & b[3] & (b[4] < 0)
            flipped = take
            a1, L, res, done, slope = (np.where(take, x, y) for x, y in zip(b[:5], (a1, L, res, done, slope),
                                                                             strict=True))
            extra = tuple(np.where(take, x, y) for x, y in zip(b[5], extra, strict=True))
        th, bb, lam, ct, alpha, mu = extra
        th = np.where(rep, th_rep, th)
        bb = np.where(rep, b1_rep, bb)
        # the working momentum state: positive induced inflow for a lifting rotor (as glauert_inflow)
        physical = (ct <= 0) | (L + mu * np.tan(alpha) >= -1e-12)
        converged = done & physical
        unique = rep | ((slope < 0) & ~flipped)  # two roots found, or on the other branch: ambiguous
        thrust = ct * rho * math.pi * rotor.radius**2 * vt * vt
    out = (th, bb, a1, b1, als, alpha, mu, mux, ct, thrust, L, lam, converged, unique, iters, res)
    return RotorSolution(*(np.reshape(x, shape) for x in out))


def solve_rotor_force_scalar(rotor, rho, u, w, q, thrust_hp, hforce_hp, shaft_tilt, *, omega=None, A1=0.0,
                             theta0=None, B1=None, guess=None, tol: float = SOLVE_TOL,
                             max_iter: int = SOLVE_MAX_ITER) -> RotorSolution:
    """One sample of :func:`solve_rotor_force` on Python floats (the live path; same equations and Jacobian).

    ``guess = (a1, lambda_tpp)`` of the previous sample makes it converge in 2-3 Newton steps. Never raises
    on bad numbers (NaN inputs give ``converged = False``).
    """
    omega = rotor.omega if omega is None else float(omega)
    rep = theta0 is not None and B1 is not None and math.isfinite(theta0) and math.isfinite(B1)
    th_rep = float(theta0) if rep else 0.0
    b1_rep = float(B1) if rep else 0.0
    cos, sin, sqrt = math.cos, math.sin, _sqrt
    try:
        vt, mux, als, vr, t_k, h_k, kct, lock, qo, b1 = _constants(
            rotor, float(rho), omega, float(u), float(w), shaft_tilt, float(thrust_hp), float(hforce_hp),
            float(q), float(A1), cos, sin, sqrt, _atan2, max)
    except (ZeroDivisionError, ValueError, OverflowError):
        nan = math.nan
        return RotorSolution(nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, False, False, 0, nan)
    p = (mux, als, vr, t_k, h_k, kct, rotor.twist, rotor.precone, float(A1), qo, lock,
         rotor.drag_coefficient / rotor.lift_slope, b1, th_rep, b1_rep, rep)
    cold = not (guess is not None and math.isfinite(guess[0]) and math.isfinite(guess[1]))
    if cold:
        a1, L = _start(mux, als, vr, t_k, kct, cos, sin, sqrt)
    else:
        a1, L = float(guess[0]), float(guess[1])
    a1, L, res, done, slope, it, extra = _newton_scalar(a1, L, p, rep, tol, max_iter)
    if cold and done and not rep and slope > 0:  # a cold start found the other root (see _slope)
        try:
            a1n, Ln = _other_root(a1, L, p, cos, sin, sqrt)
        except ZeroDivisionError:
            a1n, Ln = math.nan, math.nan
        if math.isfinite(a1n) and math.isfinite(Ln):
            b = _newton_scalar(a1n, Ln, p, rep, tol, max_iter)
            it += b[5]
            if b[3] and b[4] < 0:
                a1, L, res, done, slope, _, extra = b
                slope = math.nan  # two roots: the force does not determine the flapping uniquely
    th, bb, lam, ct, alpha, mu = extra
    if rep:
        th, bb = th_rep, b1_rep
    physical = ct <= 0 or L + mu * math.tan(alpha) >= -1e-12
    thrust = ct * float(rho) * math.pi * rotor.radius**2 * vt * vt
    return RotorSolution(th, bb, a1, b1, als, alpha, mu, mux, ct, thrust, L, lam, bool(done and physical),
                         bool(rep or slope < 0), it, res)


def _newton_scalar(a1, L, p, rep, tol, max_iter):
    done = False
    it = 0
    res = slope = math.nan
    extra = (math.nan,) * 6
    try:
        for it in range(max_iter + 1):
            r1, r2h, r2c, r1_a, r1_L, r2h_a, r2h_L, r2c_a, r2c_L, extra = _residuals(a1, L, p, math.cos, math.sin,
                                                                                     _sqrt)
            if rep:
                r2, j21, j22 = r2c, r2c_a, r2c_L
            else:
                r2, j21, j22 = r2h, r2h_a, r2h_L
            res = max(abs(r1), abs(r2))
            if res <= tol:
                done = True
                slope = r2h_a - r2h_L * r1_a / r1_L
                break
            if not math.isfinite(res) or it == max_iter:
                break
            det = r1_a * j22 - r1_L * j21
            da = (j22 * r1 - r1_L * r2) / det
            dl = (-j21 * r1 + r1_a * r2) / det
            a1 -= min(max(da, -_MAX_DA1), _MAX_DA1)
            L -= min(max(dl, -_MAX_DL), _MAX_DL)
    except (ZeroDivisionError, ValueError, OverflowError):
        done = False
    return a1, L, res, done, slope, it, extra


def _sqrt(x):
    return math.sqrt(x) if x >= 0 else math.nan


def _atan2(y, x):
    return math.atan2(y, x)


def shaft_force(force_x, force_z, shaft_tilt):
    """Rotor force in shaft axes (T_HP positive down, H_HP positive forward) from body axes [N].

    The inverse of :func:`tablegen.rotor.loads.rotor_force_body` (eq. A.6): ``T_HP = F_x sin(theta_S) + F_z
    cos(theta_S)``, ``H_HP = F_x cos(theta_S) - F_z sin(theta_S)``. Works on floats and arrays.
    """
    cs, ss = math.cos(shaft_tilt), math.sin(shaft_tilt)
    return force_x * ss + force_z * cs, force_x * cs - force_z * ss
