"""The online quasi-steady rotor mapping: state -> table point (docs/architecture.md §4, docs/service.md).

Per sample, one plain function per step:

1. **rotor force** (seed eq. 3.11 with 3.8-3.9): the accelerometer measures the specific force
   ``f = (F_rotor + F_drag) / m`` (the non-gravitational force per unit mass, body axes, z down), and the
   fuselage drag ``D = 1/2 rho V^2 f_e`` acts along the free stream, ``F_drag = -D (u, w) / V``; so
   ``F_rotor = m f + D (u, w) / V``. Gravity does not enter: an accelerometer does not feel it.
2. **controls** theta0, B1: reported by the vehicle where it has them (NaN elsewhere), otherwise solved from the
   quasi-steady rotor (3.12-3.13, 3.40-3.41, D.14) so that it delivers that force at the current pitch rate;
3. **quasi-steady flapping** a1, b1 (3.40-3.41);
4. **TPP attitude**: alpha_TPP = alpha_S + a1 (D.17), the TPP tilted back by ``theta_S + a1`` from the body;
5. **table point**: mu = V cos(alpha_TPP) / (Omega R) (D.12), C_T = T / (rho A (Omega R)^2) with T the thrust
   along the TPP normal (D.1, D.13).

Steps 2-5 are one Newton problem with an analytic Jacobian, :mod:`tablegen.rotor.inverse` (it documents the
derivation). :func:`map_states` is vectorized over a whole log (replay), :func:`map_sample` is the scalar fast
path for one live sample, warm-started from the previous one.

Neither raises on data: a state the full-size model cannot represent (a small quadcopter's thrust, mu > 0.45,
NaN inputs, a force the rotor cannot deliver) returns the values computed with per-sample flags
``converged`` and ``outside_model`` (and the reasons, bits of ``outside_reason``); nothing is clamped here.
The table lookup clamps to its grid and flags "outside envelope" separately (tablegen.table).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tablegen.airframe import fuselage_drag
from tablegen.rotor.inverse import shaft_force, solve_rotor_force, solve_rotor_force_scalar
from tablegen.rotor.tpp import ALPHA_MAX, CT_MAX, MU_MAX

#: ``outside_reason`` bits.
NONFINITE_INPUT = 1  # an input of the sample is NaN or infinite
NOT_CONVERGED = 2  # the rotor equations have no converged solution (a force the rotor cannot deliver)
MU_RANGE = 4  # mu > MU_MAX (0.45, seed §3.2.1) or no forward speed in the hub plane (mu_x <= 0)
ALPHA_RANGE = 8  # |alpha_TPP| > 30 deg (tablegen.rotor.tpp.ALPHA_MAX)
CT_RANGE = 16  # C_T <= 0 or C_T > CT_MAX
CONTROL_RANGE = 32  # collective outside 0..40 deg or |B1| > 20 deg (beyond a full-size rotor's controls)
AMBIGUOUS = 64  # near zero thrust: the force does not determine the flapping uniquely (tablegen.rotor.inverse)
REASONS = {NONFINITE_INPUT: "non-finite input", NOT_CONVERGED: "not converged", MU_RANGE: "mu out of range",
           ALPHA_RANGE: "alpha_TPP out of range", CT_RANGE: "C_T out of range",
           CONTROL_RANGE: "controls out of range", AMBIGUOUS: "flapping not determined by the force"}
THETA0_RANGE = (0.0, math.radians(40.0))
B1_MAX = math.radians(20.0)


@dataclass(frozen=True)
class QsamModel:
    """What the mapping needs of the aircraft (SI): the rotor, the mass, the fuselage drag area, the shaft tilt."""

    rotor: object
    mass: float
    flat_plate_area: float
    shaft_tilt: float

    @classmethod
    def from_aircraft(cls, aircraft, mass: float | None = None) -> QsamModel:
        """From a :class:`tablegen.aircraft.Aircraft`; ``mass`` [kg] overrides the file's gross mass."""
        af = aircraft.airframe
        return cls(aircraft.rotor, float(af.mass if mass is None else mass), float(af.flat_plate_area),
                   float(af.shaft_tilt))


@dataclass(frozen=True)
class TablePoint:
    """Result of the mapping (arrays from :func:`map_states`, floats from :func:`map_sample`). SI, radians.

    mu, alpha_tpp, ct: the table point; lambda_tpp, lambda_hp: inflow ratios (positive down); theta0, B1:
    controls (reported or solved); a1, b1: quasi-steady flapping; tpp_tilt: TPP tilt back from the body
    waterline, theta_S + a1; mu_x: hub-plane advance ratio; thrust [N] along the TPP normal; force_x, force_z:
    rotor force in body axes [N]; converged; outside_model; outside_reason (bits, see ``REASONS``);
    iterations (Newton steps).
    """

    mu: object
    alpha_tpp: object
    ct: object
    lambda_tpp: object
    lambda_hp: object
    theta0: object
    B1: object
    a1: object
    b1: object
    tpp_tilt: object
    mu_x: object
    thrust: object
    force_x: object
    force_z: object
    converged: object
    outside_model: object
    outside_reason: object
    iterations: object

    @property
    def guess(self):
        """Warm start for the next sample: (a1, lambda_TPP)."""
        return self.a1, self.lambda_tpp


