"""Aircraft loader: SI conversion, validation messages, immutability (foundation issue)."""

import dataclasses
import math
import tomllib
from pathlib import Path

import pytest

from tablegen.aircraft import DEFAULT_AIRCRAFT, aircraft_from_dict, load_aircraft
from tablegen.errors import ConfigError


def raw():
    return tomllib.loads(Path(DEFAULT_AIRCRAFT).read_text())


def test_bell206b3_values_from_the_seed_section_2_2_2(bell):
    r, f = bell.rotor, bell.airframe
    assert r.radius == 5.08 and r.n_blades == 2 and r.chord == 0.33
    assert r.twist == pytest.approx(math.radians(-11.1))
    assert r.precone == pytest.approx(math.radians(2.25))
    assert r.omega == pytest.approx(2 * math.pi * 6.51)
    assert r.blade_passing_frequency == pytest.approx(13.02)  # seed §1.1: BPF 13.02 Hz
    assert r.thickness_ratio == 0.113
    assert f.mass == 1451.0
    assert f.shaft_tilt == pytest.approx(math.radians(-5.0))  # 5 deg forward
    assert 4.0 < r.lock_number(1.225) < 6.5


def test_every_parameter_carries_unit_and_source(bell):
    assert len(bell.sources) == 18
    for key, p in bell.sources.items():
        assert p.unit and len(p.source) > 3, key


def test_aircraft_is_immutable(bell):
    with pytest.raises(dataclasses.FrozenInstanceError):
        bell.rotor.radius = 6.0
    changed = bell.with_changes(pitching_moment=0.0)
    assert changed.airframe.pitching_moment == 0.0 and bell.airframe.pitching_moment == 4425.0


def test_units_are_converted_once(bell):
    d = raw()
    d["rotor"]["radius"] = {"value": 5.08 / 0.3048, "unit": "ft", "source": "test"}
    d["rotor"]["rotor_speed"] = {"value": 6.51 * 60, "unit": "rpm", "source": "test"}
    a = aircraft_from_dict(d)
    assert a.rotor.radius == pytest.approx(5.08)
    assert a.rotor.omega == pytest.approx(bell.rotor.omega)


@pytest.mark.parametrize(("section", "key", "value", "match"), [
    ("airframe", "mass", {"value": -1451.0, "unit": "kg", "source": "x"}, r"airframe\.mass: -1451 kg is outside"),
    ("rotor", "radius", {"value": 5.08, "unit": "deg", "source": "x"}, r"rotor\.radius\.unit: 'deg' is not a unit"),
    ("rotor", "chord", {"value": 0.33, "unit": "furlong", "source": "x"}, r"rotor\.chord\.unit: 'furlong'"),
    ("rotor", "twist", {"value": "a lot", "unit": "deg", "source": "x"}, r"rotor\.twist\.value: 'a lot'"),
    ("rotor", "n_blades", {"value": 4, "unit": "-", "source": "x"}, r"rotor\.n_blades: 4 - is outside"),
    ("rotor", "lift_slope", {"value": 5.7, "unit": "1/rad"}, r"rotor\.lift_slope\.source"),
    ("rotor", "radius", 5.08, r"rotor\.radius: 5.08 is not of the form"),
    # a misspelled key inside a parameter is refused, not ignored (issue 17 §6)
    ("rotor", "radius", {"value": 5.08, "unit": "m", "source": "x", "vlaue": 6.0},
     r"rotor\.radius: unknown key\(s\) \['vlaue'\]"),
])
def test_bad_config_values_name_the_key_value_and_expectation(section, key, value, match):
    d = raw()
    d[section][key] = value
    with pytest.raises(ConfigError, match=match):
        aircraft_from_dict(d)


def test_missing_and_unknown_keys_are_refused():
    d = raw()
    del d["airframe"]["pitch_inertia"]
    with pytest.raises(ConfigError, match=r"airframe\.pitch_inertia: missing"):
        aircraft_from_dict(d)
    d = raw()
    d["rotor"]["tip_sweep"] = {"value": 1, "unit": "deg", "source": "x"}
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \['tip_sweep'\]"):
        aircraft_from_dict(d)


def test_only_teetering_hubs_are_modelled():
    d = raw()
    d["rotor"]["hub_type"] = "articulated"
    with pytest.raises(ConfigError, match="teetering"):
        aircraft_from_dict(d)


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ConfigError, match="is not a file"):
        load_aircraft(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_aircraft(bad)
