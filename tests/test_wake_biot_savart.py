"""Biot-Savart law for straight vortex segments with the Vatistas core, seed eqs. (3.46)-(3.47)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from tablegen.errors import InputRangeError
from tablegen.wake.biot_savart import numba_available, vatistas_segments, vatistas_swirl

GAMMA = 7.3  # m^2/s


def _direct_segment(p, a, b, gamma):
    """Independent reference: integrate dV = Gamma/(4 pi) dl x r / |r|^3 along the segment by quadrature."""
    p, a, b = map(np.asarray, (p, a, b))
    dl = b - a

    def comp(i, t):
        r = p - (a + t * dl)
        return (np.cross(dl, r) / np.linalg.norm(r) ** 3)[i]

    return np.array(
        [gamma / (4 * math.pi) * integrate.quad(lambda t, i=i: comp(i, t), 0, 1, epsabs=1e-13, epsrel=1e-12)[0]
         for i in range(3)]
    )


def test_finite_segment_matches_closed_form_seed_eq_3_46():
    # segment on the z axis from z1 to z2, point at distance d on the x axis: V_y = G/(4 pi d)(cos t1 - cos t2)
    d, z1, z2 = 0.7, -0.4, 1.9
    v = vatistas_segments([d, 0, 0], [0, 0, z1], [0, 0, z2], GAMMA, 0.0, backend="numpy")
    expected = GAMMA / (4 * math.pi * d) * (z2 / math.hypot(d, z2) - z1 / math.hypot(d, z1))
    assert v[0] == pytest.approx(0.0, abs=1e-14)
    assert v[2] == pytest.approx(0.0, abs=1e-14)
    assert v[1] == pytest.approx(expected, rel=1e-13)


def test_oblique_segment_matches_direct_quadrature():
    rng = np.random.default_rng(3)
    for _ in range(5):
        a, b, p = rng.normal(size=(3, 3))
        v = vatistas_segments(p, a, b, GAMMA, 0.0, backend="numpy")
        np.testing.assert_allclose(v, _direct_segment(p, a, b, GAMMA), rtol=1e-9, atol=1e-12)


def test_long_segment_tends_to_infinite_line_gamma_over_2_pi_r():
    for d in (0.05, 1.0, 3.0):
        big = 1e5 * d
        v = vatistas_segments([0, d, 0], [-big, 0, 0], [big, 0, 0], GAMMA, 0.0, backend="numpy")
        # vorticity +x, point at +y: velocity along x cross y = +z
        assert v[2] == pytest.approx(GAMMA / (2 * math.pi * d), rel=1e-9)
        assert abs(v[0]) + abs(v[1]) < 1e-12


@pytest.mark.parametrize("n_sides", [16, 64, 256])
def test_polygonal_ring_axial_velocity_converges_to_gamma_over_2r(n_sides):
    radius = 2.5
    t = np.linspace(0, 2 * math.pi, n_sides + 1)
    pts = np.stack([radius * np.cos(t), radius * np.sin(t), np.zeros_like(t)], axis=-1)
    v = vatistas_segments([0, 0, 0], pts[:-1], pts[1:], GAMMA, 0.0, backend="numpy")
    exact_polygon = n_sides * GAMMA * math.tan(math.pi / n_sides) / (2 * math.pi * radius)
    assert v[2] == pytest.approx(exact_polygon, rel=1e-12)
    err = abs(v[2] - GAMMA / (2 * radius)) / (GAMMA / (2 * radius))
    # second-order convergence: tan(x)/x - 1 ~ x^2 / 3 with x = pi / N
    assert err == pytest.approx((math.pi / n_sides) ** 2 / 3, rel=0.02)
    if n_sides == 256:
        assert err < 6e-5


def _long_line_swirl(r, rc, n):
    big = 1e6
    return vatistas_segments([0, r, 0], [-big, 0, 0], [big, 0, 0], GAMMA, rc, vatistas_n=n, backend="numpy")[2]


def test_vatistas_n1_is_scully_vortex():
    rc = 0.05
    for r in (0.0, 0.01, 0.05, 0.2, 1.0):
        assert _long_line_swirl(r, rc, 1) == pytest.approx(GAMMA * r / (2 * math.pi * (rc**2 + r**2)), abs=1e-9)


def test_vatistas_n2_is_bagai_leishman_vortex():
    rc = 0.05
    for r in (0.01, 0.05, 0.2):
        expected = GAMMA * r / (2 * math.pi * math.sqrt(rc**4 + r**4))
        assert _long_line_swirl(r, rc, 2) == pytest.approx(expected, rel=1e-9)


def test_vatistas_large_n_tends_to_rankine():
    rc = 0.05
    inside, outside = 0.6 * rc, 2.0 * rc
    rankine_in = GAMMA * inside / (2 * math.pi * rc**2)
    rankine_out = GAMMA / (2 * math.pi * outside)
    errs = []
    for n in (2, 8, 32):
        errs.append(abs(_long_line_swirl(inside, rc, n) - rankine_in) / rankine_in
                    + abs(_long_line_swirl(outside, rc, n) - rankine_out) / rankine_out)
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-6
    # beyond N_RANKINE the exact Rankine profile is used
    assert _long_line_swirl(inside, rc, 1000) == pytest.approx(rankine_in, rel=1e-9)
    assert _long_line_swirl(outside, rc, 1000) == pytest.approx(rankine_out, rel=1e-9)


@pytest.mark.parametrize("n", [1, 2, 5])
def test_no_singularity_on_or_near_the_filament(n):
    rc = 0.03
    r = np.array([0.0, 1e-12, 1e-6, 1e-3, rc, 3 * rc])
    v = np.array([_long_line_swirl(x, rc, n) for x in r])
    assert np.all(np.isfinite(v))
    assert v[0] == 0.0
    peak = vatistas_swirl(np.linspace(0, 5 * rc, 2001), GAMMA, rc, n).max()
    assert np.all(np.abs(v) <= peak * (1 + 1e-9))
    # a point exactly on a segment end node is also finite
    v_end = vatistas_segments([0, 0, 0], [0, 0, 0], [1, 0, 0], GAMMA, rc, vatistas_n=n, backend="numpy")
    assert np.all(np.isfinite(v_end))


def test_superposition_over_points_and_segments_matches_loop():
    rng = np.random.default_rng(7)
    p = rng.normal(size=(13, 3))
    a = rng.normal(size=(29, 3))
    b = a + rng.normal(scale=0.3, size=(29, 3))
    g = rng.uniform(1, 5, size=29)
    v = vatistas_segments(p, a, b, g, 0.02, backend="numpy")
    loop = sum(vatistas_segments(p, a[j], b[j], g[j], 0.02, backend="numpy") for j in range(29))
    np.testing.assert_allclose(v, loop, rtol=1e-12, atol=1e-14)


@pytest.mark.skipif(not numba_available(), reason="numba (extra 'fast') not installed")
@pytest.mark.parametrize("n", [1, 2, 3.5, 100])
def test_numba_kernel_gives_the_numpy_numbers(n):
    rng = np.random.default_rng(11)
    p = rng.normal(size=(17, 3))
    a = rng.normal(size=(300, 3))
    b = rng.normal(size=(300, 3))
    g = rng.uniform(-3, 5, size=300)
    x = vatistas_segments(p, a, b, g, 0.05, vatistas_n=n, backend="numpy")
    y = vatistas_segments(p, a, b, g, 0.05, vatistas_n=n, backend="numba")
    np.testing.assert_allclose(y, x, rtol=1e-11, atol=1e-13 * np.abs(x).max())


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"core_radius": -0.1}, "core_radius"),
        ({"vatistas_n": 0.5}, "vatistas_n"),
        ({"gamma": np.nan}, "gamma"),
        ({"backend": "fortran"}, "backend"),
    ],
)
def test_bad_input_names_the_field(kwargs, field):
    args = {"points": [0, 0, 1], "starts": [0, 0, 0], "ends": [1, 0, 0], "gamma": 1.0, "core_radius": 0.1}
    args.update(kwargs)
    with pytest.raises(InputRangeError, match=field):
        vatistas_segments(**args)