def rotor_force(model: QsamModel, rho, u, w, fx, fz):
    """Rotor force at the hub in body axes [N] from the measured specific force, seed eq. (3.11) in (3.8)-(3.9).

    ``F_rotor = m f + D (u, w) / V`` with the fuselage drag ``D = 1/2 rho V^2 f_e`` (eq. 3.11,
    :func:`tablegen.airframe.fuselage_drag`) along the free stream (u, w: air-relative body velocity [m/s]);
    ``fx, fz`` [m/s^2]: specific force (accelerometer), body axes, z down. ``D (u, w)/V = 1/2 rho f_e V (u, w)``
    needs no division, so V = 0 is harmless. Works on floats and arrays.
    """
    half = fuselage_drag(rho, 1.0, model.flat_plate_area)  # D / V^2 = 1/2 rho f_e, eq. (3.11)
    if not isinstance(half, np.ndarray) or half.ndim == 0:
        half = float(half)
    v = (u * u + w * w) ** 0.5
    return model.mass * fx + half * v * u, model.mass * fz + half * v * w


def _reasons_array(nonfinite, sol):
    r = np.where(nonfinite, NONFINITE_INPUT, 0)
    r |= np.where(sol.converged, 0, NOT_CONVERGED)
    with np.errstate(invalid="ignore"):
        r |= np.where((sol.mu > MU_MAX) | ~(sol.mu_x > 0), MU_RANGE, 0)
        r |= np.where(~(np.abs(sol.alpha_tpp) <= ALPHA_MAX), ALPHA_RANGE, 0)
        r |= np.where(~((sol.ct > 0) & (sol.ct <= CT_MAX)), CT_RANGE, 0)
        ctl = ~((sol.theta0 >= THETA0_RANGE[0]) & (sol.theta0 <= THETA0_RANGE[1]) & (np.abs(sol.B1) <= B1_MAX))
    r |= np.where(ctl, CONTROL_RANGE, 0)
    r |= np.where(sol.unique, 0, AMBIGUOUS)
    # a non-finite input: only that (as map_sample): the ranges of a result that was never computed say nothing
    return np.where(nonfinite, NONFINITE_INPUT | NOT_CONVERGED, r).astype(np.int64)


def map_states(model: QsamModel, *, rho, u, w, q, fx, fz, omega=None, theta0=None, B1=None, A1=0.0,
               guess=None, continuity: bool = True) -> TablePoint:
    """Map a series of states to table points (vectorized; docs/architecture.md §4, steps 1-5).

    Parameters
    ----------
    model : QsamModel
    rho : array_like
        Air density [kg/m^3].
    u, w : array_like
        Air-relative velocity of the CG in body axes [m/s].
    q : array_like
        Pitch rate [rad/s], positive nose up.
    fx, fz : array_like
        Specific force (accelerometer) in body axes [m/s^2], z down (about (g sin theta, -g cos theta) in
        steady flight).
    omega : array_like, optional
        Rotor speed [rad/s]; the rotor's nominal speed where not given (NaN samples use it too).
    theta0, B1 : array_like, optional
        Reported collective and longitudinal cyclic [rad], NaN where not reported.
    A1 : array_like
        Lateral cyclic [rad] (0: longitudinal flight).
    guess : (a1, lambda_tpp), optional
        Starting point, e.g. ``previous.guess`` of the preceding batch.
    continuity : bool
        For a 1-D time series: samples flagged ``AMBIGUOUS`` (two roots, near zero thrust) are re-solved
        warm-started from the preceding sample, as the live path would (they stay flagged).

    Returns
    -------
    TablePoint
        Arrays of the broadcast input shape; never raises on the values (see the flags).
    """
    arrs = [np.asarray(x, dtype=float) for x in (rho, u, w, q, fx, fz)]
    if omega is not None:
        om = np.asarray(omega, dtype=float)
        om = np.where(np.isfinite(om) & (om > 0), om, model.rotor.omega)
    else:
        om = np.asarray(model.rotor.omega)
    rho, u, w, q, fx, fz = np.broadcast_arrays(*arrs, om)[:6]
    nonfinite = ~(np.isfinite(rho) & np.isfinite(u) & np.isfinite(w) & np.isfinite(q) & np.isfinite(fx)
                  & np.isfinite(fz))
    with np.errstate(all="ignore"):
        f_x, f_z = rotor_force(model, rho, u, w, fx, fz)
        t_hp, h_hp = shaft_force(f_x, f_z, model.shaft_tilt)
    sol = solve_rotor_force(model.rotor, rho, u, w, q, t_hp, h_hp, model.shaft_tilt, omega=om, A1=A1,
                            theta0=theta0, B1=B1, guess=guess)
    reason = _reasons_array(nonfinite, sol)
    out = TablePoint(sol.mu, sol.alpha_tpp, sol.ct, sol.lambda_tpp, sol.lambda_hp, sol.theta0, sol.B1, sol.a1,
                      sol.b1, model.shaft_tilt + sol.a1, sol.mu_x, sol.thrust, f_x, f_z, sol.converged,
                      reason != 0, reason, sol.iterations)
    if continuity and out.mu.ndim == 1:
        out = _follow_ambiguous(model, out, rho, u, w, q, fx, fz, om, theta0, B1, A1)
    return out


