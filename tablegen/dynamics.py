"""Longitudinal flight dynamics of a helicopter with a two-bladed teetering rotor (seed §3.2.2.3).

The state vector of eq. (3.23), extended with the flight path:
``y = [u, w, q, theta_B, a1, b1, a1dot, b1dot, x_e, h]`` (body velocities [m/s], pitch rate [rad/s],
pitch attitude [rad], flapping [rad] and rates [rad/s], horizontal distance [m] and altitude [m]).

Right-hand side: eqs. (3.24)-(3.26) for the airframe (with the physical moment sign, see
:func:`tablegen.airframe.body_loads`), eq. (3.31) for the attitude, and one of three flapping models
(:mod:`tablegen.rotor.flapping`): second order (3.27-3.30), first order (3.32-3.35, re-derived) or
quasi-steady (3.36-3.41: a1, b1 algebraic, their entries in ``y`` are kept equal to the algebraic values).
The recorded ``a1dot, b1dot`` columns are the integrated states (second order), the first-order rates
(3.32-3.34), or the time derivative of the algebraic a1, b1 (quasi-steady).

The hub velocity seen by the rotor is the CG velocity (u, w): the seed's reduced kinematics (C.23-C.24)
drop the q x_H, q z_H terms of C.16-C.17 (about 0.26 m/s at 10 deg/s for the Bell 206B-3); the
time-integrated wake (tablegen.wake.maneuver) keeps them, as eq. (3.44) requires.
Uniform momentum inflow is solved at every evaluation (non-dynamic inflow, seed §3.2.1).

Integration: classical 4th-order Runge-Kutta with a fixed step (the seed uses an RK4 method, §3.2.2.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tablegen.airframe import body_loads
from tablegen.errors import ConvergenceError, InputRangeError
from tablegen.rotor.flapping import flapping_first_order, flapping_second_order
from tablegen.rotor.hub import hub_plane_velocity, rotor_state

FLAPPING_MODELS = ("second-order", "first-order", "quasi-steady")
STATE_NAMES = ("u", "w", "q", "theta_b", "a1", "b1", "a1dot", "b1dot", "x", "h")


@dataclass
class Controls:
    """Control time histories: callables of time [s] returning radians (eq. 3.23: theta0, A1, B1)."""

    theta0: object
    B1: object
    A1: object = None

    def at(self, t):
        a1c = 0.0 if self.A1 is None else self.A1(t)
        return self.theta0(t), a1c, self.B1(t)


def derivatives(aircraft, rho, t, y, controls: Controls, flapping: str, cache: dict | None = None):
    """Time derivative of the state, eqs. (3.24)-(3.31) with the chosen flapping model.

    Returns ``(ydot, rotor_state)``; the rotor state carries the solved inflow, thrust and C_T.
    """
    u, w, q, theta_b, a1, b1, a1d, b1d, _, _ = y
    r, af = aircraft.rotor, aircraft.airframe
    theta0, A1, B1 = controls.at(t)
    gamma = r.lock_number(rho)
    guess = None if cache is None else cache.get("lam")
    mu_x = hub_plane_velocity(u, w, af.shaft_tilt)[0] / r.tip_speed  # 3.14

    if flapping == "second-order":
        flap = (a1, b1, a1d, b1d)
    elif flapping == "first-order":
        def flap(lam):
            ad, bd = flapping_first_order(a1, b1, mu_x, lam, theta0, A1, B1, r.twist, r.precone, q, gamma, r.omega)
            return a1, b1, ad, bd
    elif flapping == "quasi-steady":
        flap = None
    else:
        raise InputRangeError(f"flapping: {flapping!r} is not one of {FLAPPING_MODELS}")
    st = rotor_state(r, rho, u, w, q, theta0, A1, B1, af.shaft_tilt, flapping=flap, lambda_guess=guess)
    if cache is not None:
        cache["lam"] = st.lambda_hp
    fx, fz, m = body_loads(af, rho, u, w, theta_b, st.thrust_hp, st.hforce_hp)
    udot = fx / af.mass - q * w  # 3.24
    wdot = fz / af.mass + q * u  # 3.25
    qdot = m / af.pitch_inertia  # 3.26
    if flapping == "second-order":
        add, bdd = flapping_second_order(a1, b1, a1d, b1d, st.mu_x, st.lambda_hp, theta0, A1, B1, r.twist,
                                         r.precone, q, gamma, r.omega)
        flap_rates = (a1d, b1d, add, bdd)
    elif flapping == "first-order":
        ad, bd = flapping_first_order(a1, b1, st.mu_x, st.lambda_hp, theta0, A1, B1, r.twist, r.precone, q,
                                      gamma, r.omega)
        flap_rates = (ad, bd, 0.0, 0.0)
    else:
        flap_rates = (0.0, 0.0, 0.0, 0.0)
    # flight path in the vertical plane: velocity in inertial axes from the attitude
    ct_, st_ = math.cos(theta_b), math.sin(theta_b)
    xdot = u * ct_ + w * st_
    hdot = u * st_ - w * ct_
    ydot = np.array([udot, wdot, qdot, q, *flap_rates, xdot, hdot], dtype=float)
    return ydot, st


@dataclass
class Simulation:
    """Time history of a simulation: arrays over time (SI, radians)."""

    t: np.ndarray
    y: np.ndarray  # (n, 10) state, see STATE_NAMES
    theta0: np.ndarray
    A1: np.ndarray
    B1: np.ndarray
    a1: np.ndarray
    b1: np.ndarray
    alpha_tpp: np.ndarray
    ct: np.ndarray
    mu: np.ndarray
    lambda_tpp: np.ndarray
    flapping: str

    def column(self, name: str) -> np.ndarray:
        return self.y[:, STATE_NAMES.index(name)]

    @property
    def airspeed(self) -> np.ndarray:
        return np.hypot(self.column("u"), self.column("w"))

    @property
    def flight_path(self) -> np.ndarray:
        """Flight-path angle [rad], positive climb."""
        u, w, th = self.column("u"), self.column("w"), self.column("theta_b")
        return th - np.arctan2(w, u)


def initial_state(trim_result, altitude=0.0):
    """State vector of a trimmed condition (eq. 3.23), with flapping at its trim values."""
    return np.array([trim_result.u, trim_result.w, 0.0, trim_result.pitch, trim_result.a1, trim_result.b1,
                     0.0, 0.0, 0.0, altitude], dtype=float)


def simulate(aircraft, rho, y0, controls: Controls, duration, *, flapping="second-order", dt=0.005) -> Simulation:
    """Integrate the longitudinal dynamics, seed eqs. (3.22)-(3.41), with RK4 at a fixed step (§3.2.2.3).

    Parameters
    ----------
    aircraft : tablegen.aircraft.Aircraft
    rho : float
        Air density [kg/m^3] (constant over the manoeuvre).
    y0 : array_like
        Initial state (see :func:`initial_state`).
    controls : Controls
        Control time histories [rad].
    duration : float
        Simulated time [s].
    flapping : {"second-order", "first-order", "quasi-steady"}
    dt : float
        Time step [s]; the default (5 ms, about 31 steps per rotor revolution of the Bell 206B-3) keeps
        RK4 well inside its stability limit for the flapping modes (|lambda| dt < 0.5).
    """
    if flapping not in FLAPPING_MODELS:
        raise InputRangeError(f"flapping: {flapping!r} is not one of {', '.join(FLAPPING_MODELS)}")
    if not (duration > 0 and math.isfinite(duration) and duration <= 600):
        raise InputRangeError(f"duration: {duration} s must be in (0, 600]")
    if not (0 < dt <= 0.02):
        raise InputRangeError(f"dt: {dt} s must be in (0, 0.02] to resolve the flapping dynamics")
    n = round(duration / dt)
    t = np.arange(n + 1) * dt
    y = np.empty((n + 1, len(STATE_NAMES)))
    y[0] = np.asarray(y0, dtype=float)
    rec = {k: np.empty(n + 1) for k in ("theta0", "A1", "B1", "a1", "b1", "alpha_tpp", "ct", "mu", "lambda_tpp")}
    cache: dict = {}
    qs = flapping == "quasi-steady"

    def f(ti, yi):
        try:
            return derivatives(aircraft, rho, ti, yi, controls, flapping, cache)
        except ConvergenceError as exc:
            raise ConvergenceError(f"simulation stopped at t = {ti:.3f} s: {exc}") from None

    for i in range(n + 1):
        k1, st = f(t[i], y[i])
        th0, a1c, b1c = controls.at(t[i])
        a1v = float(st.a1) if qs else y[i, 4]
        b1v = float(st.b1) if qs else y[i, 5]
        if qs:
            y[i, 4], y[i, 5] = a1v, b1v
        elif flapping == "first-order":
            y[i, 6], y[i, 7] = k1[4], k1[5]  # record the first-order flapping rates (3.32-3.34)
        for key, val in (("theta0", th0), ("A1", a1c), ("B1", b1c), ("a1", a1v), ("b1", b1v),
                         ("alpha_tpp", st.alpha_tpp), ("ct", st.ct), ("mu", st.mu), ("lambda_tpp", st.lambda_tpp)):
            rec[key][i] = float(val)
        if i == n:
            break
        h = dt
        k2, _ = f(t[i] + h / 2, y[i] + h / 2 * k1)
        k3, _ = f(t[i] + h / 2, y[i] + h / 2 * k2)
        k4, _ = f(t[i] + h, y[i] + h * k3)
        y[i + 1] = y[i] + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if not np.all(np.isfinite(y[i + 1])):
            raise InputRangeError(f"simulation diverged at t = {t[i + 1]:.3f} s (non-finite state); "
                                  "check the manoeuvre's control inputs")
    if qs and n > 1:
        # quasi-steady flapping is algebraic; record its rates as the time derivative of a1, b1
        y[:, 6] = np.gradient(y[:, 4], t)
        y[:, 7] = np.gradient(y[:, 5], t)
    return Simulation(t, y, flapping=flapping, **rec)


def fly_maneuver(aircraft, maneuver, rho, flapping="second-order", dt=0.005):
    """Trim at a manoeuvre file's entry condition and fly its control offsets (``tablegen simulate``).

    Parameters
    ----------
    aircraft : tablegen.aircraft.Aircraft
        Before the manoeuvre's changes (they are applied here).
    maneuver : tablegen.maneuver.Maneuver
    rho : float
        Air density [kg/m^3].
    flapping : {"second-order", "first-order", "quasi-steady"}
    dt : float
        Simulation step [s].

    Returns
    -------
    aircraft, trim_result, simulation
    """
    from tablegen.trim import trim

    aircraft = maneuver.apply(aircraft)
    tr = trim(aircraft, maneuver.airspeed, maneuver.flight_path, rho)
    off = {k: maneuver.offset(k) for k in ("collective", "long_cyclic", "lat_cyclic")}
    controls = Controls(
        theta0=lambda t: tr.theta0 + off["collective"](t),
        B1=lambda t: tr.B1 + off["long_cyclic"](t),
        A1=lambda t: tr.A1 + off["lat_cyclic"](t),
    )
    sim = simulate(aircraft, rho, initial_state(tr, maneuver.altitude), controls, maneuver.duration,
                   flapping=flapping, dt=dt)
    return aircraft, tr, sim
