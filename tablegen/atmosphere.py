"""International Standard Atmosphere (ISO 2533:1975) with a temperature offset.

Pure, vectorized functions; SI units. The rotor model only needs density and the speed of sound; the
service uses :func:`density_from_pressure_temperature` when the vehicle reports static pressure and
outside air temperature.

References
----------
.. [1] ISO 2533:1975, Standard Atmosphere.
.. [2] U.S. Standard Atmosphere, 1976, NOAA-S/T 76-1562.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from tablegen.errors import InputRangeError

#: Specific gas constant of dry air [J/(kg K)].
R_AIR = 287.05287
#: Ratio of specific heats of air [-].
GAMMA_AIR = 1.4
#: Standard gravity [m/s^2].
G0 = 9.80665
#: Sea-level standard temperature [K], pressure [Pa] and density [kg/m^3].
T0, P0, RHO0 = 288.15, 101325.0, 1.225
#: Temperature lapse rate of the troposphere [K/m] and tropopause altitude [m].
LAPSE, H_TROPOPAUSE = 0.0065, 11000.0
#: Upper altitude limit of this implementation [m] (top of the isothermal lower stratosphere).
H_MAX = 20000.0


class Atmosphere(NamedTuple):
    """Air state: temperature [K], pressure [Pa], density [kg/m^3], speed of sound [m/s]."""

    temperature: np.ndarray
    pressure: np.ndarray
    density: np.ndarray
    speed_of_sound: np.ndarray


def isa(altitude_m, delta_temperature_k=0.0) -> Atmosphere:
    """ISA air state at a geopotential pressure altitude, with a temperature offset (ISO 2533, ref. [1]).

    The pressure follows the standard atmosphere (pressure altitude); the offset ``delta_temperature_k``
    (ISA+dT) changes temperature, hence density and speed of sound, as on a flight manual's
    density-altitude chart.

    Parameters
    ----------
    altitude_m : array_like
        Pressure altitude [m], from -500 m to 20 000 m.
    delta_temperature_k : array_like, optional
        Offset from the standard temperature [K], between -80 K and +60 K.

    Returns
    -------
    Atmosphere
        temperature [K], pressure [Pa], density [kg/m^3], speed_of_sound [m/s].
    """
    h = np.asarray(altitude_m, dtype=float)
    dt = np.asarray(delta_temperature_k, dtype=float)
    if np.any(~np.isfinite(h)) or np.any(h < -500.0) or np.any(h > H_MAX):
        raise InputRangeError(
            f"altitude_m: {_show(h)} is outside -500 m to {H_MAX:.0f} m, the range of the ISA model here"
        )
    if np.any(~np.isfinite(dt)) or np.any(dt < -80.0) or np.any(dt > 60.0):
        raise InputRangeError(f"delta_temperature_k: {_show(dt)} is outside -80 K to +60 K")
    t_std = np.where(h <= H_TROPOPAUSE, T0 - LAPSE * h, T0 - LAPSE * H_TROPOPAUSE)
    t11 = T0 - LAPSE * H_TROPOPAUSE
    p11 = P0 * (t11 / T0) ** (G0 / (LAPSE * R_AIR))
    p = np.where(
        h <= H_TROPOPAUSE,
        P0 * (np.maximum(t_std, 1.0) / T0) ** (G0 / (LAPSE * R_AIR)),
        p11 * np.exp(-G0 * (h - H_TROPOPAUSE) / (R_AIR * t11)),
    )
    t = t_std + dt
    rho = p / (R_AIR * t)
    a = np.sqrt(GAMMA_AIR * R_AIR * t)
    return Atmosphere(t, p, rho, a)


def density_from_pressure_temperature(pressure_pa, temperature_k):
    """Ideal-gas density of dry air, rho = p / (R T) [kg/m^3].

    Parameters
    ----------
    pressure_pa : array_like
        Static pressure [Pa].
    temperature_k : array_like
        Static (outside air) temperature [K].
    """
    p = np.asarray(pressure_pa, dtype=float)
    t = np.asarray(temperature_k, dtype=float)
    if np.any(~(p > 0)) or np.any(~(t > 0)):
        raise InputRangeError(
            f"pressure_pa={_show(p)}, temperature_k={_show(t)}: both must be positive (absolute units)"
        )
    return p / (R_AIR * t)


def speed_of_sound(temperature_k):
    """Speed of sound in dry air, a = sqrt(gamma R T) [m/s], for temperature [K]."""
    t = np.asarray(temperature_k, dtype=float)
    if np.any(~(t > 0)):
        raise InputRangeError(f"temperature_k: {_show(t)} must be positive (kelvin)")
    return np.sqrt(GAMMA_AIR * R_AIR * t)


def _show(a: np.ndarray) -> str:
    a = np.asarray(a)
    if a.size == 1:
        return f"{float(a.reshape(-1)[0]):g}"
    bad = a[~np.isfinite(a)] if np.any(~np.isfinite(a)) else a
    return f"array with values {float(np.nanmin(bad)):g}..{float(np.nanmax(bad)):g}"
