"""The table point on the sphere (tablegen.point): layout, limits, reuse along C_T and bad input.

Coarse sphere (15 deg) but the table's sample and strip counts, so each computation takes about a second.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from tablegen.errors import InputRangeError
from tablegen.point import (
    N_HARMONICS,
    SOURCES,
    Directions,
    PointSettings,
    point_noise,
    table_point,
    thickness_field,
)
from tablegen.rotor.tpp import tpp_condition
from tablegen.trim import trim
from tablegen.units import KT

COARSE = PointSettings(sphere_step_deg=15.0)


@pytest.fixture(scope="module")
def descent(bell):
    """60 kt, 4.5 deg descent: the seed's §4.2 BVI condition, on a 15 deg sphere."""
    cond = trim(bell, 60 * KT, math.radians(-4.5), 1.225).tpp_condition()
    return cond, point_noise(bell, cond, None, COARSE)


def _sphere_index(az_deg, el_deg, step=15.0):
    n_el = round(180 / step) + 1
    return round(az_deg / step) * n_el + round((el_deg + 90) / step)


def test_sphere_is_azimuth_major_with_both_poles_and_every_source(descent):
    cond, res = descent
    assert res.directions.shape == (24, 13)
    assert len(res.directions) == 24 * 13
    assert set(res.levels) == {*SOURCES, "total"}
    for lv in res.levels.values():
        assert lv.harmonic_ms.shape == (24 * 13, N_HARMONICS)
        assert np.all(np.isfinite(lv.oaspl_db)) and np.all(lv.harmonic_ms >= 0)
    i = _sphere_index(165, -30)
    assert math.degrees(res.directions.azimuth[i]) == pytest.approx(165)
    assert math.degrees(res.directions.elevation[i]) == pytest.approx(-30)
    assert res.grid("oaspl_db")[11, 4] == res.levels["total"].oaspl_db[i]
    assert res.state.status == "ok" and res.state.theta0 == float(cond.theta0)
    assert abs(res.state.miss_distance) < 0.5 * 0.3378  # the 4.5 deg descent puts the wake in the TPP


def test_sphere_levels_equal_the_same_directions_computed_one_by_one(bell, descent):
    """The sphere path (pole de-duplication, scatter back) gives what explicit directions give."""
    cond, res = descent
    picks = [(165, -30), (90, 0), (270, 45), (0, -90), (210, 90)]
    az = np.radians([p[0] + (37 if abs(p[1]) == 90 else 0) for p in picks])  # any azimuth at a pole
    el = np.radians([p[1] for p in picks])
    one = point_noise(bell, cond, Directions.of(az, el, 20 * bell.rotor.radius), COARSE,
                      miss_distance=False)  # fmt: skip
    idx = [_sphere_index(*p) for p in picks]
    for name in res.levels:
        for m in ("oaspl_db", "lf_db", "bvispl_db", "oaspl_dba"):
            np.testing.assert_allclose(getattr(one.levels[name], m), getattr(res.levels[name], m)[idx], atol=1e-6)


def test_poles_are_the_same_direction_at_every_azimuth(descent):
    _, res = descent
    for lv in res.levels.values():
        g = lv.oaspl_db.reshape(24, 13)
        assert np.ptp(g[:, 0]) == 0.0 and np.ptp(g[:, -1]) == 0.0


def test_bands_are_power_sums_of_the_stored_harmonics(descent):
    """Identical blades radiate only at BPF multiples: LF (1-6) and BVISPL (6-40) bands are the power sums
    of the stored harmonics (seed §2.3.1 band definitions) -- what lets the service apply absorption per
    harmonic and rebuild the bands."""
    _, res = descent
    for lv in res.levels.values():
        loud = lv.oaspl_db > lv.oaspl_db.max() - 40  # away from nulls where round-off noise dominates
        lf = 10 * np.log10(lv.harmonic_ms[:, :6].sum(axis=1) / 4e-10)
        bvi = 10 * np.log10(lv.harmonic_ms[:, 5:40].sum(axis=1) / 4e-10)
        np.testing.assert_allclose(lf[loud], lv.lf_db[loud], atol=0.01)
        np.testing.assert_allclose(bvi[loud], lv.bvispl_db[loud], atol=0.05)


