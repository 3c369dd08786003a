"""FROZEN BASELINE of one table point, for bench/bench_point.py only: the point as it was at commit 7ffb245.

The chain of ``tablegen.point.point_noise`` and ``thickness_field`` before the frequency-domain path of
issue 16 (copied verbatim from that commit, with ``keep_pressure`` and the input checks left out), run with
the kernels of that commit (``bench/baseline_point_fwh.py``: time-domain Formulation 1A with cubic
interpolation onto the observer grid; ``bench/baseline_point_wake.py``: the Biot-Savart kernel) and the
settings of that commit (:data:`SETTINGS`: thickness and loading at 256 source and observer samples per
revolution, bvi at 1024/1024, thickness on 14 strips). The package never imports it; do not edit it.

    from baseline_point import point_noise_baseline, thickness_baseline, baseline_kernels, SETTINGS
    with baseline_kernels():
        th = thickness_baseline(aircraft, cond, None, SETTINGS)
        res = point_noise_baseline(aircraft, cond, None, SETTINGS, thickness=th)
"""

from __future__ import annotations

import math
from contextlib import contextmanager

import numpy as np
from baseline_point_fwh import radiate_baseline_point

from tablegen.acoustics.condition import condition_loads, rotor_from_condition
from tablegen.acoustics.metrics import harmonic_levels
from tablegen.acoustics.noise import Medium, rotor_noise
from tablegen.acoustics.observers import hub_observers
from tablegen.point import N_HARMONICS, SOURCES, Directions, PointResult, PointSettings, RotorState, SourceLevels
from tablegen.wake.interactions import wake_report
from tablegen.wake.loads import bvi_acoustic_loads

#: The table-point settings of commit 7ffb245 (its PointSettings() defaults), time-domain method.
SETTINGS = PointSettings(n_tau_thickness=256, n_t_thickness=256, n_tau_loading=256, n_t_loading=256, n_tau_bvi=1024,
                         n_t_bvi=1024, n_span_thickness=14, n_span_loads=24, n_chord=10, method="time",
                         thickness_quadrature="panels")  # fmt: skip


@contextmanager
def baseline_kernels():
    """The kernels of commit 7ffb245 in place of today's for the duration of the block."""
    import tablegen.acoustics.noise as noise

    swaps = [(noise, "radiate", radiate_baseline_point)]
    try:
        from baseline_point_wake import swaps as wake_swaps

        swaps += wake_swaps()
    except ImportError:  # no wake kernel changed yet
        pass
    keep = [(mod, name, getattr(mod, name)) for mod, name, _ in swaps]
    for mod, name, new in swaps:
        setattr(mod, name, new)
    try:
        yield
    finally:
        for mod, name, old in keep:
            setattr(mod, name, old)


def _medium(condition, speed_of_sound):
    return Medium(speed_of_sound=float(speed_of_sound), density=float(condition.rho))


def _observers(directions: Directions, index, rotor):
    return hub_observers(directions.azimuth[index], directions.elevation[index], directions.radius[index],
                         rotor.hub_velocity, rotor.radius)  # fmt: skip


def _amplitudes(pressure, n_bins):
    """Complex amplitudes c_m = X_m / N of the bins 0..n_bins of a one-revolution record (N samples)."""
    return np.fft.rfft(pressure, axis=-1)[..., : n_bins + 1] / pressure.shape[-1]


def _levels(amp, n_blades, frev) -> SourceLevels:
    return SourceLevels(*harmonic_levels(amp, n_blades, frev, N_HARMONICS))


def thickness_baseline(aircraft, condition, directions=None, settings=SETTINGS, speed_of_sound=340.294):
    """Thickness pressure (n_unique, n_t_thickness) of one (mu, alpha_TPP), as thickness_field computed it."""
    rr = aircraft.rotor.radius
    directions = Directions.sphere(settings.sphere_step_deg, settings.reference_radius_r * rr) \
        if directions is None else directions
    first, _ = directions.unique()
    rotor = rotor_from_condition(aircraft, condition, settings.n_span_thickness)
    res = rotor_noise(
        rotor, _observers(directions, first, rotor), None, thickness=True, medium=_medium(condition, speed_of_sound),
        n_tau=settings.n_tau_thickness, n_t=settings.n_t_thickness, n_chord=settings.n_chord,
        backend=settings.backend,
    )  # fmt: skip
    return res.sources["thickness"].pressure


def point_noise_baseline(aircraft, condition, directions=None, settings=SETTINGS, *, speed_of_sound=340.294,
                         thickness=None, miss_distance=True) -> PointResult:  # fmt: skip
    """One table point as ``point_noise`` computed it at commit 7ffb245 (``thickness``: thickness_baseline's)."""
    rr = aircraft.rotor.radius
    if directions is None:
        directions = Directions.sphere(settings.sphere_step_deg, settings.reference_radius_r * rr)
    first, inverse = directions.unique()
    medium = _medium(condition, speed_of_sound)
    loads_rotor = rotor_from_condition(aircraft, condition, settings.n_span_loads)
    obs = _observers(directions, first, loads_rotor)
    pressures = {}
    if "thickness" in settings.sources:
        pressures["thickness"] = thickness if thickness is not None else \
            thickness_baseline(aircraft, condition, directions, settings, speed_of_sound)
    for name in ("loading", "bvi"):
        if name not in settings.sources:
            continue
        n_tau = getattr(settings, f"n_tau_{name}")
        if name == "loading":
            loads = condition_loads(condition, loads_rotor, n_tau, settings.inflow)
        else:
            loads = bvi_acoustic_loads(condition, loads_rotor, settings.wake)
        lres = rotor_noise(
            loads_rotor, obs, {name: loads}, thickness=False, medium=medium, n_tau=n_tau,
            n_t=getattr(settings, f"n_t_{name}"), n_chord_loading=settings.n_chord_loading, backend=settings.backend,
        )  # fmt: skip
        pressures[name] = lres.sources[name].pressure
    frev = 1.0 / loads_rotor.period
    nb = aircraft.rotor.n_blades
    n_bins = N_HARMONICS * nb
    amps = {name: _amplitudes(pressures[name], n_bins) for name in SOURCES if name in pressures}
    levels = {name: _levels(a, nb, frev).take(inverse) for name, a in amps.items()}
    levels["total"] = _levels(sum(amps.values()), nb, frev).take(inverse)
    miss = math.nan
    if miss_distance:
        miss = float(wake_report(condition, settings.wake).miss_distance)
    state = RotorState(
        lambda_tpp=float(condition.lambda_tpp), lambda_i=float(condition.lambda_i), theta0=float(condition.theta0),
        A1=float(condition.A1), B1=float(condition.B1), a0=float(condition.a0), airspeed=float(condition.airspeed),
        thrust=float(condition.thrust), miss_distance=miss,
    )  # fmt: skip
    return PointResult(float(condition.mu), float(condition.alpha_tpp), float(condition.ct), directions, levels,
                       state, loads_rotor.blade_passing_frequency, settings, None)  # fmt: skip
