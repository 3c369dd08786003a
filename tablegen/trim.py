"""Trim of the longitudinal model for a given airspeed and flight-path angle (seed §3.5).

Steady flight, q = 0, lateral cyclic A1 = 0 (seed §3.5), quasi-steady flapping: find the pitch
attitude theta_B, the collective theta0 and the longitudinal cyclic B1 that make the forces X, Z and
the moment M of eqs. (3.8)-(3.10) vanish, with the rotor loads (3.12)-(3.13), the trim flapping
(3.66)-(3.67 = 3.40-3.41 with q = 0) and the momentum inflow (D.14) solved together
(:func:`tablegen.rotor.hub.rotor_state`).

The seed writes the same balance in the closed forms (3.61)-(3.65). Those are not used directly because
their OCR text is inconsistent with the body equations (the moment sign of 3.61 and the force
directions of 3.62-3.63 disagree with 3.8-3.10); solving the body equations themselves guarantees that
a trimmed state is an exact equilibrium of the dynamics (:mod:`tablegen.dynamics`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import root

from tablegen.airframe import body_loads
from tablegen.atmosphere import G0
from tablegen.errors import ConvergenceError, InputRangeError, TrimError
from tablegen.rotor.hub import rotor_state
from tablegen.rotor.loads import load_scale, rotor_torque
from tablegen.rotor.tpp import tpp_condition
from tablegen.units import KT

#: Residual tolerance of the trim equations, relative to the weight (forces) and to W R (moment).
TRIM_TOL = 1e-10


@dataclass(frozen=True)
class TrimResult:
    """A trimmed flight condition (SI units, radians).

    airspeed [m/s], flight_path [rad] (positive climb), rho [kg/m^3]; pitch theta_B [rad]; controls
    theta0, A1, B1 [rad]; flapping a1, b1 [rad]; mu (TPP, D.12) and mu_x (hub plane, 3.14) [-];
    alpha_tpp [rad]; ct [-]; lambda_tpp, lambda_hp [-]; thrust (magnitude, normal to the TPP) [N];
    hforce H_HP [N]; torque [N m]; power [W]; u, w [m/s].
    """

    airspeed: float
    flight_path: float
    rho: float
    pitch: float
    theta0: float
    A1: float
    B1: float
    a1: float
    b1: float
    mu: float
    mu_x: float
    alpha_tpp: float
    ct: float
    lambda_tpp: float
    lambda_hp: float
    thrust: float
    hforce: float
    torque: float
    power: float
    u: float
    w: float
    aircraft: object = None

    def tpp_condition(self):
        """The rotor-alone table point (docs/architecture.md §2) of this trim."""
        return tpp_condition(self.aircraft, self.mu, self.alpha_tpp, self.ct, self.rho)

    def to_json(self) -> dict:
        """Public JSON record (degrees and knots at this edge; keys are a stable interface)."""
        return {
            "airspeed_kt": self.airspeed / KT,
            "flight_path_deg": math.degrees(self.flight_path),
            "rho_kg_m3": self.rho,
            "mu": self.mu,
            "mu_hub": self.mu_x,
            "ct": self.ct,
            "alpha_tpp_deg": math.degrees(self.alpha_tpp),
            "collective_deg": math.degrees(self.theta0),
            "lat_cyclic_deg": math.degrees(self.A1),
            "long_cyclic_deg": math.degrees(self.B1),
            "a1_deg": math.degrees(self.a1),
            "b1_deg": math.degrees(self.b1),
            "pitch_deg": math.degrees(self.pitch),
            "inflow_tpp": self.lambda_tpp,
            "inflow_hub": self.lambda_hp,
            "thrust_n": self.thrust,
            "hforce_n": self.hforce,
            "torque_nm": self.torque,
            "power_kw": self.power / 1000.0,
        }


def _rotor(aircraft, rho, v, gam, x, guess=None):
    theta_b, theta0, b1c = x
    u = v * math.cos(theta_b - gam)
    w = v * math.sin(theta_b - gam)
    st = rotor_state(aircraft.rotor, rho, u, w, 0.0, theta0, 0.0, b1c, aircraft.airframe.shaft_tilt,
                     lambda_guess=guess)
    return u, w, st


# 83 lines, 23 of them its docstring (each argument with its units): one solve of X = Z = M = 0 (eqs. 3.8-3.10)
# from several starts, with its checks.
def trim(aircraft, airspeed, flight_path=0.0, rho=1.225, *, guess=None) -> TrimResult:
    """Trim for airspeed [m/s] and flight-path angle [rad] (positive climb, negative descent), seed §3.5.

    Solves X = Z = M = 0 of eqs. (3.8)-(3.10) (q = 0) for (theta_B, theta0, B1) with the rotor loads
    (3.12)-(3.13), quasi-steady flapping (3.66)-(3.67) and Glauert inflow (D.14); see the module docstring
    for why the closed forms (3.61)-(3.65) are not used.

    Parameters
    ----------
    aircraft : tablegen.aircraft.Aircraft
    airspeed : float
        True airspeed [m/s], 0 < V (hover is approached, not reached: V >= 1 m/s).
    flight_path : float
        Flight-path angle [rad], between -30 and +30 deg.
    rho : float
        Air density [kg/m^3].
    guess : TrimResult, optional
        Starting point (e.g. the neighbouring point of a sweep).

    Raises
    ------
    TrimError
        When the equations have no converged solution; the message names the condition.
    """
    v, gam = float(airspeed), float(flight_path)
    if not math.isfinite(v) or v < 1.0 or v > 0.45 * aircraft.rotor.tip_speed:
        raise InputRangeError(
            f"airspeed: {v / KT:.4g} kt is outside 2 kt to {0.45 * aircraft.rotor.tip_speed / KT:.0f} kt "
            f"(advance ratio up to 0.45, the model's validity limit; seed §3.2.1)"
        )
    if not math.isfinite(gam) or abs(gam) > math.radians(30.0):
        raise InputRangeError(f"flight_path: {math.degrees(gam):.4g} deg is outside -30..+30 deg")
    if not (math.isfinite(rho) and 0.05 < rho < 2.0):
        raise InputRangeError(f"rho: {rho} kg/m^3 is outside 0.05..2.0")
    af = aircraft.airframe
    weight = af.mass * G0
    r = aircraft.rotor
    lam_cache = {"lam": None}

    def residual(x):
        try:
            u, w, st = _rotor(aircraft, rho, v, gam, x, lam_cache["lam"])
        except (ConvergenceError, InputRangeError):  # the solver strayed outside the model's range
            return np.full(3, 1e3)
        lam_cache["lam"] = st.lambda_hp
        fx, fz, m = body_loads(af, rho, u, w, x[0], st.thrust_hp, st.hforce_hp)
        return np.array([fx / weight, fz / weight, m / (weight * r.radius)])

    starts = []
    if guess is not None:
        starts.append(np.array([guess.pitch, guess.theta0, guess.B1]))
    mu_est = v / r.tip_speed
    starts += [np.array([0.0, 0.25, 0.2 * mu_est]), np.array([-0.05, 0.2, 0.4 * mu_est]),
               np.array([0.05, 0.3, 0.0])]
    best = None
    for x0 in starts:
        lam_cache["lam"] = None
        sol = root(residual, x0, method="hybr", options={"xtol": 1e-13, "maxfev": 400})
        res = np.max(np.abs(residual(sol.x)))
        if best is None or res < best[1]:
            best = (sol.x, res)
        if res <= TRIM_TOL:
            break
    x, res = best
    if res > TRIM_TOL or abs(x[0]) > math.radians(45) or not 0.0 < x[1] < math.radians(40):
        raise TrimError(
            f"no trim at {v / KT:.4g} kt, flight path {math.degrees(gam):+.4g} deg, rho {rho:.4g} kg/m^3: "
            f"the force/moment residual stays at {res:.2e} (tolerance {TRIM_TOL:.0e}) with pitch "
            f"{math.degrees(x[0]):.3g} deg, collective {math.degrees(x[1]):.3g} deg; the condition is "
            "probably beyond the aircraft's power or control range"
        )
    u, w, st = _rotor(aircraft, rho, v, gam, x)
    scale = load_scale(rho, r.chord, r.lift_slope, r.radius, r.omega, r.n_blades)
    torque = rotor_torque(scale, r.radius, st.mu_x, st.lambda_hp, x[1], 0.0, x[2], r.twist, r.precone,
                          st.a1, st.b1, 0.0, 0.0, 0.0, r.omega, r.drag_coefficient / r.lift_slope)
    fl = lambda a: float(np.asarray(a))  # noqa: E731
    return TrimResult(
        airspeed=v, flight_path=gam, rho=float(rho), pitch=fl(x[0]), theta0=fl(x[1]), A1=0.0, B1=fl(x[2]),
        a1=fl(st.a1), b1=fl(st.b1), mu=fl(st.mu), mu_x=fl(st.mu_x), alpha_tpp=fl(st.alpha_tpp), ct=fl(st.ct),
        lambda_tpp=fl(st.lambda_tpp), lambda_hp=fl(st.lambda_hp), thrust=fl(st.ct) * rho * r.disc_area * r.tip_speed**2,
        hforce=fl(st.hforce_hp), torque=fl(torque), power=fl(torque) * r.omega, u=fl(u), w=fl(w),
        aircraft=aircraft,
    )


def trim_sweep(aircraft, airspeeds, flight_paths, rho=1.225) -> list[TrimResult]:
    """Trim over a list of airspeeds [m/s] x flight-path angles [rad], continuing from neighbours."""
    out = []
    for g in np.atleast_1d(flight_paths):
        prev = None
        for v in np.atleast_1d(airspeeds):
            prev = trim(aircraft, float(v), float(g), rho, guess=prev)
            out.append(prev)
    return out


__all__ = ["KT", "TrimResult", "trim", "trim_sweep"]