def test_seed_fig_5_1_thickness_peaks_in_the_tpp_ahead_and_loading_below(descent):
    """Seed Fig. 5.1 / §5.2: thickness noise is strongest near the TPP ahead of the rotor; low-frequency
    loading noise radiates below the TPP."""
    _, res = descent
    th = res.grid("oaspl_db", "thickness")
    i, j = np.unravel_index(np.argmax(th), th.shape)
    assert 150 <= i * 15 <= 210 and abs(-90 + j * 15) <= 15
    lo = res.grid("oaspl_db", "loading")
    i, j = np.unravel_index(np.argmax(lo), lo.shape)
    assert -90 + j * 15 < 0


def test_levels_tend_to_spherical_spreading_at_first_order_in_r(bell, descent):
    """Far field: level(r) - level(2r) -> 20 log10 2 = 6.02 dB, the deviation falling as 1/r (source
    non-compactness R/r and near-field terms). At the table's r_ref = 20 R it is within 1.2 dB in the loud
    directions (10 dB below the maximum), which bounds the error of the service's spreading law
    (docs/architecture.md §4)."""
    cond, res = descent
    far = {k: point_noise(bell, cond, None, replace(COARSE, reference_radius_r=k), miss_distance=False)
           for k in (40.0, 80.0)}  # fmt: skip
    for name, lv in res.levels.items():
        loud = lv.oaspl_db > lv.oaspl_db.max() - 10
        err1 = np.abs(lv.oaspl_db - far[40.0].levels[name].oaspl_db - 20 * math.log10(2))[loud]
        err2 = np.abs(far[40.0].levels[name].oaspl_db - far[80.0].levels[name].oaspl_db - 20 * math.log10(2))[loud]
        assert err1.max() < 1.2, name
        assert 0.35 < err2.max() / err1.max() < 0.7, name  # first order in 1/r: halves per doubling


def test_hover_field_is_axisymmetric(bell):
    """mu = 0: every source is the same at every azimuth of an elevation ring (where it is above round-off:
    in hover the bvi source keeps only load harmonics >= 10/rev, which an axisymmetric wake hardly has)."""
    res = table_point(bell, 0.0, 0.0, 0.0035, settings=COARSE)
    for name in res.levels:
        for m in ("oaspl_db", "bvispl_db"):
            g = res.grid(m, name)
            audible = np.all(g > 0.0, axis=0)
            assert np.max(np.ptp(g[:, audible], axis=0), initial=0.0) < 0.02, (name, m)
    off_axis = slice(1, -1)  # on the axis of a hovering rotor no harmonic reaches the observer
    assert np.all(res.grid("oaspl_db", "thickness")[:, off_axis] > 40)
    assert np.all(res.grid("oaspl_db", "loading")[:, off_axis] > 40)


def test_thickness_is_reusable_along_ct(bell, descent):
    """Thickness depends on C_T only through the blade pitch: reused from the nominal C_T at 0.6x and
    1.6x it moves the total by < 0.05 dB and the thickness OASPL by < 0.1 dB (docs/architecture.md §2)."""
    cond, _ = descent
    tf = thickness_field(bell, cond, None, COARSE)
    for f in (0.6, 1.6):
        c2 = tpp_condition(bell, float(cond.mu), float(cond.alpha_tpp), f * float(cond.ct), 1.225)
        reused = point_noise(bell, c2, None, COARSE, thickness=tf, miss_distance=False)
        direct = point_noise(bell, c2, None, COARSE, miss_distance=False)
        assert np.max(np.abs(reused.levels["thickness"].oaspl_db - direct.levels["thickness"].oaspl_db)) < 0.1
        for m in ("oaspl_db", "lf_db", "bvispl_db"):
            assert np.max(np.abs(getattr(reused.levels["total"], m) - getattr(direct.levels["total"], m))) < 0.05
    other = tpp_condition(bell, 0.1, 0.0, float(cond.ct), 1.225)
    with pytest.raises(InputRangeError, match="another"):
        point_noise(bell, other, None, COARSE, thickness=tf)


def test_a_failing_point_is_returned_with_its_reason_when_caught(bell):
    res = table_point(bell, 0.6, 0.0, 0.004, settings=COARSE, catch=True)
    assert res.state.status == "failed" and "mu" in res.state.reason
    assert np.all(np.isnan(res.levels["total"].oaspl_db))
    with pytest.raises(InputRangeError, match="mu"):
        table_point(bell, 0.6, 0.0, 0.004, settings=COARSE)


