"""The frequency-domain harmonics of the table point (tablegen.acoustics.fwh.radiate_harmonics) and the
Gauss-Legendre blade surface (tablegen.acoustics.geometry.surface_quadrature), against independent paths.

- the compiled kernel (cubic B-spline spreading, FFT, single or double precision) against the numpy path,
  which evaluates the same trapezoidal sums directly from the textbook 1A terms;
- the coefficients against the Fourier coefficients of the time-domain kernel's pressure (radiate, the
  other quadrature of the same integral);
- the blade-symmetry fold against the explicit sum over the blades, two loading sources radiated as a pair
  against each alone;
- the Gauss surface: closed, the NACA section's volume, and its thickness noise converged where the flat
  panels of the same cost are not.
"""

from __future__ import annotations

import numpy as np
import pytest

from tablegen.acoustics import Blade, BladeMotion, Rotor, hub_observers, hub_velocity_tpp, naca4_half_thickness
from tablegen.acoustics.fwh import HAVE_NUMBA, radiate, radiate_harmonics
from tablegen.acoustics.geometry import surface_quadrature
from tablegen.acoustics.noise import Medium, rotor_harmonics
from tablegen.acoustics.observers import Observers
from tablegen.errors import InputRangeError

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed (extra 'fast')")

C = 340.0
OMEGA = 2 * np.pi * 6.0
PERIOD = 2 * np.pi / OMEGA
HUB = np.array([-30.0, 0.0, -2.0])  # hub velocity [m/s]; observers move with it


def _fourier(rng, shape, tau, n_harm=6):
    """Random smooth periodic signal and its time derivative, shape (*shape, n_tau)."""
    x = np.zeros((*shape, tau.size))
    xd = np.zeros_like(x)
    for h in range(1, n_harm + 1):
        a, b = rng.normal(size=(2, *shape, 1)) / h
        ph = h * OMEGA * tau
        x += a * np.cos(ph) + b * np.sin(ph)
        xd += h * OMEGA * (-a * np.sin(ph) + b * np.cos(ph))
    return x + rng.normal(size=(*shape, 1)), xd


def _sources(rng, n_tau=128, n_p=5, phases=None):
    """Points on rotating arms (random radii, heights; given or random phases), translating with the hub."""
    tau = np.arange(n_tau) * PERIOD / n_tau
    rad = rng.uniform(1.0, 5.0, n_p)[:, None]
    ph0 = (rng.uniform(0, 2 * np.pi, n_p) if phases is None else np.asarray(phases))[:, None]
    z = rng.uniform(-0.3, 0.3, n_p)[:, None]
    ph = ph0 + OMEGA * tau[None]
    y = np.stack([rad * np.cos(ph), rad * np.sin(ph), z + 0 * ph], -1) + HUB * tau[None, :, None]
    v = np.stack([-rad * OMEGA * np.sin(ph), rad * OMEGA * np.cos(ph), 0 * ph], -1) + HUB
    a = np.stack([-rad * OMEGA**2 * np.cos(ph), -rad * OMEGA**2 * np.sin(ph), 0 * ph], -1)
    q, qd = _fourier(rng, (n_p,), tau)
    f, fd = _fourier(rng, (n_p, 3), tau)
    return tau, y, v, a, q, qd, np.moveaxis(f, 1, 2) * 50.0, np.moveaxis(fd, 1, 2) * 50.0


