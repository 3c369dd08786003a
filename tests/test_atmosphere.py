"""ISA atmosphere against ISO 2533 / US Standard Atmosphere 1976 tabulated values."""

import numpy as np
import pytest

from tablegen.atmosphere import density_from_pressure_temperature, isa, speed_of_sound
from tablegen.errors import InputRangeError


def test_isa_sea_level_matches_iso2533():
    a = isa(0.0)
    assert a.temperature == pytest.approx(288.15)
    assert a.pressure == pytest.approx(101325.0)
    assert a.density == pytest.approx(1.2250, abs=2e-4)
    assert a.speed_of_sound == pytest.approx(340.294, abs=0.01)


@pytest.mark.parametrize(("h", "t", "p", "rho"), [
    (1000.0, 281.65, 89874.6, 1.11164),   # US Std Atm 1976 table
    (5000.0, 255.65, 54019.9, 0.73612),
    (11000.0, 216.65, 22632.1, 0.36392),
    (15000.0, 216.65, 12044.6, 0.19367),
])
def test_isa_matches_us_standard_atmosphere_1976_table(h, t, p, rho):
    a = isa(h)
    assert a.temperature == pytest.approx(t, abs=0.01)
    assert a.pressure == pytest.approx(p, rel=5e-4)
    assert a.density == pytest.approx(rho, rel=5e-4)


def test_isa_temperature_offset_lowers_density_at_constant_pressure():
    hot = isa(500.0, 20.0)
    std = isa(500.0)
    assert hot.pressure == pytest.approx(std.pressure)
    assert hot.density == pytest.approx(std.density * std.temperature / hot.temperature)


def test_isa_is_vectorized():
    a = isa(np.array([0.0, 1000.0, 2000.0]))
    assert a.density.shape == (3,)
    assert np.all(np.diff(a.density) < 0)


def test_density_from_pressure_and_temperature_and_speed_of_sound():
    assert density_from_pressure_temperature(101325.0, 288.15) == pytest.approx(1.225, abs=2e-4)
    assert speed_of_sound(288.15) == pytest.approx(340.294, abs=0.01)


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"altitude_m": 30000.0}, "altitude_m"),
    ({"altitude_m": float("nan")}, "altitude_m"),
    ({"altitude_m": 0.0, "delta_temperature_k": 100.0}, "delta_temperature_k"),
])
def test_isa_bad_input_names_the_field(kwargs, field):
    with pytest.raises(InputRangeError, match=field):
        isa(**kwargs)


def test_negative_pressure_is_refused():
    with pytest.raises(InputRangeError, match="pressure_pa"):
        density_from_pressure_temperature(-1.0, 288.0)
