"""Spectra and noise metrics of periodic acoustic pressure histories (seed §2.3, §5.2.1; docs/architecture.md §2).

All metrics are computed from the discrete Fourier transform of a record that spans an integer number of
revolutions, so every rotor harmonic falls exactly on one FFT bin (no window, no leakage).

Bins and bands (one-sided spectrum of N samples at step dt, record length T = N dt, bin m at f_m = m/T):

- mean square per bin: ms_0 = 0 (the mean is removed), ms_m = 2 |X_m|² / N² for 0 < m < N/2, and
  ms_{N/2} = |X_{N/2}|² / N² (even N); Σ ms_m is the variance of p (Parseval).
- OASPL: all bins m ≥ 1.
- harmonic h of the blade-passing frequency (BPF): the single bin at f = h · BPF.
- LF band ("harmonics 1–6", seed §2.3.1: 13–78 Hz for the Bell 206B-3): every bin with
  1·BPF ≤ f ≤ 6·BPF, both ends included (this also includes any shaft-order bins between BPF
  harmonics, which carry energy only when the blades differ).
- BVISPL ("harmonics 6–40", seed §1.2: 78–521 Hz): every bin with 6·BPF ≤ f ≤ 40·BPF, both ends
  included. As in the seed's definitions, the 6th harmonic belongs to both bands.
- A-weighted OASPL: all bins m ≥ 1 weighted by the IEC 61672-1:2013 A-weighting curve (eq. E.6
  there, normalised to 0 dB at 1 kHz).

Levels are 10 log10(Σ ms / p_ref²) with p_ref = 20 µPa; an empty or zero band returns the floor level
of a mean square of 1e-30 Pa² (−206 dB).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from qsam_contract import BVI_BAND, LF_BAND, METRICS, N_HARMONICS, P_REF, a_weighting_db, level_db
from tablegen.errors import InputRangeError

__all__ = [
    "P_REF",
    "NoiseMetrics",
    "a_weighting_db",
    "band_level_db",
    "harmonic_levels",
    "level_db",
    "noise_metrics",
    "spectrum",
]

# P_REF (20 uPa), level_db (with the 1e-30 Pa^2 floor) and a_weighting_db (IEC 61672-1) are the contract's
# (qsam_contract, shared with the service): one copy of the level maths for the table and the online metrics.


def spectrum(p, dt):
    """One-sided mean-square spectrum of a real record (see module docstring for the bin weights).

    Parameters
    ----------
    p : array_like, shape (..., N)
        Acoustic pressure [Pa], uniform samples.
    dt : float
        Sample step [s].

    Returns
    -------
    frequency : (N//2 + 1,) bin frequencies [Hz]
    mean_square : (..., N//2 + 1) mean-square pressure per bin [Pa²], DC bin set to 0
    """
    p = np.asarray(p, dtype=float)
    if not np.all(np.isfinite(p)):
        raise InputRangeError("pressure: contains NaN or infinite values; expected finite samples [Pa]")
    n = p.shape[-1]
    if n < 2:
        raise InputRangeError(f"pressure: {n} sample(s); expected at least 2")
    x = np.fft.rfft(p, axis=-1)
    ms = 2.0 * np.abs(x) ** 2 / n**2
    ms[..., 0] = 0.0
    if n % 2 == 0:
        ms[..., -1] *= 0.5
    return np.fft.rfftfreq(n, d=dt), ms


def band_level_db(frequency, mean_square, f_lo, f_hi, rtol=1e-9):
    """Level of all bins with f_lo ≤ f ≤ f_hi (both ends included, relative tolerance ``rtol``) [dB]."""
    f = np.asarray(frequency, float)
    sel = (f >= f_lo * (1.0 - rtol)) & (f <= f_hi * (1.0 + rtol)) & (f > 0)
    return level_db(np.sum(np.asarray(mean_square)[..., sel], axis=-1))


@dataclass(frozen=True)
class NoiseMetrics:
    """Noise metrics of one or more records (leading axes are kept).

    Attributes
    ----------
    oaspl_db : overall sound pressure level [dB]
    lf_db : band level of BPF harmonics ``lf`` (default 1–6) [dB]
    bvispl_db : band level of BPF harmonics ``bvi`` (default 6–40) [dB]
    oaspl_dba : A-weighted overall level [dBA]
    harmonic_db : (..., n_harmonics) level of BPF harmonics 1..n_harmonics [dB]
    frequency : (n_bins,) FFT bin frequencies [Hz]
    mean_square : (..., n_bins) mean-square pressure per bin [Pa²]
    bpf : blade-passing frequency [Hz]
    """

    oaspl_db: np.ndarray
    lf_db: np.ndarray
    bvispl_db: np.ndarray
    oaspl_dba: np.ndarray
    harmonic_db: np.ndarray
    frequency: np.ndarray
    mean_square: np.ndarray
    bpf: float


def noise_metrics(p, dt, bpf, n_harmonics=N_HARMONICS, lf=LF_BAND, bvi=BVI_BAND, revolution_frequency=None):
    """OASPL, LF band, BVISPL, A-weighted OASPL and per-harmonic levels (seed §2.3.1, §5.2.1).

    Parameters
    ----------
    p : array_like, shape (..., N)
        Acoustic pressure [Pa] over an integer number of revolutions.
    dt : float
        Sample step [s].
    bpf : float
        Blade-passing frequency [Hz] (13.02 Hz for the Bell 206B-3, seed §1.2).
    n_harmonics : int
        Number of BPF harmonics whose single-bin levels are returned.
    lf, bvi : (int, int)
        First and last BPF harmonic of the LF band and of the BVISPL band (both included).
    revolution_frequency : float, optional
        Shaft frequency [Hz]; when given, the record must span an integer number of revolutions,
        otherwise an integer number of BPF periods.

    Returns
    -------
    NoiseMetrics
    """
    p = np.asarray(p, dtype=float)
    n = p.shape[-1]
    f0 = bpf if revolution_frequency is None else revolution_frequency
    cycles = n * dt * f0
    if not np.isfinite(cycles) or abs(cycles - round(cycles)) > 1e-6 * max(1.0, cycles) or round(cycles) < 1:
        raise InputRangeError(
            f"record length: {n} samples x {dt:g} s = {cycles:.6f} periods of {f0:g} Hz; expected an "
            "integer number of revolutions (no leakage)"
        )
    freq, ms = spectrum(p, dt)
    total = np.sum(ms, axis=-1)
    weights = 10.0 ** (a_weighting_db(freq) / 10.0)
    bins_per_bpf = n * dt * bpf
    harm = np.arange(1, int(n_harmonics) + 1)
    idx = np.rint(harm * bins_per_bpf).astype(int)
    valid = idx < freq.size
    hms = np.zeros((*ms.shape[:-1], harm.size))
    hms[..., valid] = ms[..., idx[valid]]
    return NoiseMetrics(
        oaspl_db=level_db(total),
        lf_db=band_level_db(freq, ms, lf[0] * bpf, lf[1] * bpf),
        bvispl_db=band_level_db(freq, ms, bvi[0] * bpf, bvi[1] * bpf),
        oaspl_dba=level_db(np.sum(ms * weights, axis=-1)),
        harmonic_db=level_db(hms),
        frequency=freq,
        mean_square=ms,
        bpf=float(bpf),
    )


#: Names of the four levels :func:`harmonic_levels` returns, in its order (the table's and the manoeuvre's metrics).
LEVEL_NAMES = METRICS


def harmonic_levels(amplitude, n_blades, revolution_frequency, n_harmonics=N_HARMONICS, lf=LF_BAND,
                    bvi=BVI_BAND):
    """Levels of harmonic noise from the complex bin amplitudes of a one-revolution record (tablegen.point).

    Parameters
    ----------
    amplitude : array_like, shape (..., n_harmonics * n_blades + 1)
        c_m = X_m / N for the bins m = 0 .. n_harmonics N_b of a record of one revolution (bin m at
        m f_rev; BPF harmonic h is bin h N_b) [Pa].
    n_blades : int
    revolution_frequency : float
        f_rev [Hz].
    n_harmonics, lf, bvi
        The BPF harmonics kept, and the bands (seed §2.3.1: LF 1-6, BVISPL 6-40, the 6th in both).

    Returns
    -------
    oaspl_db, lf_db, bvispl_db, oaspl_dba : (...) levels [dB / dBA]: OASPL and dBA sum every bin up to
        n_harmonics x BPF (IEC 61672-1 A-weighting), the bands their bins from lf[0] to lf[1] x BPF, ...
    harmonic_ms : (..., n_harmonics) mean square of each BPF harmonic [Pa^2]
    """
    ms = 2.0 * np.abs(np.asarray(amplitude)) ** 2
    ms[..., 0] = 0.0
    nb = int(n_blades)
    f = np.arange(ms.shape[-1]) * revolution_frequency
    wa = 10.0 ** (a_weighting_db(f) / 10.0)
    return (level_db(ms.sum(axis=-1)), level_db(ms[..., lf[0] * nb : lf[1] * nb + 1].sum(axis=-1)),
            level_db(ms[..., bvi[0] * nb : bvi[1] * nb + 1].sum(axis=-1)), level_db((ms * wa).sum(axis=-1)),
            ms[..., nb::nb][..., :n_harmonics])  # fmt: skip