def _observers(rng, n_o, radius=(12.0, 60.0)):
    d = rng.normal(size=(n_o, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return Observers(d * rng.uniform(*radius, (n_o, 1)), np.broadcast_to(HUB, (n_o, 3)).copy(),
                     *(np.full(n_o, np.nan),) * 3)  # fmt: skip


def _strengths(kind, q, qd, f, fd):
    kw = {}
    if kind in ("thickness", "both"):
        kw.update(q=q, q_dot=qd)
    if kind in ("loading", "both"):
        kw.update(force=f, force_dot=fd)
    return kw


@pytest.mark.parametrize("precision", ["single", "double"])
@pytest.mark.parametrize("kind", ["thickness", "loading", "both"])
def test_compiled_harmonics_equal_the_direct_sums(kind, precision):
    """Spreading + FFT (and single precision) against the direct trapezoidal sums: to 5e-5 of the largest
    coefficient (a wrong deconvolution, grid shift or phase origin is off by O(1))."""
    rng = np.random.default_rng(11)
    tau, y, v, a, q, qd, f, fd = _sources(rng)
    obs = _observers(rng, 9)
    kw = {**_strengths(kind, q, qd, f, fd), "period": PERIOD, "n_harmonics": 30}
    ref = radiate_harmonics(tau, y, v, a, obs, C, backend="numpy", **kw)
    new = radiate_harmonics(tau, y, v, a, obs, C, backend="numba", precision=precision, **kw)
    assert new.shape == ref.shape == (9, 31)
    scale = np.abs(ref[:, 1:]).max()
    assert scale > 0
    assert np.abs(new - ref)[:, 1:].max() <= 5e-5 * scale


@pytest.mark.parametrize("kind", ["thickness", "loading"])
def test_harmonics_are_the_fourier_coefficients_of_the_time_domain_pressure(kind):
    """The same Formulation 1A integral, two quadratures: the time-domain kernel's record at 1024 observer
    samples (cubic interpolation of 512 source samples), transformed, against the source-time Fourier sums."""
    rng = np.random.default_rng(5)
    tau, y, v, a, q, qd, f, fd = _sources(rng, n_tau=512)
    obs = _observers(rng, 6)
    kw = _strengths(kind, q, qd, f, fd)
    p, _ = radiate(tau, y, v, a, obs, C, period=PERIOD, dt=PERIOD / 1024, n_t=1024, **kw)
    from_time = np.fft.rfft(p[0], axis=-1)[:, :41] / 1024
    coef = radiate_harmonics(tau, y, v, a, obs, C, period=PERIOD, n_harmonics=40, **kw)
    scale = np.abs(from_time[:, 1:]).max()
    assert np.abs(coef - from_time)[:, 1:].max() <= 2e-4 * scale


def test_the_fold_equals_the_explicit_sum_over_identical_blades():
    """fold = N_b: the sources of blade 0 give the rotor's coefficients at the BPF harmonics (the others are
    zero); the same as radiating every blade (blade b = blade 0 a P/N_b later)."""
    rng = np.random.default_rng(3)
    n_b, n_tau = 3, 120
    tau, y, v, a, _, _, f, fd = _sources(rng, n_tau=n_tau, n_p=2, phases=[0.3, 1.9])
    # blade b at tau is blade 0 at tau + b P / N_b: the arm turned by 2 pi b / N_b, the (fixed-frame) loads of
    # blade 0 that much later (a roll of the samples)
    step = n_tau // n_b
    ys, vs, as_, fs, fds = [], [], [], [], []
    for b in range(n_b):
        ang = 2 * np.pi * b / n_b
        rot = np.array([[np.cos(ang), -np.sin(ang), 0], [np.sin(ang), np.cos(ang), 0], [0, 0, 1]])
        rel = np.einsum("ij,pkj->pki", rot, y - HUB * tau[None, :, None])
        ys.append(rel + HUB * tau[None, :, None])
        vs.append(np.einsum("ij,pkj->pki", rot, v - HUB) + HUB)
        as_.append(np.einsum("ij,pkj->pki", rot, a))
        fs.append(np.roll(f, -b * step, axis=1))
        fds.append(np.roll(fd, -b * step, axis=1))
    obs = _observers(rng, 5)
    all_blades = radiate_harmonics(tau, np.concatenate(ys), np.concatenate(vs), np.concatenate(as_), obs, C,
                                   force=np.concatenate(fs), force_dot=np.concatenate(fds), period=PERIOD,
                                   n_harmonics=30)  # fmt: skip
    folded = radiate_harmonics(tau, ys[0], vs[0], as_[0], obs, C, force=fs[0], force_dot=fds[0], period=PERIOD,
                               n_harmonics=10, fold=n_b)  # fmt: skip
    scale = np.abs(all_blades[:, 1:]).max()
    np.testing.assert_allclose(folded, all_blades[:, ::n_b], rtol=0, atol=1e-4 * scale)
    off = np.ones(31, bool)
    off[::n_b] = False
    assert np.abs(all_blades[:, off]).max() <= 1e-4 * scale


def test_two_loading_sources_as_a_pair_equal_each_radiated_alone():
    rng = np.random.default_rng(8)
    tau, y, v, a, _, _, f, fd = _sources(rng)
    _, _, _, _, _, _, f2, fd2 = _sources(np.random.default_rng(9))
    obs = _observers(rng, 7)
    kw = {"period": PERIOD, "n_harmonics": 20}
    pair = radiate_harmonics(tau, y, v, a, obs, C, force=(f, f2), force_dot=(fd, fd2), **kw)
    one = radiate_harmonics(tau, y, v, a, obs, C, force=f, force_dot=fd, **kw)
    two = radiate_harmonics(tau, y, v, a, obs, C, force=f2, force_dot=fd2, **kw)
    np.testing.assert_allclose(pair[0], one, rtol=0, atol=1e-12 * np.abs(one).max())
    np.testing.assert_allclose(pair[1], two, rtol=0, atol=1e-12 * np.abs(two).max())


def test_observers_not_moving_together_are_refused():
    rng = np.random.default_rng(1)
    tau, y, v, a, q, qd, _, _ = _sources(rng)
    obs = _observers(rng, 3)
    moving = Observers(obs.position, obs.velocity + np.array([[0.0, 0, 0], [1.0, 0, 0], [0, 0, 0]]),
                       obs.azimuth, obs.elevation, obs.radius)  # fmt: skip
    with pytest.raises(InputRangeError, match="different velocities"):
        radiate_harmonics(tau, y, v, a, moving, C, q=q, q_dot=qd, period=PERIOD, n_harmonics=5)
    with pytest.raises(InputRangeError, match="precision"):
        radiate_harmonics(tau, y, v, a, obs, C, q=q, q_dot=qd, period=PERIOD, n_harmonics=5, precision="half")


BLADE = Blade.linear(5.08, 0.15, 0.33, 0.113, np.radians(-11.1), n_span=10)


def test_gauss_surface_is_closed_and_encloses_the_naca_section_volume():
    cen, area, strip, _ = surface_quadrature(BLADE, 8, 8)
    assert cen.shape == area.shape == (2 * 8 * 8 + 2 * 8, 3) and strip.min() == -1 and strip.max() == 8
    assert np.abs(area.sum(axis=0)).max() < 1e-8 * np.abs(area).sum()  # closed to the rule's accuracy
    volume = np.sum(cen * area) / 3.0  # divergence theorem
    x = np.linspace(0, 1, 400001)
    exact = np.trapezoid(2 * naca4_half_thickness(x, 0.113), x) * 0.33**2 * 5.08 * (1 - 0.15)
    assert abs(volume / exact - 1) < 1e-4  # (24 flat panels a side: 5e-3, tests/test_acoustics_rotor.py)


def _thickness_levels(rotor, obs, n_chord, n_span, quadrature):
    amp = rotor_harmonics(rotor, obs, None, thickness=True, medium=Medium(), n_bins=60, n_tau=192, n_chord=n_chord,
                          thickness_quadrature=quadrature, n_span_thickness=n_span)["thickness"]  # fmt: skip
    return 10 * np.log10((2 * np.abs(amp[:, 1:]) ** 2).sum(axis=1) / 4e-10)


def test_gauss_thickness_is_converged_where_flat_panels_of_twice_the_sources_are_not():
    """8 x 8 Gauss nodes (144 sources) are within 0.02 dB of the converged surface integral (24 x 32 nodes);
    14 strips x 10 flat panels a side (300 sources) are more than 0.1 dB off (second-order midpoint rule)."""
    blade14 = Blade.linear(5.08, 0.15, 0.33, 0.113, np.radians(-11.1), n_span=14)
    motion = BladeMotion(a0=np.radians(2.5), theta0=np.radians(9.0), B1=np.radians(3.0))
    vel = hub_velocity_tpp(0.30 * 40.9 * 5.08, np.radians(-6.0))
    rotor = Rotor(blade14, 2, 40.9, motion, vel)
    az, el = np.meshgrid(np.radians(np.arange(0, 360, 30)), np.radians([-60.0, -30.0, 0.0, 20.0]), indexing="ij")
    obs = hub_observers(az.ravel(), el.ravel(), 20 * 5.08, vel, 5.08)
    ref = _thickness_levels(rotor, obs, 24, 32, "gauss")
    gauss = _thickness_levels(rotor, obs, 8, 8, "gauss")
    panels = _thickness_levels(rotor, obs, 10, None, "panels")
    assert np.abs(gauss - ref).max() < 0.02
    assert np.abs(panels - ref).max() > 0.1
