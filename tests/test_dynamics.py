"""Longitudinal dynamics (seed §3.2.2.3, §4.4.1, §5.3)."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from tablegen.dynamics import FLAPPING_MODELS, Controls, fly_maneuver, initial_state, simulate
from tablegen.errors import InputRangeError
from tablegen.maneuver import load_maneuver
from tablegen.trim import KT, trim

MANEUVERS = Path(__file__).resolve().parents[1] / "configs" / "maneuvers"


def fly(aircraft, name, flapping="second-order", duration=None, dt=0.005):
    m = load_maneuver(MANEUVERS / f"{name}.toml")
    if duration is not None:
        m = dataclasses.replace(m, duration=duration)
    return fly_maneuver(aircraft, m, 1.225, flapping=flapping, dt=dt)[2]


@pytest.mark.parametrize("flapping", FLAPPING_MODELS)
def test_trimmed_state_held_with_constant_controls_drifts_below_0_1_deg_per_s(bell, flapping):
    s = fly(bell, "trim-hold", flapping, dt=0.01)
    assert s.t[-1] == pytest.approx(10.0)
    assert np.degrees(np.abs(s.column("q"))).max() < 0.1
    assert np.abs(s.airspeed - s.airspeed[0]).max() < 0.05


def test_quasi_steady_flapping_leads_second_order_by_about_one_revolution_seed_4_4_1(bell):
    """Seed §4.4.1 / Fig. 4.48: in the pull-up, the pitch response with quasi-steady flapping precedes the
    second-order model by about one rotor revolution (~0.15 s); accepted 0.05-0.3 s."""
    q2 = np.degrees(fly(bell, "cyclic-climb-4425", "second-order").column("q"))
    s1 = fly(bell, "cyclic-climb-4425", "first-order")
    qq = fly(bell, "cyclic-climb-4425", "quasi-steady")
    t = qq.t
    # time shift that best aligns the two pitch-rate histories over the ramp
    window = (t > 0.3) & (t < 2.5)
    shifts = np.arange(0.0, 0.4, 0.005)
    err = [np.mean((np.interp(t[window] - d, t, np.degrees(qq.column("q"))) - q2[window]) ** 2) for d in shifts]
    lead = shifts[int(np.argmin(err))]
    assert 0.05 <= lead <= 0.3
    # 1st- and 2nd-order models are nearly identical (seed Fig. 4.48)
    assert np.abs(np.degrees(s1.column("q")) - q2).max() < 0.05 * np.abs(q2).max()


def sim_q(aircraft, name, t_probe):
    s = fly(aircraft, name)
    q = np.degrees(s.column("q"))
    return np.interp(t_probe, s.t, q), s


def test_cyclic_climb_pitches_nose_up_and_tilts_the_tpp_back_seed_5_3_2(bell):
    q4, s4 = sim_q(bell, "cyclic-climb-4425", 1.0)
    q0, s0 = sim_q(bell, "cyclic-climb-0", 1.0)
    assert q4 > 0 and q0 > 0
    assert q0 > q4  # the zero-moment body responds faster (seed Fig. 5.12)
    assert s4.alpha_tpp[-1] > s4.alpha_tpp[0] and s0.alpha_tpp[-1] > s0.alpha_tpp[0]
    assert s4.column("h")[-1] > s4.column("h")[0]  # it climbs ...
    assert s4.airspeed[-1] < s4.airspeed[0]  # ... trading speed (seed Fig. 5.15)


def test_collective_climb_with_nose_up_moment_starts_nose_down_seed_5_3_3(bell):
    """Seed §5.3.3 / Fig. 5.20: with the 4425 N m nose-up net moment the thrust acts behind the CG, so more
    thrust first pitches the nose down; with zero moment the response is nose up, like the cyclic climb."""
    q4, s4 = sim_q(bell, "collective-climb-4425", 0.5)
    q0, _ = sim_q(bell, "collective-climb-0", 0.5)
    assert q4 < 0 < q0
    assert s4.alpha_tpp[300] < s4.alpha_tpp[0]  # TPP angle of attack goes more negative (Fig. 5.21)
    assert s4.column("h")[-1] > s4.column("h")[0]


def test_cyclic_descent_pitches_nose_down_seed_5_3_4(bell):
    q4, s4 = sim_q(bell, "cyclic-descent-4425", 1.0)
    q0, _ = sim_q(bell, "cyclic-descent-0", 1.0)
    assert q4 < 0 and q0 < 0 and q0 < q4  # zero-moment body faster (Fig. 5.28)
    assert s4.alpha_tpp[-1] < s4.alpha_tpp[0]  # increasingly negative alpha_TPP (Fig. 5.29)
    assert s4.airspeed[-1] > s4.airspeed[0]  # accelerates (Fig. 5.31)


def test_collective_descent_with_nose_up_moment_starts_nose_up_seed_5_3_5(bell):
    q4, s4 = sim_q(bell, "collective-descent-4425", 0.5)
    q0, s0 = sim_q(bell, "collective-descent-0", 0.5)
    assert q4 > 0 > q0
    assert s4.alpha_tpp[300] > s4.alpha_tpp[0] and s0.alpha_tpp[300] > s0.alpha_tpp[0]  # Fig. 5.37
    assert s4.column("h")[-1] < s4.column("h")[0]


def test_simulation_arguments_are_checked(bell):
    tr = trim(bell, 75 * KT, 0.0)
    c = Controls(theta0=lambda t: tr.theta0, B1=lambda t: tr.B1)
    with pytest.raises(InputRangeError, match="flapping"):
        simulate(bell, 1.225, initial_state(tr), c, 1.0, flapping="zeroth-order")
    with pytest.raises(InputRangeError, match="dt"):
        simulate(bell, 1.225, initial_state(tr), c, 1.0, dt=0.5)
    with pytest.raises(InputRangeError, match="duration"):
        simulate(bell, 1.225, initial_state(tr), c, -1.0)
    assert math.isfinite(tr.power)
