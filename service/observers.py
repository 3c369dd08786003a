"""Observers in the table's TPP axes (docs/architecture.md §3, §5; docs/frames.md; docs/service.md).

Two kinds of observer (from the service configuration, service/config.py):

- **directions relative to the flight path**: ``azimuth`` measured in the horizontal plane from the flight
  direction (0 ahead, +90 to the right = starboard, -90 or 270 to the left), ``elevation`` from the horizon
  (+ up, -30 deg = 30 deg below the horizon); optionally a distance for the propagation;
- **ground points**: local north-east-down coordinates [m] of a reference point, or latitude, longitude,
  altitude [deg, deg, m] converted with :func:`geodetic_to_ned` (flat earth about the reference point).

Each becomes (azimuth, elevation, distance) on the table sphere: TPP axes x aft, y starboard, z up, azimuth 0
aft, 90 advancing side (starboard, the rotor turns counter-clockwise seen from above), 180 ahead; elevation -90
directly below the TPP (docs/frames.md).

Rotation chain (all direction-cosine matrices map a vector's components from the frame on the right to the
frame on the left; R1, R2, R3 are the elementary rotations about x, y, z of the standard 3-2-1 Euler sequence,
``R2(t) = [[cos t, 0, -sin t], [0, 1, 0], [sin t, 0, cos t]]`` etc.)::

    d_T = P . R1(b1) . R2(theta_S + a1) . R1(phi) . R2(theta) . R3(psi) . d_NED

- earth (NED) -> body: heading psi, pitch theta (nose up), roll phi (right wing down), seed eqs. (A.3)-(A.4);
- body -> shaft: the shaft tilted back by theta_S is a pitch rotation R2(theta_S) (eq. A.5, as in
  tablegen.rotor.hub.hub_plane_velocity: V_xs = u cos theta_S - w sin theta_S);
- shaft -> TPP: a1 > 0 tilts the TPP back (pitch R2(a1), so R2(theta_S) then R2(a1) is R2(theta_S + a1)),
  b1 > 0 tilts it to starboard (roll R1(b1): the disc's normal leans to starboard), docs/frames.md;
- TPP (forward, starboard, down) -> table axes (aft, starboard, up): ``P = diag(-1, 1, -1)``, a half turn about y.

Known answers (tests/test_observers.py): in level flight with the TPP pitched up by tau relative to the
horizon the horizon ahead is at (180 deg, -tau); straight down is at (0 deg, -90 deg + tau); left and right
mirror in azimuth (az -> 360 - az) when b1 = 0 and phi = 0. In longitudinal flight the TPP pitch relative to the
horizon is theta + theta_S + a1 = alpha_TPP + gamma, so the horizon ahead is at elevation -(alpha_TPP + gamma).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: WGS-84 semi-major axis [m] and first eccentricity squared (NIMA TR8350.2).
WGS84_A = 6378137.0
WGS84_E2 = 6.69437999014e-3


@dataclass(frozen=True)
class DirectionObserver:
    """A direction relative to the flight path: azimuth from the flight direction (+ right) and elevation from
    the horizon (+ up) [rad]; distance [m] for the propagation (None: at the table's reference radius)."""

    name: str
    azimuth: float
    elevation: float
    distance: float | None = None


@dataclass(frozen=True)
class GroundObserver:
    """A fixed point: north, east, down [m] from the reference point (down = minus the altitude difference)."""

    name: str
    north: float
    east: float
    down: float


@dataclass(frozen=True)
class GeoReference:
    """The flat-earth reference point: latitude, longitude [rad], altitude [m]."""

    latitude: float
    longitude: float
    altitude: float


def geodetic_to_ned(latitude, longitude, altitude, ref: GeoReference):
    """Local north-east-down [m] of geodetic points about a reference point, flat-earth approximation.

    ``north = (lat - lat0) R_M``, ``east = (lon - lon0) R_N cos(lat0)``, ``down = -(alt - alt0)``, with the
    WGS-84 meridian radius ``R_M = a (1 - e^2) / (1 - e^2 sin^2 lat0)^1.5`` and prime-vertical radius
    ``R_N = a / sqrt(1 - e^2 sin^2 lat0)`` at the reference latitude (the tangent plane, linearised). Angles in
    radians. The earth's surface drops below the tangent plane by about d^2 / (2 R) at a distance d (0.08 m at
    1 km, 7.8 m at 10 km), which this approximation ignores: meant for observers within a few km of the
    reference point, the range of a cockpit noise advisory.
    """
    s = math.sin(ref.latitude)
    den = 1.0 - WGS84_E2 * s * s
    r_m = WGS84_A * (1.0 - WGS84_E2) / den**1.5
    r_n = WGS84_A / math.sqrt(den)
    lon = np.asarray(longitude, dtype=float)
    dlon = (lon - ref.longitude + math.pi) % (2.0 * math.pi) - math.pi  # across the antimeridian
    north = (np.asarray(latitude, dtype=float) - ref.latitude) * r_m
    east = dlon * r_n * math.cos(ref.latitude)
    down = -(np.asarray(altitude, dtype=float) - ref.altitude)
    return north, east, down


def _r1(a):
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, s], -1), np.stack([z, -s, c], -1)], -2)