def _follow_ambiguous(model, out, rho, u, w, q, fx, fz, om, theta0, B1, A1):
    """Re-solve the ambiguous samples of a time series warm-started from the preceding sample, as the live
    path does (:func:`map_sample`), so that a replay follows the same root by continuity; the flag stays."""
    amb = np.nonzero((out.outside_reason & AMBIGUOUS) != 0)[0]
    amb = amb[amb > 0]
    if amb.size == 0:
        return out
    cols = {k: np.array(getattr(out, k), copy=True) for k in TablePoint.__dataclass_fields__}
    th_b = [np.broadcast_to(np.asarray(x, float), out.mu.shape) if x is not None else None for x in (theta0, B1)]
    a1c = np.broadcast_to(np.asarray(A1, float), out.mu.shape)
    omc = np.broadcast_to(om, out.mu.shape)
    for i in amb:
        prev = TablePoint(**{k: v[i - 1] for k, v in cols.items()})
        one = map_sample(model, rho=rho[i], u=u[i], w=w[i], q=q[i], fx=fx[i], fz=fz[i], omega=omc[i],
                         theta0=None if th_b[0] is None else th_b[0][i], B1=None if th_b[1] is None else th_b[1][i],
                         A1=a1c[i], previous=prev)
        for k in cols:
            cols[k][i] = getattr(one, k)
        cols["outside_reason"][i] |= AMBIGUOUS
        cols["outside_model"][i] = True
    return TablePoint(**cols)


def _finite(*xs) -> bool:
    return all(math.isfinite(x) for x in xs)


def map_sample(model: QsamModel, *, rho, u, w, q, fx, fz, omega=None, theta0=None, B1=None, A1=0.0,
               previous: TablePoint | None = None) -> TablePoint:
    """One live sample of :func:`map_states` on Python floats, warm-started from ``previous`` (the last result).

    Same equations, Jacobian and flags; no numpy in the loop (about 100 times faster per sample than
    :func:`tablegen.rotor.hub.controls_for_rotor_force`, bench/bench_qsam.py).
    """
    rho, u, w, q, fx, fz = float(rho), float(u), float(w), float(q), float(fx), float(fz)
    om = model.rotor.omega if omega is None or not (math.isfinite(omega) and omega > 0) else float(omega)
    nonfinite = not _finite(rho, u, w, q, fx, fz)
    f_x, f_z = rotor_force(model, rho, u, w, fx, fz) if not nonfinite else (math.nan, math.nan)
    t_hp, h_hp = shaft_force(f_x, f_z, model.shaft_tilt)
    guess = None
    if previous is not None and _finite(previous.a1, previous.lambda_tpp):
        guess = (previous.a1, previous.lambda_tpp)
    if nonfinite:
        nan = math.nan
        return TablePoint(nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, f_x, f_z, False, True,
                          NONFINITE_INPUT | NOT_CONVERGED, 0)
    s = solve_rotor_force_scalar(model.rotor, rho, u, w, q, t_hp, h_hp, model.shaft_tilt, omega=om, A1=A1,
                                 theta0=theta0, B1=B1, guess=guess)
    r = 0 if s.converged else NOT_CONVERGED
    if not (s.mu <= MU_MAX and s.mu_x > 0):
        r |= MU_RANGE
    if not abs(s.alpha_tpp) <= ALPHA_MAX:
        r |= ALPHA_RANGE
    if not 0 < s.ct <= CT_MAX:
        r |= CT_RANGE
    if not (THETA0_RANGE[0] <= s.theta0 <= THETA0_RANGE[1] and abs(s.B1) <= B1_MAX):
        r |= CONTROL_RANGE
    if not s.unique:
        r |= AMBIGUOUS
    return TablePoint(s.mu, s.alpha_tpp, s.ct, s.lambda_tpp, s.lambda_hp, s.theta0, s.B1, s.a1, s.b1,
                      model.shaft_tilt + s.a1, s.mu_x, s.thrust, f_x, f_z, s.converged, r != 0, r, s.iterations)


def describe_reasons(reason: int) -> str:
    """Human-readable list of the ``outside_reason`` bits, e.g. ``"mu out of range, C_T out of range"``."""
    return ", ".join(text for bit, text in REASONS.items() if int(reason) & bit) or "inside the model"
