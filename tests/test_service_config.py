"""The service configuration (service/config.py, configs/service.toml; docs/service.md).

Checked: the shipped file loads and converts (degrees to radians, lat/lon to local NED, kPa to Pa); unknown keys,
wrong types, out-of-range values and missing keys each give one ConfigError line naming the key, the value and
the expectation.
"""

import math
import tomllib

import pytest

from service.config import load_service_config, service_config_from_dict
from service.observers import DirectionObserver, GroundObserver
from tablegen.aircraft import CONFIG_DIR
from tablegen.errors import ConfigError

SHIPPED = CONFIG_DIR / "service.toml"


def base():
    return tomllib.loads(SHIPPED.read_text(encoding="utf-8"))


def test_shipped_configuration_loads_in_si():
    cfg = load_service_config(SHIPPED)
    assert cfg.aircraft == "Bell 206B-3" and cfg.advisory.on_db == 85.0 and cfg.advisory.off_db == 82.0
    below = next(o for o in cfg.observers if o.name == "30 deg below ahead")
    assert isinstance(below, DirectionObserver) and below.elevation == pytest.approx(math.radians(-30.0))
    school = next(o for o in cfg.observers if o.name == "school")
    # 0.01 deg of latitude is about 1.11 km, 0.01 deg of longitude at 39 deg about 0.865 km
    assert isinstance(school, GroundObserver)
    assert school.north == pytest.approx(1111.0, rel=0.01) and school.east == pytest.approx(865.0, rel=0.01)
    assert school.down == pytest.approx(-5.0)
    assert cfg.thresholds == {"school": 75.0}
    assert cfg.propagation.pressure == pytest.approx(101325.0) and cfg.propagation.temperature == 288.15
    assert cfg.busy_poll is False and cfg.prewarm is True and cfg.cpu_latency_us == 0  # docs/service.md §6
    d = base()
    del d["daemon"]
    dflt = service_config_from_dict(d)  # without a [daemon] table: pre-warm on, no kernel request, no polling
    assert dflt.prewarm is True and dflt.cpu_latency_us is None and dflt.busy_poll is False


@pytest.mark.parametrize(("edit", "expected"), [
    (lambda d: d["advisories"].update(bvispl_on_db=500), "advisories.bvispl_on_db: 500 is outside 30 to 150"),
    (lambda d: d["advisories"].update(hold_s="5"), "advisories.hold_s: '5' is not a number"),
    (lambda d: d["advisories"].update(treshold=3), "advisories: unknown key(s) ['treshold']"),
    (lambda d: d.update(extra={}), "unknown top-level key(s) ['extra']"),
    (lambda d: d["observers"][0].update(kind="sky"), "observers[0].kind: 'sky'; expected \"direction\" or"),
    (lambda d: d["observers"][0].update(elevation_deg=120), "observers[0].elevation_deg: 120 is outside -90 to 90"),
    (lambda d: d["observers"][5].update(ned_m=[1, 2]), "observers[5].ned_m: [1, 2]; expected [north, east, down]"),
    (lambda d: d["propagation"].update(ground="soft"), "propagation.ground: 'soft'; expected one of none, hard"),
    (lambda d: d["propagation"].update(absorption="yes"), "propagation.absorption: 'yes'; expected true or false"),
    (lambda d: d["table"].pop("aircraft"), "table.aircraft: missing"),
    (lambda d: d.pop("reference"), "observers[4]: latitude/longitude need a [reference] point"),
    (lambda d: d["observers"][1].update(name="horizon ahead"), "observers: duplicate name(s) ['horizon ahead']"),
    (lambda d: d["output"].update(sinks=["csv"]), "output.csv: missing"),
    (lambda d: d["output"].update(sinks=["hdf5"]), "output.sinks: ['hdf5']; expected a list of zenoh, mavlink, csv"),
    (lambda d: d.update(daemon={"busy_poll": 1}), "daemon.busy_poll: 1; expected true or false"),
    (lambda d: d.update(daemon={"cpu_latency_us": -1}), "daemon.cpu_latency_us: -1; expected an integer from 0"),
    (lambda d: d.update(daemon={"cpu_latency_us": 0.5}), "daemon.cpu_latency_us: 0.5; expected an integer"),
    (lambda d: d.update(daemon={"prewarm": "yes"}), "daemon.prewarm: 'yes'; expected true or false"),
    (lambda d: d["table"].update(cache_mb=0), "table.cache_mb: 0 is outside"),
    (lambda d: d["mavlink"].update(align="cubic"), "mavlink.align: 'cubic'; expected one of interpolate, extrapolate"),
])
def test_bad_values_give_one_line_naming_key_value_and_expectation(edit, expected):
    data = base()
    edit(data)
    with pytest.raises(ConfigError) as err:
        service_config_from_dict(data)
    msg = str(err.value)
    assert expected in msg and "\n" not in msg


def test_missing_or_broken_file(tmp_path):
    with pytest.raises(ConfigError, match="is not a file"):
        load_service_config(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[table\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_service_config(bad)


def test_two_observers_with_the_same_csv_column_prefix_are_refused():
    """Issue 17 class 6 (rerun): "horizon ahead" and "horizon-ahead" gave duplicate CSV columns, exit 0."""
    from service.config import ConfigError, service_config_from_dict
    from service.links.csv_sink import column_name

    data = {"table": {"path": "t.h5", "aircraft": "Bell 206B-3"},
            "observers": [{"name": "horizon ahead", "kind": "direction", "azimuth_deg": 0.0, "elevation_deg": 0.0},
                          {"name": "horizon-ahead", "kind": "direction", "azimuth_deg": 10.0, "elevation_deg": 0.0}]}
    assert column_name("horizon ahead") == column_name("horizon-ahead") == "horizon_ahead"
    with pytest.raises(ConfigError) as e:
        service_config_from_dict(data)
    assert "same CSV column prefix 'horizon_ahead'" in str(e.value) and "\n" not in str(e.value)
