"""Analytic references for the Formulation 1A kernel (issue 3 acceptance: analytic references).

Point monopoles and dipoles, stationary, in rectilinear motion and on a rotating arm, are compared with
closed-form solutions or with a direct, observer-time-dominant retarded-time solution of Formulation 1
(p = ∂/∂t [...]_ret with the time derivative taken numerically), which shares no code with the 1A
kernel. Farassat, NASA/TM-2007-214853, eqs. (24), (30) (Formulation 1) and (41), (47) (Formulation 1A).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from tablegen.acoustics.fwh import HAVE_NUMBA, radiate
from tablegen.acoustics.observers import fixed_observers

C = 340.0
BACKENDS = ["numpy"] + (["numba"] if HAVE_NUMBA else [])


def _arm(omega, radius, tau):
    """Point on a rotating arm in the z = 0 plane: position, velocity, acceleration (n_tau, 3)."""
    ph = omega * tau
    y = radius * np.stack([np.cos(ph), np.sin(ph), 0 * ph], -1)
    v = radius * omega * np.stack([-np.sin(ph), np.cos(ph), 0 * ph], -1)
    a = -(omega**2) * y
    return y, v, a


def _retarded(x, t, pos, lo_span):
    """Emission time τ with t − τ − |x − y(τ)|/c = 0 (observer-time dominant, brentq)."""

    def g(tau):
        return t - tau - np.linalg.norm(x - pos(tau)) / C

    return brentq(g, t - lo_span, t, xtol=1e-15, rtol=1e-15, maxiter=200)


def _d_dt(fun, t, h):
    """4th-order central difference."""
    return (8 * (fun(t + h) - fun(t - h)) - (fun(t + 2 * h) - fun(t - 2 * h))) / (12 * h)


def test_stationary_monopole_is_qdot_over_4_pi_r():
    """A fixed monopole of strength q(τ) gives p = q̇(t − r/c) / (4π r) (acoustic 1/(4π r) Green's function)."""
    omega = 2 * np.pi * 10.0
    period = 2 * np.pi / omega
    n = 256
    tau = np.arange(n) * period / n
    y = np.zeros((1, n, 3))
    q = 0.3 * np.sin(omega * tau)[None]
    qd = 0.3 * omega * np.cos(omega * tau)[None]
    obs = fixed_observers([[50.0, 0, 0], [0, 200.0, 0], [0, 0, -800.0]])
    r = np.linalg.norm(obs.position, axis=1)
    for backend in BACKENDS:
        p, _ = radiate(tau, y, y * 0, y * 0, obs, C, q=q, q_dot=qd, period=period, dt=period / n, n_t=n,
                       backend=backend)  # fmt: skip
        t = np.arange(n) * period / n
        exact = 0.3 * omega * np.cos(omega * (t[None] - r[:, None] / C)) / (4 * np.pi * r[:, None])
        np.testing.assert_allclose(p[0], exact, atol=1e-6 * np.abs(exact).max())


def test_stationary_dipole_near_and_far_field():
    """Fixed dipole F(τ) ẑ: 4π p = cos θ (Ḟ/(c r) + F/r²), Farassat (2007) eq. (30) with M = 0."""
    omega = 2 * np.pi * 20.0
    period = 2 * np.pi / omega
    n = 256
    tau = np.arange(n) * period / n
    y = np.zeros((1, n, 3))
    f = np.zeros((1, n, 3))
    fd = np.zeros((1, n, 3))
    f[0, :, 2] = 5.0 * np.sin(omega * tau)
    fd[0, :, 2] = 5.0 * omega * np.cos(omega * tau)
    pos = np.array([[3.0, 0, 4.0], [0, 0, -30.0], [40.0, 0, 0.0]])
    obs = fixed_observers(pos)
    r = np.linalg.norm(pos, axis=1)[:, None]
    cos_t = (pos[:, 2:3]) / r
    t = np.arange(n)[None] * period / n
    te = t - r / C
    exact = cos_t * (5 * omega * np.cos(omega * te) / (C * r) + 5 * np.sin(omega * te) / r**2) / (4 * np.pi)
    for backend in BACKENDS:
        p, _ = radiate(tau, y, y * 0, y * 0, obs, C, force=f, force_dot=fd, period=period, dt=period / n,
                       n_t=n, backend=backend)  # fmt: skip
        np.testing.assert_allclose(p[0], exact, atol=1e-6 * np.abs(exact).max())


def _rectilinear(mach, observers, n=4000, n_t=900, dt=1e-3, t0=0.3):
    """A point source moving along x at Mach ``mach`` (source times -2..2 s) and the exact-solution grid:
    returns (tau, y, v, obs, t_start, dt, n_t, x - V t, S) with S = sqrt((x - V t)^2 + (1 - M^2) rho^2)."""
    vel = mach * C
    tau = np.linspace(-2.0, 2.0, n)
    y = np.zeros((1, n, 3))
    y[0, :, 0] = vel * tau
    v = np.zeros_like(y)
    v[0, :, 0] = vel
    obs = fixed_observers(observers)
    t_start = np.full(len(observers), t0)
    t = t_start[:, None] + dt * np.arange(n_t)
    x = obs.position[:, 0:1] - vel * t
    rho2 = obs.position[:, 1:2] ** 2 + obs.position[:, 2:3] ** 2
    return tau, y, v, obs, t_start, dt, n_t, x, np.sqrt(x**2 + (1 - mach**2) * rho2)


@pytest.mark.parametrize("backend", BACKENDS)
def test_monopole_in_rectilinear_motion_matches_closed_form(backend):
    """Constant-strength monopole moving at M = 0.5: p = Q V (x − V t) / (4π S³), S² = (x − Vt)² + (1−M²)ρ².

    The Doppler distance r(1 − M_r) of a source in uniform motion is S (Dowling & Ffowcs Williams,
    *Sound and Sources of Sound*, §9.3), so p = ∂/∂t [Q / (4π S)]. Peak error < 1 % (acceptance).
    """
    mach = 0.5
    q0 = 0.05
    tau, y, v, obs, t0, dt, n_t, x, s = _rectilinear(mach, [[0.0, 0.0, -60.0], [20.0, 30.0, -40.0]])
    n = len(tau)
    p, _ = radiate(tau, y, v, 0 * v, obs, C, q=np.full((1, n), q0), q_dot=np.zeros((1, n)), t_start=t0,
                   dt=dt, n_t=n_t, backend=backend)  # fmt: skip
    exact = q0 * mach * C * x / (4 * np.pi * s**3)
    peak = np.abs(exact).max(axis=1)
    assert np.all(np.abs(np.abs(p[0]).max(axis=1) - peak) < 0.01 * peak)
    np.testing.assert_allclose(p[0], exact, atol=1e-4 * peak.max())


@pytest.mark.parametrize("backend", BACKENDS)
def test_dipole_in_rectilinear_motion_matches_closed_form(backend):
    """Constant point force F ẑ on the fluid moving at M = 0.5 along x: p = −∂/∂x_i [F_i / (4π r(1 − M_r))]_ret
    = −F ∂/∂z (1/(4π S)) = F (1 − M²) z / (4π S³), with the same Doppler distance S as the monopole above
    (Dowling & Ffowcs Williams, §9.3; its M = 0 limit is the stationary dipole's F cos θ/(4π r²)).
    Peak error < 1 % (acceptance); observers above and below the path check the sign.
    """
    mach = 0.5
    f0 = 3.0
    tau, y, v, obs, t0, dt, n_t, _, s = _rectilinear(
        mach, [[0.0, 0.0, -60.0], [20.0, 30.0, -40.0], [-10.0, 5.0, 25.0]])
    f = np.zeros((1, len(tau), 3))
    f[0, :, 2] = f0
    p, _ = radiate(tau, y, v, 0 * v, obs, C, force=f, force_dot=np.zeros_like(f), t_start=t0, dt=dt, n_t=n_t,
                   backend=backend)  # fmt: skip
    exact = f0 * (1 - mach**2) * obs.position[:, 2:3] / (4 * np.pi * s**3)
    peak = np.abs(exact).max(axis=1)
    assert np.all(np.abs(np.abs(p[0]).max(axis=1) - peak) < 0.01 * peak)
    np.testing.assert_allclose(p[0], exact, atol=1e-4 * peak.max())


def _rotating_case(kind, backend, n_tau=512):
    omega = 2 * np.pi * 40.0
    radius = 0.6 * C / omega  # M = 0.6 on the arm
    period = 2 * np.pi / omega
    tau = np.arange(n_tau) * period / n_tau
    y, v, a = _arm(omega, radius, tau)
    x_obs = np.array([[3.0, 0.5, -1.0], [0.0, 8.0, 0.0], [1.0, 1.0, 6.0]])
    obs = fixed_observers(x_obs)
    kw = {}
    q0, f0 = 0.02, 2.0

    def qfun(t):
        return q0 * (1 + 0.4 * np.sin(omega * t))

    def ffun(t):  # rotor-like: thrust (+z) and drag opposite to the motion, on the fluid
        ph = omega * t
        return f0 * np.stack([np.sin(ph) * 0.2, -np.cos(ph) * 0.2, 1 + 0.3 * np.cos(ph)], -1)

    if kind == "monopole":
        kw = {"q": qfun(tau)[None], "q_dot": (q0 * 0.4 * omega * np.cos(omega * tau))[None]}
    else:
        ph = omega * tau
        fd = f0 * omega * np.stack([np.cos(ph) * 0.2, np.sin(ph) * 0.2, -0.3 * np.sin(ph)], -1)
        kw = {"force": ffun(tau)[None], "force_dot": fd[None]}
    n_t = 256
    p, mr = radiate(tau, y[None], v[None], a[None], obs, C, period=period, dt=period / n_t, n_t=n_t,
                    backend=backend, **kw)  # fmt: skip
    t_obs = np.arange(n_t) * period / n_t

    def pos(t):
        return _arm(omega, radius, np.atleast_1d(t))[0][0]

    def vel(t):
        return _arm(omega, radius, np.atleast_1d(t))[1][0]

    def g(x, t):
        """Formulation 1 integrands at observer time t: Q/(r(1−M_r)) or (F_r/(c r(1−M_r)), F_r/(r²(1−M_r)))."""
        te = _retarded(x, t, pos, 2 * np.linalg.norm(x) / C + period)
        rv = x - pos(te)
        r = np.linalg.norm(rv)
        mr_ = rv @ vel(te) / (r * C)
        if kind == "monopole":
            return np.array([qfun(te) / (r * (1 - mr_)), 0.0])
        fr = rv @ ffun(np.array([te]))[0] / r
        return np.array([fr / (C * r * (1 - mr_)), fr / (r * r * (1 - mr_))])

    h = period * 1e-4
    direct = np.zeros((3, n_t))
    for o in range(3):
        for j, t in enumerate(t_obs):
            deriv = _d_dt(lambda s, o=o: g(x_obs[o], s)[0], t, h)
            direct[o, j] = (deriv + g(x_obs[o], t)[1]) / (4 * np.pi)
    return p[0], direct, mr


@pytest.mark.parametrize("kind", ["monopole", "dipole"])
def test_point_source_on_rotating_arm_matches_direct_retarded_time_solution(kind):
    """Monopole and dipole on an arm at M = 0.6: 1A vs direct Formulation 1 (observer-time dominant,
    numerical time derivative), peak pressure within 1 % (acceptance) and history within 0.5 %."""
    p, direct, mr = _rotating_case(kind, BACKENDS[-1])
    assert mr.max() > 0.4  # strongly Doppler-shifted observers are included
    peak = np.abs(direct).max(axis=1)
    assert np.all(np.abs(np.abs(p).max(axis=1) - peak) < 0.01 * peak)
    assert np.all(np.abs(p - direct).max(axis=1) < 5e-3 * peak)


@pytest.mark.parametrize("kind", ["monopole", "dipole"])
def test_rotating_arm_error_falls_at_fourth_order_with_source_samples(kind):
    """The only discretisation in 1A is the 4-point Lagrange interpolation onto the observer grid:
    doubling the source samples divides the error by about 2⁴ = 16 (accept ≥ 8)."""
    errs = []
    for n_tau in (64, 128):
        p, direct, _ = _rotating_case(kind, BACKENDS[-1], n_tau=n_tau)
        errs.append(np.abs(p - direct).max())
    assert errs[0] / errs[1] > 8.0
