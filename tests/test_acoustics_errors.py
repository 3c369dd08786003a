"""Bad input gives a clear error naming the field, the value and the expectation (issue 3)."""

from __future__ import annotations

import numpy as np
import pytest

from tablegen.acoustics import (
    Blade,
    BladeMotion,
    Observers,
    Rotor,
    fixed_observers,
    hub_observers,
    hub_velocity_tpp,
    rotor_noise,
    strip_loads,
)
from tablegen.errors import InputRangeError, UserError

R = 5.08


def _rotor(omega=40.9, airspeed=30.0):
    blade = Blade.linear(R, 0.15, 0.33, 0.113, -0.19, n_span=6)
    return Rotor(blade, 2, omega, BladeMotion(theta0=0.15), hub_velocity_tpp(airspeed, 0.0))


def test_observer_inside_the_rotor_disc_radius_is_refused():
    rotor = _rotor()
    with pytest.raises(InputRangeError, match=r"inside the rotor disc radius 5.08 m"):
        hub_observers(0.0, 0.0, 3.0, rotor.hub_velocity, rotor_radius=R)
    inside = Observers(np.array([[2.0, 0, 0]]), np.array([rotor.hub_velocity]), *np.zeros((3, 1)))
    with pytest.raises(InputRangeError, match="observer 0: distance 2 m"):
        rotor_noise(rotor, inside, n_tau=32, n_chord=2)
    # a fixed microphone the hub flies through
    with pytest.raises(InputRangeError, match="hub passes within"):
        rotor_noise(rotor, fixed_observers([[-30.0, 1.0, 0.0]]), n_tau=32, n_chord=2, n_revolutions=20)


@pytest.mark.parametrize("edges", [[0.0, 1.0, 2.0], [-1.0, 1.0, 2.0]])
def test_zero_or_negative_blade_radius_is_refused(edges):
    with pytest.raises(InputRangeError, match=r"blade.r_edges: minimum .* expected radii > 0"):
        Blade(edges, 0.3, 0.12, 0.0)


def test_zero_tip_radius_and_zero_observer_radius_are_refused():
    with pytest.raises(InputRangeError, match=r"blade\.radius: 0"):
        Blade.linear(0.0, 0.15, 0.33, 0.113, 0.0)
    with pytest.raises(InputRangeError, match="observer radius"):
        hub_observers(0.0, 0.0, 0.0, np.zeros(3))
    with pytest.raises(InputRangeError, match="observer radius"):
        hub_observers(0.0, 0.0, -50.0, np.zeros(3))


def test_supersonic_relative_mach_number_is_refused():
    rotor = _rotor(omega=75.0, airspeed=60.0)  # tip 381 m/s + 60 m/s: M_tip = 1.3
    obs = hub_observers(np.pi, 0.0, 20 * R, rotor.hub_velocity, R)
    with pytest.raises(InputRangeError, match=r"Mach number.*expected|subsonic"):
        rotor_noise(rotor, obs, n_tau=32, n_chord=2)


def test_nan_loads_are_refused_with_their_index():
    rotor = _rotor()
    lift = np.full(6, 1000.0)
    lift[3] = np.nan
    obs = hub_observers(np.pi, 0.0, 20 * R, rotor.hub_velocity, R)
    with pytest.raises(InputRangeError, match=r"loads\['loading'\]: nan at index .*\(0, 3, 0, 0\)"):
        rotor_noise(rotor, obs, strip_loads(lift, 0.0), n_tau=32, n_chord=2)


def test_loads_with_the_wrong_number_of_strips_are_refused():
    rotor = _rotor()
    obs = hub_observers(np.pi, 0.0, 20 * R, rotor.hub_velocity, R)
    with pytest.raises(InputRangeError, match="5 strips; expected the blade's n_span = 6"):
        rotor_noise(rotor, obs, strip_loads(np.ones(5), 0.0), n_tau=32)


def test_bad_rotor_fields_are_refused():
    blade = Blade.linear(R, 0.15, 0.33, 0.113, 0.0, n_span=4)
    with pytest.raises(InputRangeError, match=r"rotor\.omega"):
        Rotor(blade, 2, 0.0)
    with pytest.raises(InputRangeError, match=r"rotor\.n_blades"):
        Rotor(blade, 0, 40.0)
    with pytest.raises(InputRangeError, match=r"blade\.chord"):
        Blade([1.0, 2.0], [0.3, -0.1], 0.12, 0.0)
    with pytest.raises(InputRangeError, match=r"rotor\.hub_velocity"):
        Rotor(blade, 2, 40.0, hub_velocity=[np.nan, 0, 0])
    assert issubclass(InputRangeError, UserError)