def _r2(a):
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, z, -s], -1), np.stack([z, o, z], -1), np.stack([s, z, c], -1)], -2)


def _r3(a):
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, s, z], -1), np.stack([-s, c, z], -1), np.stack([z, z, o], -1)], -2)


_P = np.diag([-1.0, 1.0, -1.0])


def earth_to_tpp(*, pitch, tpp_tilt, heading=0.0, roll=0.0, b1=0.0):
    """Direction-cosine matrices (..., 3, 3) from earth NED to the table's TPP axes (module docstring).

    pitch theta, roll phi, heading psi of the body [rad]; ``tpp_tilt`` = theta_S + a1, the TPP tilted back from
    the body waterline [rad] (``service.qsam.TablePoint.tpp_tilt``); b1 the lateral flapping [rad].
    """
    pitch, tpp_tilt, heading, roll, b1 = np.broadcast_arrays(*(np.asarray(x, float) for x in
                                                               (pitch, tpp_tilt, heading, roll, b1)))
    c_bi = _r1(roll) @ _r2(pitch) @ _r3(heading)
    return _P @ _r1(b1) @ _r2(tpp_tilt) @ c_bi


def to_sphere(vec_tpp):
    """(azimuth [0, 2 pi), elevation [-pi/2, pi/2], length) of vectors (..., 3) in TPP table axes."""
    v = np.asarray(vec_tpp, dtype=float)
    r = np.linalg.norm(v, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        el = np.arcsin(np.clip(v[..., 2] / r, -1.0, 1.0))
    az = np.mod(np.arctan2(v[..., 1], v[..., 0]), 2.0 * np.pi)
    return az, el, r


def flight_direction_vector(azimuth, elevation, track):
    """Unit vector (..., 3) in NED of a direction at ``azimuth`` from the flight direction ``track`` (heading of
    the flight path over the earth, from north) and ``elevation`` above the horizon [rad]."""
    a = np.asarray(track, float) + np.asarray(azimuth, float)
    e = np.asarray(elevation, float)
    return np.stack(np.broadcast_arrays(np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), -np.sin(e)), -1)


@dataclass(frozen=True)
class ObserverGeometry:
    """Observers seen from the rotor, arrays (n_samples, n_observers): azimuth, elevation [rad] on the table sphere,
    distance [m]; for ground points also the image point below a flat ground (``image_*``, NaN for directions);
    ``ground`` (n_observers,) bool; ``names``; ``path_distance`` the length |R| of the sound's path from the hub
    at emission [m] (= ``distance`` unless the co-moving lookup of :func:`observer_geometry` is used)."""

    names: tuple
    ground: np.ndarray
    azimuth: np.ndarray
    elevation: np.ndarray
    distance: np.ndarray
    image_azimuth: np.ndarray
    image_elevation: np.ndarray
    image_distance: np.ndarray
    path_distance: np.ndarray


