"""Time-accurate manoeuvre noise at ground microphones (tablegen.maneuver_noise, docs/maneuver-noise.md).

Checks: the steady-flight limit against the periodic table point (tablegen.point), spherical spreading far
away, the ideal ground reflection (seed §3.4.1), the seed's §4.3 trends for the moderate pull-up (seed
Figs. 4.18 and 4.22), the microphone file and the command line.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tablegen.aircraft import load_aircraft
from tablegen.dynamics import fly_maneuver
from tablegen.errors import ConfigError, InputRangeError
from tablegen.maneuver import load_maneuver
from tablegen.maneuver_noise import (
    ManeuverNoiseSettings,
    Microphone,
    condition_at,
    load_microphones,
    maneuver_noise,
    matched_direction,
    trajectory_from_simulation,
)
from tablegen.point import Directions, PointSettings, point_noise

REPO = Path(__file__).resolve().parents[1]
MANEUVERS = REPO / "configs" / "maneuvers"
RHO = 1.225


def _trajectory(name, duration=None):
    man = load_maneuver(MANEUVERS / f"{name}.toml")
    if duration is not None:
        man = replace(man, duration=duration)
    aircraft, _, sim = fly_maneuver(load_aircraft(), man, RHO)
    return trajectory_from_simulation(aircraft, sim, RHO), sim


@pytest.fixture(scope="module")
def steady():
    """1.6 s of trimmed level flight at 75 kt (no control input), about 10 revolutions."""
    return _trajectory("trim-hold", duration=1.6)


def test_frames_hub_velocity_is_the_flight_path_in_tpp_axes(steady):
    # docs/frames.md: the hub moves at V (-cos a_TPP, 0, -sin a_TPP) in TPP axes (q = 0 in trim)
    traj, sim = steady
    tau = np.array([0.8])
    v_g = traj.splines["hub"].derivative()(tau)[0]
    v_t = traj.rotation(tau)[0].T @ v_g
    a = sim.alpha_tpp[0]
    expected = sim.airspeed[0] * np.array([-math.cos(a), 0.0, -math.sin(a)])
    assert np.allclose(v_t[[0, 2]], expected[[0, 2]], atol=1e-3 * sim.airspeed[0])


def test_steady_flight_matches_the_periodic_table_point(steady):
    """Limit: steady flight through the manoeuvre path gives, revolution by revolution, the levels of the
    periodic model for the same condition once the emission distance and direction are matched."""
    traj, _ = steady
    mics = [Microphone("ahead", (400.0, 0.0, -1.2)), Microphone("side", (60.0, 120.0, -1.2))]
    res = maneuver_noise(traj, mics, ManeuverNoiseSettings(ground=False))
    settings = PointSettings(sources=("thickness", "loading"))
    cond = condition_at(traj, 0.8)
    for m in mics:
        rm = res.metrics[m.name]
        assert rm.revolution.size >= 6
        az, el, r = matched_direction(traj, m.position, rm.tau_s)
        pr = point_noise(traj.aircraft, cond, Directions.of(az, el, r), settings, miss_distance=False)
        for src in ("thickness", "loading", "total"):
            d = rm.levels[src]["oaspl_db"] - pr.levels[src].oaspl_db
            assert np.max(np.abs(d)) < 0.5, (m.name, src, d)
        d_lf = rm.levels["total"]["lf_db"] - pr.levels["total"].lf_db
        assert np.max(np.abs(d_lf)) < 0.5


def test_far_microphone_tends_to_spherical_spreading(steady):
    """Two microphones on one ray from the hub, at 1.5 and 3 km: the far field falls by 20 log10(2) = 6.02 dB."""
    traj, _ = steady
    h0 = traj.hub(np.array([0.4]))[0]
    ray = np.array([-0.97, 0.15, -0.19])  # ahead, a little starboard, below
    ray /= np.linalg.norm(ray)
    pos = [h0 + 1500.0 * ray, h0 + 3000.0 * ray]
    mics = [Microphone(f"m{i}", (-p[0], p[1], -p[2])) for i, p in enumerate(pos)]
    res = maneuver_noise(traj, mics, ManeuverNoiseSettings(ground=False))
    a, b = (res.metrics[m.name] for m in mics)
    # the same source revolution heard at both: its emission direction differs by < 0.2 deg
    common = np.intersect1d(a.revolution, b.revolution)
    assert common.size >= 2
    ia, ib = np.searchsorted(a.revolution, common), np.searchsorted(b.revolution, common)
    ra = matched_direction(traj, mics[0].position, a.tau_s[ia])[2]
    rb = matched_direction(traj, mics[1].position, b.tau_s[ib])[2]
    drop = a.levels["total"]["oaspl_db"][ia] - b.levels["total"]["oaspl_db"][ib]
    assert np.allclose(drop, 20 * np.log10(rb / ra), atol=0.15)
    assert np.allclose(drop, 20 * np.log10(2.0), atol=0.3)


def test_ground_reflection_doubles_the_low_frequencies(steady):
    """Seed §3.4.1, ideal specular reflection: at 1.2 m above a rigid ground the image arrives in phase at the
    low BPF harmonics (path difference 2 h sin(el) << wavelength): the LF band rises by 20 log10(2) dB."""
    traj, _ = steady
    mic = [Microphone("ahead", (500.0, 0.0, -1.2))]
    free = maneuver_noise(traj, mic, ManeuverNoiseSettings(ground=False, sources=("thickness",))).metrics["ahead"]
    hard = maneuver_noise(traj, mic, ManeuverNoiseSettings(ground=True, sources=("thickness",))).metrics["ahead"]
    d = hard.levels["total"]["harmonic_db"][:, 0] - free.levels["total"]["harmonic_db"][:, 0]
    assert np.allclose(d, 20 * np.log10(2.0), atol=0.1)


def test_rejects_a_microphone_on_the_flight_path(steady):
    traj, _ = steady
    with pytest.raises(InputRangeError, match="hub passes within"):
        maneuver_noise(traj, [Microphone("under", (30.0, 0.0, -44.0))], ManeuverNoiseSettings(ground=False))


def test_settings_refuse_bad_values():
    with pytest.raises(InputRangeError, match="sources"):
        ManeuverNoiseSettings(sources=("bvi", "nope"))
    with pytest.raises(InputRangeError, match="time-integrated"):
        ManeuverNoiseSettings(sources=("bvi",), wake="free")
    with pytest.raises(InputRangeError, match="n_t"):
        ManeuverNoiseSettings(n_t=1001)


def test_microphone_file(tmp_path):
    mics = load_microphones(REPO / "configs" / "microphones" / "seed-flight-test.toml")
    assert [m.name for m in mics] == ["centre", "advancing", "retreating"]
    # seed §2.2: 1500 ft ahead of the pull-up (at t = 2 s, 77.2 m flown at 75 kt), 150 m either side, 1.2 m
    assert mics[0].ned[0] == pytest.approx(2.0 * 75 * 1852 / 3600 + 1500 * 0.3048, abs=0.1)
    assert [m.ned[1] for m in mics] == [0.0, 150.0, -150.0]
    assert np.allclose(mics[1].position, [-534.4, 150.0, 1.2])
    bad = tmp_path / "m.toml"
    bad.write_text('[[microphones]]\nname = "a"\nned_m = [1.0, 2.0, 3.0]\n')
    with pytest.raises(ConfigError, match="above the ground"):
        load_microphones(bad)
    bad.write_text('[[microphones]]\nname = "a"\nned_m = [1.0, 2.0]\n')
    with pytest.raises(ConfigError, match="ned_m"):
        load_microphones(bad)


@pytest.mark.slow
def test_pullup_files_reach_table_2_1_pitch_rates():
    """Seed Table 2.1: peak pitch rates 4.4, 6.8, 17.6 deg/s (the schedules were tuned to them)."""
    for name, peak in (("slow", 4.4), ("moderate", 6.8), ("fast", 17.6)):
        man = load_maneuver(MANEUVERS / f"pullup-{name}.toml")
        _, _, sim = fly_maneuver(load_aircraft(), replace(man, duration=4.0), RHO)
        assert np.degrees(sim.column("q")).max() == pytest.approx(peak, abs=0.1)


@pytest.mark.slow
def test_moderate_pullup_low_frequency_model_trends():
    """Seed §4.3.1, Fig. 4.18 (low-frequency loading model): as the TPP pitches up the observer ahead leaves
    the rotor plane, thickness noise and with it the BVISPL band fall, and the 1st-6th harmonic band rises."""
    traj, _ = _trajectory("pullup-moderate")
    mic = load_microphones(REPO / "configs" / "microphones" / "seed-flight-test.toml")[:1]
    rm = maneuver_noise(traj, mic, ManeuverNoiseSettings()).metrics["centre"]
    lv = rm.levels["total"]
    before = rm.tau_s < 2.0
    pitched = (rm.tau_s > 5.0) & (rm.tau_s < 6.0)  # TPP pitched up by about 15 deg
    assert np.mean(lv["bvispl_db"][pitched]) < np.mean(lv["bvispl_db"][before]) - 5.0
    assert np.mean(lv["lf_db"][pitched]) > np.mean(lv["lf_db"][before]) + 2.0


@pytest.mark.slow
def test_moderate_pullup_bvi_builds_up_at_centre_and_retreating_microphones():
    """Seed §4.3.1, Figs. 4.18 and 4.22 (high-frequency loading model): BVI noise builds up after the pull-up
    is initiated as the wake approaches the TPP (quasi-steady wake of each revolution)."""
    traj, _ = _trajectory("pullup-moderate", duration=5.0)
    mics = load_microphones(REPO / "configs" / "microphones" / "seed-flight-test.toml")
    mics = [mics[0], mics[2]]
    res = maneuver_noise(traj, mics, ManeuverNoiseSettings(sources=("thickness", "loading", "bvi")))
    for m in mics:
        rm = res.metrics[m.name]
        bvi = rm.levels["total"]["bvispl_db"]
        before = rm.tau_s < 2.0
        during = (rm.tau_s > 3.2) & (rm.tau_s < 4.5)
        assert np.mean(bvi[during]) > np.mean(bvi[before]) + 10.0, m.name


@pytest.mark.slow
def test_worker_processes_give_the_same_record(steady):
    traj, _ = steady
    mic = [Microphone("ahead", (400.0, 30.0, -1.2))]
    one = maneuver_noise(traj, mic, ManeuverNoiseSettings(workers=1, block_revs=2))
    two = maneuver_noise(traj, mic, ManeuverNoiseSettings(workers=2, block_revs=2))
    assert one.start == two.start
    for src in one.pressure["ahead"]:
        assert np.allclose(one.pressure["ahead"][src], two.pressure["ahead"][src], rtol=0, atol=1e-12)


def test_command_line(tmp_path):
    from tablegen.cli import main

    man = tmp_path / "short.toml"
    man.write_text((MANEUVERS / "trim-hold.toml").read_text().replace("duration_s = 10.0", "duration_s = 1.2"))
    mics = tmp_path / "mics.toml"
    mics.write_text('[[microphones]]\nname = "ahead"\nned_m = [300.0, 0.0, -1.2]\n')
    out = tmp_path / "noise.csv"
    assert main(["maneuver-noise", "--maneuver", str(man), "--microphones", str(mics), "--out", str(out),
                 "--workers", "1", "--samples-per-rev", "512"]) == 0
    head = out.read_text().splitlines()[0].split(",")
    assert head == ["t_s", "ahead_thickness_pa", "ahead_loading_pa", "ahead_total_pa"]
    rows = (tmp_path / "noise-metrics.csv").read_text().splitlines()
    assert rows[0].startswith("microphone,source,revolution,tau_s,t_heard_s,window_s,oaspl_db")
    assert len(rows) > 3
    assert main(["maneuver-noise", "--maneuver", str(man), "--microphones", str(mics), "--out", str(out),
                 "--sources", "thickness,foo"]) == 2


def _crossing(t, level, threshold):
    """First time the level rises through ``threshold`` (linear between revolutions)."""
    i = int(np.nonzero(level >= threshold)[0][0])
    return t[i - 1] + (threshold - level[i - 1]) / (level[i] - level[i - 1]) * (t[i] - t[i - 1])


@pytest.mark.slow
def test_fast_pullup_quasi_steady_wake_leads_the_time_integrated_wake():
    """Seed §4.4.2, Fig. 4.56 (fast pull-up): the quasi-steady and time-integrated wakes give similar acoustic
    trends, the quasi-steady one responding earlier (the seed: by about one revolution)."""
    traj, _ = _trajectory("pullup-fast", duration=3.1)
    mic = load_microphones(REPO / "configs" / "microphones" / "seed-flight-test.toml")[:1]
    lv = {}
    for wake in ("quasi-steady", "time-integrated"):
        rm = maneuver_noise(traj, mic, ManeuverNoiseSettings(sources=("bvi",), wake=wake, ground=False))
        lv[wake] = rm.metrics["centre"]
    t = lv["quasi-steady"].tau_s
    qs, ti = (lv[w].levels["bvi"]["bvispl_db"] for w in ("quasi-steady", "time-integrated"))
    before = t < 1.8
    assert np.max(np.abs(qs[before] - ti[before])) < 0.3  # identical wakes in the level flight before the pull-up
    assert qs.max() > qs[before].mean() + 15  # the BVI rise of the pull-up
    lead = _crossing(t, ti, 65.0) - _crossing(t, qs, 65.0)
    assert 0.0 < lead < 1.5 * traj.period
    assert abs(qs.max() - ti.max()) < 3.0


@pytest.mark.parametrize("name", ["pullup-moderate", "pullup-fast"])
def test_comparison_grids_cover_the_pullups(name):
    """configs/grids/<pull-up>.toml, the tables of the Q-SAM vs time-accurate comparison
    (docs/maneuver-noise.md): the (mu, alpha_TPP, C_T) that the simulated pull-up flies lies inside the grid,
    so the replay is never clamped to the grid's edge; the grid's density is that of the flight (ISA at the
    manoeuvre's altitude)."""
    from tablegen.atmosphere import isa
    from tablegen.build import load_grid

    man = load_maneuver(MANEUVERS / f"{name}.toml")
    rho = float(isa(man.altitude).density)
    aircraft, _, sim = fly_maneuver(load_aircraft(), man, rho)
    grid = load_grid(REPO / "configs" / "grids" / f"{name}.toml", aircraft)
    assert grid.density == pytest.approx(rho, rel=1e-6)
    for axis, flown in ((grid.mu, sim.mu), (grid.alpha_tpp, sim.alpha_tpp), (grid.ct, sim.ct)):
        assert axis[0] <= flown.min() and flown.max() <= axis[-1], name


@pytest.mark.slow
def test_worker_processes_give_the_same_bvi_record(steady):
    """The bvi source in worker processes (the Biot-Savart batches in the pool, at most
    ``MAX_BATCHES_IN_FLIGHT`` at once; each radiation job with its window of the loads) gives the record of
    one process."""
    import tablegen.wake.maneuver as wm

    traj, _ = steady
    mic = [Microphone("ahead", (400.0, 30.0, -1.2))]
    settings = dict(sources=("bvi",), wake="quasi-steady", block_revs=2, ground=False)
    one = maneuver_noise(traj, mic, ManeuverNoiseSettings(workers=1, **settings))
    limit = wm.MAX_BATCHES_IN_FLIGHT
    wm.MAX_BATCHES_IN_FLIGHT = 1  # collected while the batches are being made (the main process's module)
    try:
        two = maneuver_noise(traj, mic, ManeuverNoiseSettings(workers=2, **settings))
    finally:
        wm.MAX_BATCHES_IN_FLIGHT = limit
    bvi = one.pressure["ahead"]["bvi"]
    assert one.start == two.start and np.max(np.abs(bvi)) > 0.1  # Pa: a real BVI signal
    np.testing.assert_allclose(two.pressure["ahead"]["bvi"], bvi, rtol=0, atol=1e-9 * np.max(np.abs(bvi)))
