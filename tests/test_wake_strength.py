"""Tip-vortex strength from the maximum bound circulation, seed eqs. (3.42)-(3.43)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tablegen.aircraft import DEFAULT_AIRCRAFT, load_aircraft
from tablegen.errors import InputRangeError
from tablegen.rotor.tpp import tpp_condition
from tablegen.wake.strength import bound_circulation, tip_vortex_strength, x_gamma_max


@pytest.fixture(scope="module")
def aircraft():
    return load_aircraft(DEFAULT_AIRCRAFT)


@pytest.mark.parametrize(("mu", "alpha_deg"), [(0.0, 0.0), (0.15, 2.0), (0.3, -6.0)])
def test_eq_3_43_station_is_the_maximum_of_the_strip_load_circulation(aircraft, mu, alpha_deg):
    cond = tpp_condition(aircraft, mu, math.radians(alpha_deg), 0.0033, 1.225)
    psi = np.radians(np.arange(0, 360, 20.0))
    x = np.linspace(0.0, 1.6, 16001)
    loads = cond.section_loads(psi[:, None], x[None, :])
    gam = bound_circulation(loads.lift, cond.rho, aircraft.rotor.tip_speed * loads.u_t)
    x_brute = x[np.argmax(np.where(loads.u_t > 0.05, gam, -np.inf), axis=1)]
    xs = x_gamma_max(psi, cond.theta0, cond.A1, cond.B1, aircraft.rotor.twist, cond.mu)
    np.testing.assert_allclose(xs, x_brute, atol=2e-4)


def test_tip_vortex_strength_is_the_clipped_maximum(aircraft):
    cond = tpp_condition(aircraft, 0.15, math.radians(2.0), 0.0033, 1.225)
    psi = np.radians(np.arange(0, 360, 10.0))
    gam, xm = tip_vortex_strength(cond, psi)
    x = np.linspace(aircraft.rotor.root_cutout, 1.0, 4001)
    loads = cond.section_loads(psi[:, None], x[None, :])
    brute = bound_circulation(loads.lift, cond.rho, aircraft.rotor.tip_speed * loads.u_t).max(axis=1)
    np.testing.assert_allclose(gam, brute, rtol=1e-6)
    assert np.all((xm >= aircraft.rotor.root_cutout) & (xm <= 1.0))
    assert np.all(gam > 0)


def test_hover_strength_is_axisymmetric_and_consistent_with_thrust(aircraft):
    cond = tpp_condition(aircraft, 0.0, 0.0, 0.0033, 1.225)
    gam, _ = tip_vortex_strength(cond, np.radians([0, 90, 180, 270]))
    assert np.ptp(gam) < 1e-9 * gam[0]
    # thrust = N_b rho Omega R^2 int x Gamma(x) dx <= N_b rho Omega R^2 Gamma_max / 2
    r = aircraft.rotor
    bound = r.n_blades * cond.rho * r.omega * r.radius**2 * gam[0] / 2
    assert 0.6 * bound < float(cond.thrust) < bound


def test_kutta_joukowski_eq_3_42():
    assert bound_circulation(1000.0, 1.2, 150.0) == pytest.approx(1000.0 / (1.2 * 150.0))
    assert bound_circulation(1000.0, 1.2, 0.0) == 0.0


def test_zero_twist_is_refused_by_eq_3_43():
    with pytest.raises(InputRangeError, match="twist"):
        x_gamma_max(0.0, 0.1, 0.0, 0.0, 0.0, 0.1)