def _comoving(r, vel, c):
    """P = R - V |R| / c (see :func:`observer_geometry`), rows of (n, 3) [m]."""
    if vel is None or c is None:
        return r
    return r - vel * (np.linalg.norm(r, axis=-1, keepdims=True) / c)


def observer_geometry(observers, *, pitch, tpp_tilt, b1=0.0, heading=0.0, roll=0.0, track=None, position=None,
                      default_distance=math.nan, ground_down=None, velocity=None,
                      speed_of_sound=None) -> ObserverGeometry:
    """Azimuth, elevation and distance on the table sphere of every observer at every sample.

    Parameters
    ----------
    observers : sequence of DirectionObserver / GroundObserver
    pitch, tpp_tilt, b1, heading, roll : array_like (n,)
        Body attitude and TPP tilt [rad] (see :func:`earth_to_tpp`).
    track : array_like (n,), optional
        Horizontal direction of the flight path from north [rad]; the heading by default (no sideslip, no crab).
    position : array_like (n, 3), optional
        Hub position north, east, down [m] from the reference point (needed for ground points).
    default_distance : float
        Distance [m] reported for directions without one (the table's reference radius: no propagation).
    ground_down : float, optional
        The flat ground's "down" coordinate [m] (minus its altitude above the reference point) for the image
        points of a ground reflection; None: no image.
    velocity : array_like (n, 3), optional
        The rotor's velocity relative to the air, NED [m/s], with ``speed_of_sound`` c [m/s]: a ground point at
        R (from the hub, at emission) hears what the table's observer moving with the hub hears at
        P = R - V |R| / c (the same emission geometry: R = P + V T, T = |R| / c), so its direction and distance
        on the table sphere are those of P. None: P = R.
    """
    c = earth_to_tpp(pitch=pitch, tpp_tilt=tpp_tilt, heading=heading, roll=roll, b1=b1)
    c = c.reshape(-1, 3, 3)
    n = c.shape[0]
    trk = np.broadcast_to(np.asarray(heading if track is None else track, float), (n,)) if n else np.zeros(0)
    pos = None if position is None else np.broadcast_to(np.asarray(position, float), (n, 3))
    vel = None if velocity is None else np.broadcast_to(np.nan_to_num(np.asarray(velocity, float)), (n, 3))
    a0 = speed_of_sound
    k = len(observers)
    az, el, dist = (np.full((n, k), np.nan) for _ in range(3))
    iaz, iel, idist = (np.full((n, k), np.nan) for _ in range(3))
    path = dist.copy()
    ground = np.zeros(k, dtype=bool)
    for j, ob in enumerate(observers):
        if isinstance(ob, DirectionObserver):
            d = flight_direction_vector(ob.azimuth, ob.elevation, trk)
            az[:, j], el[:, j], _ = to_sphere(np.einsum("nij,nj->ni", c, d))
            dist[:, j] = default_distance if ob.distance is None else ob.distance
        else:
            ground[j] = True
            if pos is None:
                continue
            target = np.array([ob.north, ob.east, ob.down])
            path[:, j] = np.linalg.norm(target - pos, axis=-1)
            az[:, j], el[:, j], dist[:, j] = to_sphere(np.einsum("nij,nj->ni", c, _comoving(target - pos, vel, a0)))
            if ground_down is not None:
                image = np.array([ob.north, ob.east, 2.0 * ground_down - ob.down])
                iaz[:, j], iel[:, j], idist[:, j] = to_sphere(np.einsum("nij,nj->ni", c,
                                                                        _comoving(image - pos, vel, a0)))
    path = np.where(ground[None, :], path, dist)
    return ObserverGeometry(tuple(o.name for o in observers), ground, az, el, dist, iaz, iel, idist, path)


