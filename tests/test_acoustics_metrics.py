"""Spectra and metrics (seed §2.3.1 and §5.2.1 band definitions, IEC 61672-1 A-weighting)."""

from __future__ import annotations

import numpy as np
import pytest

from tablegen.acoustics import a_weighting_db, noise_metrics
from tablegen.acoustics.metrics import P_REF
from tablegen.errors import InputRangeError

BPF = 13.02  # Bell 206B-3, seed §1.2
F_REV = BPF / 2


def _tones(harmonics, amplitudes, n_rev=2, n_per_rev=1024):
    n = n_rev * n_per_rev
    dt = 1.0 / (F_REV * n_per_rev)
    t = np.arange(n) * dt
    p = sum(a * np.cos(2 * np.pi * h * BPF * t + 0.3 * h) for h, a in zip(harmonics, amplitudes, strict=True))
    return p, dt


def _spl(a):
    return 20 * np.log10(a / np.sqrt(2) / P_REF)


def test_single_tone_levels_and_parseval():
    p, dt = _tones([3], [2.0])
    m = noise_metrics(p, dt, BPF, revolution_frequency=F_REV)
    assert m.oaspl_db == pytest.approx(_spl(2.0), abs=1e-9)
    assert m.harmonic_db[2] == pytest.approx(_spl(2.0), abs=1e-9)
    assert np.sum(m.mean_square) == pytest.approx(np.var(p), rel=1e-12)


def test_lf_and_bvispl_bands_include_harmonics_1_to_6_and_6_to_40_inclusive():
    """LF = BPF harmonics 1..6, BVISPL = 6..40, both ends included (seed: 13-78 Hz and 78-521 Hz)."""
    h = [1, 6, 7, 40, 41]
    a = [1.0, 0.5, 0.25, 0.125, 0.0625]
    p, dt = _tones(h, a)
    m = noise_metrics(p, dt, BPF, revolution_frequency=F_REV)
    ms = (np.array(a) ** 2) / 2
    lv = lambda x: 10 * np.log10(x / P_REF**2)  # noqa: E731
    assert m.lf_db == pytest.approx(lv(ms[0] + ms[1]), abs=1e-9)
    assert m.bvispl_db == pytest.approx(lv(ms[1] + ms[2] + ms[3]), abs=1e-9)
    assert m.oaspl_db == pytest.approx(lv(ms.sum()), abs=1e-9)
    np.testing.assert_allclose(m.harmonic_db[[0, 5, 6, 39]], _spl(np.array(a[:4])), atol=1e-9)


def test_a_weighting_matches_iec_61672_table_values():
    # IEC 61672-1:2013 Table 3 (class 1 design goals): 10 Hz -70.4, 100 Hz -19.1, 1 kHz 0.0, 10 kHz -2.5
    np.testing.assert_allclose(a_weighting_db([10.0, 100.0, 1000.0, 10000.0]), [-70.4, -19.1, 0.0, -2.5], atol=0.05)


# IEC 61672-1:2013 Table 3, A-weighting [dB] at the exact base-ten mid-band frequencies 1000 * 10^(n/10) Hz
# (nominal 10 Hz ... 8 kHz); the table's design goals are given to 0.1 dB.
IEC_61672_TABLE_3_A = [(-20, -70.4), (-19, -63.4), (-18, -56.7), (-17, -50.5), (-15, -39.4), (-12, -26.2),
                       (-9, -16.1), (-6, -8.6), (-3, -3.2), (0, 0.0), (3, 1.2), (6, 1.0), (9, -1.1)]


@pytest.mark.parametrize(("n", "a_db"), IEC_61672_TABLE_3_A)
def test_a_weighted_oaspl_of_a_tone_is_its_level_plus_the_iec_61672_table_value(n, a_db):
    """A pure tone at each Table 3 frequency: OASPL(A) - OASPL equals the standard's A(f) within 0.1 dB."""
    f = 1000.0 * 10.0 ** (n / 10.0)
    n_per_rev = 1024
    dt = 1.0 / (0.5 * f * n_per_rev)  # the tone is the first "BPF" harmonic of a two-bladed rotor
    t = np.arange(2 * n_per_rev) * dt
    m = noise_metrics(1.5 * np.cos(2 * np.pi * f * t + 0.3), dt, f, revolution_frequency=0.5 * f)
    assert m.oaspl_db == pytest.approx(_spl(1.5), abs=1e-9)
    assert m.oaspl_dba - m.oaspl_db == pytest.approx(a_db, abs=0.1)


def test_record_that_is_not_a_whole_number_of_revolutions_is_refused():
    p, dt = _tones([1], [1.0])
    with pytest.raises(InputRangeError, match="integer number of revolutions"):
        noise_metrics(p[:-7], dt, BPF, revolution_frequency=F_REV)


def test_harmonic_levels_from_bin_amplitudes_equal_noise_metrics_of_the_record():
    """``harmonic_levels`` (the table point's metrics from the complex bins of one revolution, seed §2.3.1)
    against the tested ``noise_metrics`` of the same band-limited record (content up to 40 x BPF, as in a
    table point): OASPL, LF, BVISPL, dBA and every harmonic's mean square agree; and a lone tone of amplitude
    A at harmonic h has the mean square A^2 / 2."""
    from tablegen.acoustics.metrics import harmonic_levels, level_db

    rng = np.random.default_rng(3)
    nb, f_rev, n = 2, 6.51, 1024  # the Bell 206B-3: 2 blades, BPF 13.02 Hz
    bins = 40 * nb
    spec = np.zeros(n // 2 + 1, complex)
    spec[1:bins + 1] = (rng.normal(size=bins) + 1j * rng.normal(size=bins)) * 10.0 ** rng.uniform(0, 3, bins)
    p = np.fft.irfft(spec, n)  # one revolution, sampled n times [Pa]
    c = np.fft.rfft(p)[: bins + 1] / n
    got = harmonic_levels(c, nb, f_rev)
    ref = noise_metrics(p, 1.0 / (n * f_rev), nb * f_rev, revolution_frequency=f_rev)
    for a, b in zip(got[:4], (ref.oaspl_db, ref.lf_db, ref.bvispl_db, ref.oaspl_dba), strict=True):
        assert a == pytest.approx(b, abs=1e-9)
    np.testing.assert_allclose(level_db(got[4]), ref.harmonic_db, atol=1e-9)
    tone = np.zeros(bins + 1, complex)
    tone[3 * nb] = 0.5 * 2.0  # c = A/2 for a cosine of amplitude A = 2 Pa at the 3rd BPF harmonic
    ms = harmonic_levels(tone, nb, f_rev)[4]
    assert ms[2] == pytest.approx(2.0**2 / 2) and np.count_nonzero(ms) == 1
