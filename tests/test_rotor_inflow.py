"""Glauert momentum inflow (seed App. D), its Taylor expansion (D.20-D.23) and Beddoes' distribution (3.45)."""

import numpy as np
import pytest

from tablegen.errors import InputRangeError
from tablegen.rotor.inflow import (
    beddoes_inflow,
    glauert_inflow,
    hub_plane_inflow,
    induced_inflow,
    taylor_inflow,
    wake_skew_angle,
)

CT0 = 0.00332  # Bell 206B-3 at 1451 kg, sea level (trim)


def residual_d14(lam, mu, alpha, ct):
    return lam - ct / (2 * np.sqrt(mu**2 + lam**2)) + mu * np.tan(alpha)


@pytest.mark.parametrize("ct", [0.5 * CT0, CT0, 2 * CT0])
def test_hover_limit_is_sqrt_ct_over_2(ct):
    assert glauert_inflow(0.0, 0.0, ct) == pytest.approx(np.sqrt(ct / 2), rel=1e-13)
    # alpha is irrelevant without forward speed
    assert glauert_inflow(0.0, np.radians(12.0), ct) == pytest.approx(np.sqrt(ct / 2), rel=1e-13)


def test_high_speed_limit_induced_inflow_tends_to_ct_over_2mu():
    mu = np.array([0.1, 0.2, 0.3, 0.4])
    lam = glauert_inflow(mu, 0.0, CT0)
    rel = np.abs(induced_inflow(lam, mu, 0.0) * 2 * mu / CT0 - 1)
    assert np.all(np.diff(rel) < 0)  # the error shrinks with mu ...
    assert rel[-1] < 1e-4  # ... and is negligible at mu = 0.4


def test_residual_of_d14_below_1e_10_on_the_whole_grid_range():
    mu = np.concatenate([[0.0, 1e-4, 1e-3, 0.01, 0.02, 0.03, 0.05], np.linspace(0.06, 0.4, 60)])
    alpha = np.radians(np.linspace(-15, 15, 61))
    ct = CT0 * np.linspace(0.5, 2.0, 16)
    m, a, c = np.meshgrid(mu, alpha, ct, indexing="ij")
    lam = glauert_inflow(m, a, c)
    assert lam.shape == m.shape
    assert np.all(np.isfinite(lam))
    assert np.max(np.abs(residual_d14(lam, m, a, c))) < 1e-10
    # the physical (normal working state) root: induced inflow positive
    assert np.all(induced_inflow(lam, m, a) > 0)


def test_steep_descent_near_hover_still_converges():
    # low speed, TPP tilted back 15 deg: the descent-rate to hover-inflow ratio reaches ~0.5
    lam = glauert_inflow(0.02, np.radians(15.0), 0.5 * CT0)
    assert abs(residual_d14(lam, 0.02, np.radians(15.0), 0.5 * CT0)) < 1e-12


def test_warm_start_gives_the_same_root():
    a = glauert_inflow(0.2, -0.05, CT0)
    assert glauert_inflow(0.2, -0.05, CT0, guess=0.5) == pytest.approx(a, abs=1e-14)


@pytest.mark.parametrize("frac", [0.5, 1.0, 1.5])
def test_taylor_expansion_accuracy_seed_fig_d3_to_d5(frac):
    """Seed Fig. D.3-D.5: the expansion stays "very close" to the exact inflow for 50/100/150 % thrust over
    the pull-up range. Measured here: absolute error below 1e-3 for mu 0.1-0.25, alpha -5..+10 deg."""
    mu = np.array([0.10, 0.15, 0.20, 0.25])[:, None]
    alpha = np.radians(np.linspace(-5, 10, 31))[None, :]
    exact = glauert_inflow(mu, alpha, frac * CT0)
    approx = taylor_inflow(mu, alpha, frac * CT0, CT0)
    err = np.abs(approx - exact)
    assert err.max() < 1e-3
    # and it is a real first-order expansion: far better than the zeroth-order term alone
    zeroth = taylor_inflow(mu, 0.0, CT0, CT0)
    assert err.max() < 0.2 * np.abs(zeroth - exact).max()


def test_taylor_expansion_is_exact_at_its_base_point():
    mu = np.linspace(0.05, 0.4, 8)
    assert np.allclose(taylor_inflow(mu, 0.0, CT0, CT0), glauert_inflow(mu, 0.0, CT0), atol=1e-15)


def test_hub_plane_inflow_d18():
    assert hub_plane_inflow(0.01, 0.2, np.radians(1.0)) == pytest.approx(0.01 + 0.2 * np.radians(1.0))


def test_beddoes_distribution_eq_3_45():
    li0, mu, lam = 0.01, 0.2, 0.015
    chi = wake_skew_angle(mu, lam)
    e = chi / 2
    # centre of the disc: the momentum value
    assert beddoes_inflow(li0, lam, mu, 0.0, 0.0) == pytest.approx(li0)
    # more inflow aft (x > 0 is aft in the TPP frame), linear in x along the centre line
    aft, fwd = beddoes_inflow(li0, lam, mu, 0.8, 0.0), beddoes_inflow(li0, lam, mu, -0.8, 0.0)
    assert aft == pytest.approx(li0 * (1 + 0.8 * e)) and fwd == pytest.approx(li0 * (1 - 0.8 * e))
    # lateral cubic term, symmetric left/right
    assert beddoes_inflow(li0, lam, mu, 0.0, 0.9) == pytest.approx(li0 * (1 - e * 0.9**3))
    assert beddoes_inflow(li0, lam, mu, 0.0, -0.9) == pytest.approx(beddoes_inflow(li0, lam, mu, 0.0, 0.9))
    # downstream of the disc the fully developed wake has twice the inflow
    assert beddoes_inflow(li0, lam, mu, 1.5, 0.0) == pytest.approx(2 * li0)
    # hover: no skew, uniform
    assert beddoes_inflow(li0, 0.04, 0.0, 0.7, 0.3) == pytest.approx(li0)


@pytest.mark.parametrize(("args", "field"), [
    ((-0.1, 0.0, CT0), "mu"),
    ((0.2, np.radians(95), CT0), "alpha_tpp"),
    ((0.2, 0.0, -CT0), "ct"),
    ((0.2, 0.0, np.nan), "ct"),
])
def test_bad_inflow_input_names_the_field(args, field):
    with pytest.raises(InputRangeError, match=field):
        glauert_inflow(*args)
