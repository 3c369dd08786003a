"""The contract between the two programs (qsam_contract, docs/architecture.md §1 and §7).

- it depends on nothing but the standard library and numpy, and on neither program (the import-linter contract
  in pyproject.toml says "neither"; this says "nothing else");
- the table ``tablegen build`` writes carries its names and numbers (a real build, read with h5py), and the
  tlog ``tablegen simulate`` writes carries its MAVLink names;
- its level maths are the IEC 61672-1 A-weighting and the 20 uPa level, and both programs use this one copy.
"""

from __future__ import annotations

import ast
import json
import math
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import qsam_contract as c

REPO = Path(__file__).resolve().parents[1]


def test_the_contract_imports_only_the_standard_library_and_numpy():
    found = set()
    for path in (REPO / "qsam_contract").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                assert node.level == 0, f"{path}: a relative import"
                found.add(node.module.split(".")[0])
    assert found, "the contract imports numpy at least"
    assert {m for m in found if m not in sys.stdlib_module_names} == {"numpy"}, found


def test_a_built_table_carries_the_contracts_names(replay_table):
    h5py = pytest.importorskip("h5py")
    with h5py.File(replay_table, "r") as f:
        a = f.attrs
        assert a["format"] == c.TABLE_FORMAT and int(a["format_version"]) == c.TABLE_FORMAT_VERSION
        assert set(c.TABLE_REQUIRED_ATTRS) <= set(a)
        assert tuple(a["metrics"]) == c.METRICS and tuple(a["sources"]) == c.TABLE_SOURCES
        assert int(a["n_harmonics"]) == c.N_HARMONICS
        bands = json.loads(a["bands_json"])
        assert tuple(bands["lf_db"]) == c.LF_BAND and tuple(bands["bvispl_db"]) == c.BVI_BAND
        assert tuple(a[c.TABLE_HARMONIC_SOURCES_ATTR]) == (c.TOTAL,) and c.TABLE_CHECKSUMS_ATTR in a
        assert set(f["axes"]) == set(c.TABLE_AXES)
        assert set(f["state"]) == {*c.TABLE_STATE_NAMES, "status", "reason"}
        assert set(np.unique(f["state/status"][...])) == {c.TABLE_STATUS_OK}
        for group in c.TABLE_POINT_GROUPS:
            assert group in f and group in f[c.TABLE_CHECKSUM_GROUP]
        for src in c.TABLE_SOURCES:
            for m in c.METRICS:
                ds = f[f"levels/{src}/{m}"]
                assert ds.attrs["encoding"] == c.TABLE_ENCODING and ds.attrs["unit"] == c.METRIC_UNITS[m]
        assert f[f"harmonics/{c.TOTAL}"].shape[-1] == c.N_HARMONICS
        assert json.loads(a[c.TABLE_CHECKSUMS_ATTR])["algorithm"] == c.TABLE_CHECKSUM_ALGORITHM


def test_a_simulated_tlog_carries_the_contracts_control_names(cyclic_climb_tlog):
    pytest.importorskip("pymavlink")
    from service.telemetry._common import Counters
    from service.telemetry.tlog import _decode_all

    names = {m.name for m in _decode_all(cyclic_climb_tlog.read_bytes(), Counters())
             if m.get_type() == "NAMED_VALUE_FLOAT"}
    assert names == set(c.CONTROL_NAMES)


def test_the_named_values_the_service_sends_are_the_contracts():
    from service.links.mavlink_link import named_values

    assert all(len(k) <= 10 for k in c.NAMED_VALUES)  # NAMED_VALUE_FLOAT's name field
    assert set(named_values(None, stale=True)) == {"QS_STALE"}
    # a prediction sends every one of the contract's names, and no other
    from service.predictions import Prediction

    levels = {"a": dict(zip(c.METRICS, (90.0, 80.0, 70.0, 85.0), strict=True)),
              "b": dict(zip(c.METRICS, (91.0, 79.0, 72.0, 84.0), strict=True))}
    p = Prediction(t=1.0, observers=("a", "b"), mu=0.1, alpha_tpp=0.0, ct=0.006, theta0=0.1, B1=0.0, a1=0.0,
                   outside_model=False, outside_reason=0, outside_envelope=False, stale=False, predicted=True,
                   levels=levels, geometry={}, advisory="descend less steeply", events=())
    sent = named_values(p, stale=False)
    assert set(sent) == set(c.NAMED_VALUES)
    assert (sent["QS_BVI"], sent["QS_OASPL"], sent["QS_DBA"], sent["QS_ADV"], sent["QS_STALE"]) == \
        (72.0, 91.0, 85.0, 1.0, 0.0)


#: IEC 61672-1:2013 table 3: A-weighting [dB] at the exact base-10 frequencies 1000 * 10^(k / 10) Hz, k = -20..13
#: (nominal 10 Hz .. 20 kHz), given to 0.1 dB.
IEC_A = [-70.4, -63.4, -56.7, -50.5, -44.7, -39.4, -34.6, -30.2, -26.2, -22.5, -19.1, -16.1, -13.4, -10.9, -8.6,
         -6.6, -4.8, -3.2, -1.9, -0.8, 0.0, 0.6, 1.0, 1.2, 1.3, 1.2, 1.0, 0.5, -0.1, -1.1, -2.5, -4.3, -6.6, -9.3]


def test_a_weighting_is_iec_61672_1():
    f = 1000.0 * 10.0 ** (np.arange(-20, 14) / 10.0)
    np.testing.assert_allclose(c.a_weighting_db(f), IEC_A, atol=0.051)
    assert abs(float(c.a_weighting_db(1000.0))) < 1e-3


def test_a_weighting_without_a_frequency_is_the_floor_without_a_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = c.a_weighting_db([0.0, math.nan, -0.0])
    np.testing.assert_array_equal(out, [-300.0, -300.0, -300.0])


def test_levels_are_re_20_micropascal_with_the_floor():
    assert float(c.level_db(c.P_REF**2)) == pytest.approx(0.0, abs=1e-12)
    assert float(c.level_db(100.0 * c.P_REF**2)) == pytest.approx(20.0)
    assert float(c.level_db(0.0)) == pytest.approx(10.0 * math.log10(c.MS_FLOOR / c.P_REF**2))  # -206 dB
    assert math.isnan(float(c.level_db(math.nan)))


def test_both_programs_use_the_one_copy_of_the_level_maths():
    import service.propagation as online
    import tablegen.acoustics.metrics as offline

    for mod in (online, offline):
        assert mod.level_db is c.level_db and mod.a_weighting_db is c.a_weighting_db and mod.P_REF == c.P_REF
    from service.predictions import LEVELS
    from tablegen.acoustics.metrics import LEVEL_NAMES

    assert LEVELS is c.METRICS and LEVEL_NAMES is c.METRICS
