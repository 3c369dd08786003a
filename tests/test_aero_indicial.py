"""Leishman-Beddoes incompressible indicial model, seed eqs. (3.48)-(3.51) (Leishman PHA §8.14)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, special

from tablegen import aero
from tablegen.errors import InputRangeError


def _theodorsen(k):
    h1, h0 = special.hankel2e(1, k), special.hankel2e(0, k)  # scaled: the ratio is unchanged
    return h1 / (h1 + 1j * h0)


def _wagner_exact(s):
    """Wagner's function from Theodorsen's C(k): phi(s) = 1 + (2/pi) int_0^inf G(k)/k cos(ks) dk."""

    def g_over_k(k):
        return _theodorsen(k).imag / k

    a = integrate.quad(g_over_k, 1e-12, 1.0, weight="cos", wvar=s, limit=400)[0]
    b = integrate.quad(g_over_k, 1.0, 200.0, weight="cos", wvar=s, limit=2000)[0]
    c = integrate.quad(lambda k: -1.0 / (8.0 * k * k), 200.0, np.inf, weight="cos", wvar=s)[0]  # G ~ -1/(8k)
    return 1.0 + 2.0 / math.pi * (a + b + c)


def test_indicial_constants_are_jones_values_documented_in_leishman():
    assert (aero.JONES_A1, aero.JONES_B1, aero.JONES_A2, aero.JONES_B2) == (0.165, 0.0455, 0.335, 0.3)
    assert aero.wagner_jones(0.0) == pytest.approx(0.5)
    assert aero.wagner_jones(1e6) == pytest.approx(1.0)
    for name in ("A1", "b1", "A2", "b2", "Jones", "Leishman"):
        assert name in aero.__doc__


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
def test_jones_approximation_is_within_one_percent_of_the_exact_wagner_function():
    s = [0.0, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0]
    exact = np.array([_wagner_exact(max(x, 1e-9)) for x in s])
    assert exact[0] == pytest.approx(0.5, abs=2e-3)
    assert np.all(np.diff(exact) > 0)
    np.testing.assert_allclose(aero.wagner_jones(s), exact, atol=0.011)


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
def test_step_response_of_recursion_approaches_the_wagner_function():
    # a step of 2 deg at s = 0, non-uniform reduced-time steps (the blade speed varies round the disc)
    rng = np.random.default_rng(0)
    ds = rng.uniform(0.2, 0.8, size=400)
    ds[0] = 0.0
    s = np.cumsum(ds)
    alpha = np.full(ds.shape, math.radians(2.0))
    ae = aero.indicial_effective_aoa(alpha, ds, initial="rest")
    lift_ratio = ae / alpha
    np.testing.assert_allclose(lift_ratio, aero.wagner_jones(s), rtol=1e-12)  # the seed form is exact at samples
    exact = np.array([_wagner_exact(max(x, 1e-9)) for x in s[::40]])
    np.testing.assert_allclose(lift_ratio[::40], exact, atol=0.011)
    assert lift_ratio[-1] == pytest.approx(1.0, abs=2e-3)


def _ramp_exact(s):
    """Duhamel integral of Jones' phi for alpha = s (a ramp from rest)."""
    a1, b1, a2, b2 = aero.JONES_A1, aero.JONES_B1, aero.JONES_A2, aero.JONES_B2
    return s - a1 / b1 * (1 - np.exp(-b1 * s)) - a2 / b2 * (1 - np.exp(-b2 * s))


@pytest.mark.parametrize(("scheme", "order"), [("seed", 1.0), ("midpoint", 2.0)])
def test_ramp_response_converges_at_the_scheme_order(scheme, order):
    errs = []
    for n in (100, 200, 400):
        ds = np.full(n + 1, 20.0 / n)
        s = np.arange(n + 1) * 20.0 / n
        ae = aero.indicial_effective_aoa(s, ds, initial="steady", scheme=scheme)
        errs.append(np.max(np.abs(ae - _ramp_exact(s))))
    assert errs[0] > errs[1] > errs[2]
    assert errs[1] / errs[2] == pytest.approx(2.0**order, rel=0.1)


@pytest.mark.parametrize("k", [0.05, 0.2, 0.5])
def test_periodic_harmonic_response_matches_jones_frequency_response(k):
    # Duhamel integral with Jones' phi: alpha_e / alpha = 1 - A1 ik/(ik+b1) - A2 ik/(ik+b2) (Leishman §8.14)
    n_per = 720
    s_period = 2 * math.pi / k
    ds = np.full(n_per, s_period / n_per)
    s = np.arange(n_per) * ds[0]
    alpha = np.exp(1j * k * s)
    ae_re = aero.indicial_effective_aoa(alpha.real, ds, periodic=True, scheme="midpoint")
    ae_im = aero.indicial_effective_aoa(alpha.imag, ds, periodic=True, scheme="midpoint")
    ae = ae_re + 1j * ae_im
    ik = 1j * k
    c_jones = 1 - aero.JONES_A1 * ik / (ik + aero.JONES_B1) - aero.JONES_A2 * ik / (ik + aero.JONES_B2)
    np.testing.assert_allclose(ae / alpha, c_jones, atol=2e-4)
    # and Jones' C(k) is close to Theodorsen's (Leishman PHA Fig. 8.x): within 0.02
    assert abs(c_jones - _theodorsen(k)) < 0.02


def test_constant_alpha_gives_alpha_e_equal_alpha():
    alpha = np.full((90, 4), 0.07)
    assert np.allclose(aero.indicial_effective_aoa(alpha, 0.5, periodic=True), 0.07)
    assert np.allclose(aero.indicial_effective_aoa(alpha, 0.5), 0.07)


def test_reduced_time_step_is_two_v_dt_over_c_seed_eq_3_51():
    assert aero.reduced_time_step(200.0, 1e-3, 0.33) == pytest.approx(2 * 200 * 1e-3 / 0.33)
    assert aero.reduced_time_step(-50.0, 1e-3, 0.33) == pytest.approx(2 * 50 * 1e-3 / 0.33)
    with pytest.raises(InputRangeError, match="chord"):
        aero.reduced_time_step(1.0, 1.0, 0.0)


def test_bad_input():
    with pytest.raises(InputRangeError, match="ds"):
        aero.indicial_effective_aoa(np.ones(5), -1.0)
    with pytest.raises(InputRangeError, match="scheme"):
        aero.indicial_effective_aoa(np.ones(5), 1.0, scheme="rk4")
    with pytest.raises(InputRangeError, match="alpha"):
        aero.indicial_effective_aoa(np.array([0.1, np.nan]), 1.0)
    with pytest.raises(InputRangeError, match="positive reduced time"):
        aero.indicial_effective_aoa(np.sin(np.linspace(0, 6, 10)), 0.0, periodic=True)