def _mul(a, b):
    return [[a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j] for j in range(3)] for i in range(3)]


def _r1s(a):
    c, s = math.cos(a), math.sin(a)
    return [[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]]


def _r2s(a):
    c, s = math.cos(a), math.sin(a)
    return [[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]]


def _r3s(a):
    c, s = math.cos(a), math.sin(a)
    return [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]


def _sphere1(c, v):
    x = c[0][0] * v[0] + c[0][1] * v[1] + c[0][2] * v[2]
    y = c[1][0] * v[0] + c[1][1] * v[1] + c[1][2] * v[2]
    z = c[2][0] * v[0] + c[2][1] * v[1] + c[2][2] * v[2]
    r = math.sqrt(x * x + y * y + z * z)
    if r == 0.0:
        return math.nan, math.nan, 0.0
    if math.isnan(r):  # an unknown position: no direction (as to_sphere; min/max would make the elevation 90 deg)
        return math.nan, math.nan, math.nan
    return math.atan2(y, x) % (2.0 * math.pi), math.asin(max(-1.0, min(1.0, z / r))), r


def _comoving1(r, vel, c):
    if vel is None or c is None:
        return r
    d = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]) / c
    return (r[0] - vel[0] * d, r[1] - vel[1] * d, r[2] - vel[2] * d)


def observer_geometry_one(observers, *, pitch, tpp_tilt, b1=0.0, heading=0.0, roll=0.0, track=None, position=None,
                          default_distance=math.nan, ground_down=None, velocity=None,
                          speed_of_sound=None) -> ObserverGeometry:
    """:func:`observer_geometry` for one sample on Python floats (the live path: no numpy per observer).

    Same rotation chain and conventions; arrays of the result are (1, n_observers). Tested against
    :func:`observer_geometry` (tests/test_observers.py).
    """
    c = _mul(_mul(_mul([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]], _r1s(b1)), _r2s(tpp_tilt)),
             _mul(_mul(_r1s(roll), _r2s(pitch)), _r3s(heading)))  # fmt: skip
    trk = float(heading if track is None else track)
    nan = math.nan
    cols = []  # per observer: az, el, distance, image az, el, distance, path length
    ground = []
    pos = None
    if position is not None:
        pos = [float(x) for x in (position if isinstance(position, tuple) else np.asarray(position, float).ravel())[:3]]
    vel = None
    if velocity is not None and speed_of_sound is not None:
        v3 = velocity if isinstance(velocity, tuple) else np.asarray(velocity, float).ravel()
        vel = [float(x) if math.isfinite(float(x)) else 0.0 for x in v3[:3]]
    for ob in observers:
        if isinstance(ob, DirectionObserver):
            a, e = trk + ob.azimuth, ob.elevation
            d = (math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), -math.sin(e))
            az, el, _ = _sphere1(c, d)
            dist = default_distance if ob.distance is None else ob.distance
            cols.append((az, el, dist, nan, nan, nan, dist))
            ground.append(False)
            continue
        ground.append(True)
        if pos is None:
            cols.append((nan,) * 7)
            continue
        r = (ob.north - pos[0], ob.east - pos[1], ob.down - pos[2])
        image = (nan, nan, nan)
        if ground_down is not None:
            im = (ob.north - pos[0], ob.east - pos[1], 2.0 * ground_down - ob.down - pos[2])
            image = _sphere1(c, _comoving1(im, vel, speed_of_sound))
        cols.append((*_sphere1(c, _comoving1(r, vel, speed_of_sound)), *image,
                     math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])))
    out = np.array(cols, dtype=float).reshape(len(observers), 7).T[:, None, :]  # (7, 1, k)
    return ObserverGeometry(tuple(o.name for o in observers), np.array(ground, dtype=bool), out[0], out[1], out[2],
                            out[3], out[4], out[5], out[6])
