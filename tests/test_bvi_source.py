"""The "bvi" source carries no low-frequency loading (docs/wake.md, "The bvi source").

The tip-vortex-only wake does not reproduce the momentum inflow of the low-frequency loads, so the raw
difference high- minus low-frequency loads carries low rotor harmonics that radiate into BPF harmonics 1-2
(Bessel weight J_{hB-n}(hB M sin(theta)) of blade-load harmonic n in BPF harmonic h). ``WakeOptions``'s
``bvi_min_harmonic``/``bvi_taper`` remove them from the increment; the seed's high-frequency model is kept
for BVISPL (seed §1.2: harmonics 6-40).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from tablegen.aircraft import DEFAULT_AIRCRAFT, load_aircraft
from tablegen.errors import InputRangeError
from tablegen.rotor.tpp import tpp_condition
from tablegen.units import KT
from tablegen.wake.loads import WakeOptions, harmonic_highpass, harmonic_weights, high_frequency_loads

COARSE = WakeOptions(turns=3.0, dpsi=math.radians(2.0), wake_dpsi=math.radians(4.0))
#: Seed Table 4.2 microphones relative to the TPP (azimuth deg, elevation deg, distance m).
MICROPHONES = {"advancing": (140.0, -30.0, 280.0), "center": (180.0, -30.0, 300.0),
               "retreating": (230.0, -35.0, 235.0)}


@pytest.fixture(scope="module")
def aircraft():
    return load_aircraft(DEFAULT_AIRCRAFT)


def _harmonic_amplitudes(values, axis=0):
    return np.abs(np.fft.rfft(values, axis=axis))


def test_highpass_removes_a_smooth_low_order_history_and_keeps_a_short_pulse():
    """A 1-3/rev inflow-type load history is removed entirely; a short BVI-like pulse (about 5 deg at half
    height; seed §4.2: the advancing-side interactions last a few degrees) keeps its peak, and what is
    removed from it is a smooth wave of small amplitude (its per-harmonic content is flat, so harmonics
    0-9 hold only a small part of it)."""
    psi = np.arange(360) * 2.0 * math.pi / 360
    smooth = 40.0 + 25.0 * np.cos(psi) + 10.0 * np.sin(2 * psi) + 5.0 * np.cos(3 * psi - 0.4)
    assert np.abs(harmonic_highpass(smooth, 10, 4)).max() < 1e-9 * np.abs(smooth).max()
    d = np.angle(np.exp(1j * (psi - math.radians(80.0))))
    pulse = 300.0 * np.exp(-0.5 * (d / math.radians(2.0)) ** 2)
    kept = harmonic_highpass(pulse, 10, 4)
    assert kept.max() > 0.75 * pulse.max() and int(np.argmax(kept)) == int(np.argmax(pulse))
    far = np.abs(d) > math.radians(60.0)
    assert np.abs(kept[far]).max() < 0.02 * pulse.max()
    # sharp cut vs raised-cosine ramp: the ramp rings less far from the pulse
    assert np.abs(kept[far]).max() < 0.7 * np.abs(harmonic_highpass(pulse, 10, 0)[far]).max()


def test_harmonic_weights_ramp_between_removed_and_kept_harmonics():
    w = harmonic_weights(360, 10, 4)
    assert np.all(w[:6] == 0.0) and np.all(w[10:] == 1.0)
    assert np.all(np.diff(w[5:11]) > 0) and np.all((w[6:10] > 0) & (w[6:10] < 1))
    np.testing.assert_array_equal(harmonic_weights(360, 0, 0), np.ones(181))


def test_default_bvi_increment_has_no_low_harmonics_and_zero_mean_thrust(aircraft):
    """No blade-load harmonic below bvi_min_harmonic - bvi_taper; in particular no mean: the increment does
    not change the thrust the trim balances (seed §3.3.1: the wake loads are not fed back)."""
    cond = tpp_condition(aircraft, 0.15, math.radians(2.0), 0.0033, 1.225)
    h = high_frequency_loads(cond, options=COARSE)
    lo = COARSE.bvi_min_harmonic - COARSE.bvi_taper
    for arr in (h.lift_bvi, h.drag_bvi):
        amp = _harmonic_amplitudes(arr)
        assert amp[:lo].max() < 1e-9 * amp.max()
    raw = _harmonic_amplitudes(h.lift - h.lift_lf)
    assert raw[:lo].max() > 0.1 * raw.max()  # the unfiltered difference does carry them
    # above the ramp the increment is the wake model's, unchanged
    np.testing.assert_allclose(_harmonic_amplitudes(h.lift_bvi)[COARSE.bvi_min_harmonic:],
                               raw[COARSE.bvi_min_harmonic:], rtol=1e-9, atol=1e-9 * raw.max())


def test_unfiltered_option_keeps_the_old_difference_and_sources_add_up(aircraft):
    cond = tpp_condition(aircraft, 0.15, math.radians(1.0), 0.0033, 1.225)
    old = high_frequency_loads(cond, options=replace(COARSE, bvi_min_harmonic=0, bvi_taper=0))
    np.testing.assert_array_equal(old.lift_bvi, old.lift - old.lift_lf)
    np.testing.assert_array_equal(old.drag_bvi, old.drag - old.drag_lf)
    new = replace(old, options=COARSE)  # same loads, default filter
    full_l, full_d = new.acoustic_loads("full")
    bvi_l, bvi_d = new.acoustic_loads("bvi")
    low_l, low_d = new.acoustic_loads("low")
    np.testing.assert_allclose(full_l, low_l + bvi_l)
    np.testing.assert_allclose(full_d, low_d + bvi_d)
    wake_l, _ = new.acoustic_loads("wake")
    np.testing.assert_array_equal(wake_l, new.lift.T)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"bvi_min_harmonic": -1}, "bvi_min_harmonic"), ({"bvi_min_harmonic": 10.5}, "bvi_min_harmonic"),
     ({"bvi_min_harmonic": 181}, "bvi_min_harmonic"), ({"bvi_min_harmonic": 4, "bvi_taper": 5}, "bvi_taper"),
     ({"bvi_taper": -1}, "bvi_taper")],
)
def test_bad_filter_options_name_the_field(kwargs, field):
    with pytest.raises(InputRangeError, match=field):
        WakeOptions(**kwargs)


def _cases(aircraft):
    """Seed §4.2 descent sweep at 60 kt (0-9 deg) and the §5.3 entry condition (75 kt level)."""
    from tablegen.trim import trim

    out = [(f"60 kt, {d:g} deg descent", trim(aircraft, 60.0 * KT, -math.radians(d), 1.225).tpp_condition())
           for d in (0.0, 1.5, 3.0, 4.5, 6.0, 7.5, 9.0)]
    out.append(("75 kt level", trim(aircraft, 75.0 * KT, 0.0, 1.225).tpp_condition()))
    return out


@pytest.fixture(scope="module")
def harmonic_levels(aircraft):
    """Per case, through the table-point pipeline (tablegen.point): BPF-harmonic levels (n_mic, 40) and
    BVISPL (n_mic,) of thickness + loading (base), + the default bvi source (new), + the unfiltered
    difference (old)."""
    from tablegen.point import Directions, PointSettings, point_noise

    az, el, dist = (np.array(v) for v in zip(*MICROPHONES.values(), strict=True))
    mics = Directions.of(np.radians(az), np.radians(el), dist)
    settings = {"base": PointSettings(sources=("thickness", "loading")), "new": PointSettings(),
                "old": PointSettings(wake=WakeOptions(bvi_min_harmonic=0, bvi_taper=0))}
    return {name: {k: point_noise(aircraft, cond, mics, s, miss_distance=False).levels["total"]
                   for k, s in settings.items()} for name, cond in _cases(aircraft)}  # fmt: skip


@pytest.mark.slow
def test_bvi_source_leaves_bpf_harmonics_1_and_2_within_1_db(harmonic_levels):
    """Seed §4.2 sweep (Table 4.2 microphones) and §5.3 entry condition: the bvi source moves BPF harmonics
    1 and 2 of the total by < 1 dB relative to thickness + low-frequency loading; the unfiltered difference
    (the behaviour before bvi_min_harmonic) moves them by several dB, so this check can fail."""
    worst_old = 0.0
    for name, m in harmonic_levels.items():
        d_new = m["new"].harmonic_db[:, :2] - m["base"].harmonic_db[:, :2]
        assert np.abs(d_new).max() < 1.0, (name, d_new)
        worst_old = max(worst_old, float(np.abs(m["old"].harmonic_db[:, :2] - m["base"].harmonic_db[:, :2]).max()))
    assert worst_old > 3.0


@pytest.mark.slow
def test_bvi_filter_keeps_the_high_frequency_model_for_bvispl(harmonic_levels):
    """Seed §1.2 BVISPL (BPF harmonics 6-40): removing the low load harmonics changes it by less than the
    model's own core-radius sensitivity (docs/wake.md: 1-2 dB for 0.1c-0.3c), and BVI still dominates it
    (> 15 dB above thickness + low-frequency loading at the 4.5 deg descent, seed §4.2.1)."""
    for name, m in harmonic_levels.items():
        assert np.abs(m["new"].bvispl_db - m["old"].bvispl_db).max() < 1.5, name
    m = harmonic_levels["60 kt, 4.5 deg descent"]
    assert np.all(m["new"].bvispl_db > m["base"].bvispl_db + 15.0)


@pytest.mark.parametrize("mu", [0.0, 0.15])
def test_compiled_wake_of_the_bvi_loads_is_the_numpy_wake(aircraft, mu):
    """The bvi loads' wake runs compiled loops (issue 16): node positions and release circulations equal
    quasi_steady_wake / np.interp, the filament Biot-Savart kernel the segment path (numpy backend), the
    crossings of the miss distance the numpy test, all to round-off."""
    from tablegen.wake import interactions
    from tablegen.wake.biot_savart import numba_available, vatistas_filaments_batched
    from tablegen.wake.geometry import filament_segments, quasi_steady_wake
    from tablegen.wake.loads import azimuths, blade_control_points, wake_filaments
    from tablegen.wake.strength import tip_vortex_strength

    if not numba_available():
        pytest.skip("numba (extra 'fast') not installed")
    cond = tpp_condition(aircraft, mu, math.radians(3.0), 0.0035, 1.225)
    psi = azimuths(COARSE)
    nodes, gamma, age = wake_filaments(cond, psi, COARSE)
    psi_k = psi[:, None, None] + math.pi * np.arange(2)[None, :, None]
    x, y, z = quasi_steady_wake(psi_k, age[None, None, :], float(cond.mu), float(cond.alpha_tpp),
                                float(cond.lambda_i), cond.rotor.radius)  # fmt: skip
    np.testing.assert_allclose(nodes, np.stack([x, y, z], -1), rtol=0, atol=1e-12 * cond.rotor.radius)
    grid = np.linspace(0.0, 2.0 * math.pi, 1441)
    ref = np.interp(np.mod(psi_k - age[None, None, :], 2 * math.pi), grid, tip_vortex_strength(cond, grid)[0])
    np.testing.assert_allclose(gamma, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    pts = blade_control_points(cond, psi[::9], np.linspace(0.3, 0.99, 5))
    fast = vatistas_filaments_batched(pts, nodes[::9], gamma[::9], 0.066)
    starts, ends, seg = filament_segments(nodes[::9], gamma[::9])
    b = starts.shape[0]
    from tablegen.wake.biot_savart import vatistas_segments_batched

    slow = vatistas_segments_batched(pts, starts.reshape(b, -1, 3), ends.reshape(b, -1, 3), seg.reshape(b, -1),
                                     0.066, backend="numpy")  # fmt: skip
    np.testing.assert_allclose(fast, slow, rtol=1e-11, atol=1e-13 * np.abs(slow).max())
    compiled = interactions.blade_wake_crossings(psi, nodes, gamma, age, cond.rotor.radius, float(cond.a0))
    keep = interactions._numba
    interactions._numba = None
    try:
        plain = interactions.blade_wake_crossings(psi, nodes, gamma, age, cond.rotor.radius, float(cond.a0))
    finally:
        interactions._numba = keep
    for k in ("psi", "x", "miss", "age", "source_blade", "angle", "gamma"):
        np.testing.assert_array_equal(getattr(compiled, k), getattr(plain, k))