@pytest.mark.parametrize(
    ("changes", "field"),
    [({"n_t_bvi": 100_000_000}, "n_t_bvi"), ({"n_t_thickness": 260}, "n_t_thickness"),
     ({"n_tau_thickness": 10}, "n_tau_thickness"),
     ({"n_span_loads": 1.5}, "n_span_loads"), ({"sphere_step_deg": 7.0}, "sphere_step_deg"),
     ({"reference_radius_r": 0.5}, "reference_radius_r"), ({"inflow": "free"}, "inflow"),
     ({"sources": ("thickness", "noise")}, "sources"), ({"backend": "gpu"}, "backend")],
)  # fmt: skip
def test_bad_settings_name_the_field_value_and_expectation(changes, field):
    with pytest.raises(InputRangeError, match=f"point settings.{field}: .*expected"):
        PointSettings(**changes)


def test_settings_describe_themselves_in_plain_types():
    d = PointSettings().to_dict()
    assert d["n_t_bvi"] == 1024 and d["sources"] == list(SOURCES) and d["wake"]["vatistas_n"] == 2.0
    assert PointSettings(inflow="beddoes").wake.baseline_inflow == "beddoes"


def _max_level_difference(a, b, floor_db=0.0, window_db=30.0):
    """Largest |difference| of a and b over every source and the total: OASPL, LF, BVISPL and dBA where b's
    level is at least ``floor_db``, and the BPF harmonics 1-40 where b's is at least ``floor_db`` and within
    ``window_db`` of that source's loudest harmonic in that direction (bench/bench_point.py's criteria)."""
    worst = 0.0
    for name in b.levels:
        for m in ("oaspl_db", "lf_db", "bvispl_db", "oaspl_dba"):
            x, y = getattr(a.levels[name], m), getattr(b.levels[name], m)
            sel = y >= floor_db
            worst = max(worst, float(np.max(np.abs(x - y)[sel], initial=0.0)))
        ha, hb = a.levels[name].harmonic_db, b.levels[name].harmonic_db
        sel = (hb >= floor_db) & (hb >= hb.max(axis=1, keepdims=True) - window_db)
        worst = max(worst, float(np.max(np.abs(ha - hb)[sel], initial=0.0)))
    return worst


def test_the_harmonic_point_is_the_time_domain_point_at_converged_resolution(bell):
    """Two quadratures of the same Formulation 1A integrals (docs/acoustics.md, "Harmonics of the table
    point"): the table point's frequency-domain harmonics at its own settings against the time-domain path
    at 4 to 11 times the samples (the same Gauss surface and strip loads), every source and the total."""
    cond = tpp_condition(bell, 0.15, math.radians(2.5), 0.0033, 1.225)
    harmonic = point_noise(bell, cond, None, COARSE, miss_distance=False)
    time_domain = point_noise(bell, cond, None, replace(COARSE, method="time", n_tau_thickness=1024,
                                                        n_t_thickness=1024, n_tau_loading=1024, n_t_loading=1024,
                                                        n_tau_bvi=2048, n_t_bvi=4096),
                              miss_distance=False)  # fmt: skip
    assert _max_level_difference(harmonic, time_domain) < 0.05


def test_single_precision_samples_give_the_double_precision_levels(bell):
    """The kernel's samples in single precision (the default): the reception time is taken relative to the
    hub's retarded time without cancellation (tablegen.acoustics.fwh._harm_geometry_py); rounding tau + T
    itself to single precision put a noise floor 110 dB under the first harmonic, 1.3 dB in the loading's
    BVISPL and 0.1 dB in the thickness OASPL at mu 0.35."""
    cond = tpp_condition(bell, 0.35, math.radians(-8.0), 0.004, 1.225)
    single = point_noise(bell, cond, None, COARSE, miss_distance=False)
    double = point_noise(bell, cond, None, replace(COARSE, precision="double"), miss_distance=False)
    assert _max_level_difference(single, double) < 0.02


def test_the_miss_distance_is_that_of_the_wake_report(bell, descent):
    """The point computes the quasi-steady wake once for the bvi loads and the miss distance."""
    from tablegen.wake.interactions import wake_report

    cond, res = descent
    assert res.state.miss_distance == wake_report(cond, COARSE.wake).miss_distance
