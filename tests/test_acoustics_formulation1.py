"""Formulation 1A vs an independent brute-force Formulation 1 on a panelled rotor in forward flight.

Formulation 1 (Farassat, NASA/TM-2007-214853, eqs. 24 and 30):

    4π p_T(x, t) = ∂/∂t Σ [ρ0 v_n dS / (r (1 − M_r))]_ret
    4π p_L(x, t) = (1/c) ∂/∂t Σ [F_r / (r (1 − M_r))]_ret + Σ [F_r / (r² (1 − M_r))]_ret

evaluated here observer-time dominant (Newton solve of the retarded time for every observer time, panel
and stencil point), with the panel velocity from a finite difference of the rigid-body position and the
∂/∂t at fixed x taken by a second-order central difference of step h outside the sum. The difference to
1A must fall as h² (issue 3 acceptance: "difference shrinking at the expected order").
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tablegen.acoustics import (
    Blade,
    BladeMotion,
    Medium,
    Rotor,
    hub_observers,
    hub_velocity_tpp,
    rotor_noise,
    strip_loads,
)
from tablegen.acoustics.geometry import blade_rotation, loading_points, surface_panels

MED = Medium()
C = MED.speed_of_sound


def _rotor():
    blade = Blade.linear(radius=2.0, root_cutout=0.2, chord=0.15, thickness_ratio=0.12, twist=-0.15, n_span=6)
    motion = BladeMotion(a0=0.04, a1=0.02, b1=-0.01, theta0=0.12, A1=0.01, B1=0.03)
    return Rotor(blade, 2, omega=110.0, motion=motion, hub_velocity=hub_velocity_tpp(45.0, -0.08))


def _state(rotor, pts_b, blade_index, tau):
    """Rigid-body positions (n_pts, n_k, 3) of blade-frame points pts_b (n_pts, 3) at times tau (n_pts, n_k)."""
    psi = abs(rotor.omega) * tau + 2 * np.pi * blade_index / rotor.n_blades
    q = blade_rotation(rotor, psi)
    return np.einsum("pkij,pj->pki", q, pts_b) + tau[..., None] * rotor.hub_velocity


def _retarded(rotor, pts_b, b, x, t):
    """Newton solve of t − τ − |x − y(τ)|/c = 0 for every point; returns τ, y, v (finite difference)."""
    tau = np.full(pts_b.shape[0], t - np.linalg.norm(x) / C)
    eps = 1e-6 * rotor.period
    k = np.array([-2.0, -1.0, 0.0, 1.0, 2.0]) * eps

    def kin(tt):
        ys = _state(rotor, pts_b, b, tt[:, None] + k)
        v = (8 * (ys[:, 3] - ys[:, 1]) - (ys[:, 4] - ys[:, 0])) / (12 * eps)
        return ys[:, 2], v

    for _ in range(40):
        y, v = kin(tau)
        rv = x - y
        r = np.linalg.norm(rv, axis=1)
        f = t - tau - r / C
        fp = -1.0 + np.einsum("pi,pi->p", rv / r[:, None], v) / C
        step = f / fp
        tau = tau - step
        if np.abs(step).max() < 1e-14 * rotor.period:
            break
    y, v = kin(tau)
    return tau, y, v


def _formulation1(rotor, loads_on_blade, x0, vel, t_obs, h):
    """Brute-force Formulation 1 thickness and loading pressure at moving observers."""
    cen, area, _strip, _tw = surface_panels(rotor.blade, n_chord=4)
    lp = loading_points(rotor, 8)  # only for the blade-frame loading-point layout
    b_lp = np.stack([rotor.blade.r, np.zeros_like(rotor.blade.r), np.zeros_like(rotor.blade.r)], -1)
    weight = lp.weight
    frame_rotor = dataclasses.replace(rotor, motion=dataclasses.replace(rotor.motion, theta0=0.0, A1=0.0, B1=0.0))
    out_t = np.zeros((len(x0), t_obs.size))
    out_l = np.zeros_like(out_t)
    for o in range(len(x0)):
        for j, t in enumerate(t_obs):
            x = x0[o] + vel * t  # ∂/∂t is taken at this fixed point
            gt = []
            gl = []
            for s in (-1, 1):
                te = t + s * h
                acc_t = 0.0
                acc_l = 0.0
                for b in range(rotor.n_blades):
                    tau, y, v = _retarded(rotor, cen, b, x, te)
                    psi = abs(rotor.omega) * tau + 2 * np.pi * b / rotor.n_blades
                    a_vec = np.einsum("pij,pj->pi", blade_rotation(rotor, psi), area)
                    rv = x - y
                    r = np.linalg.norm(rv, axis=1)
                    mr = np.einsum("pi,pi->p", rv / r[:, None], v) / C
                    acc_t += np.sum(MED.density * np.einsum("pi,pi->p", v, a_vec) / (r * (1 - mr)))
                    tau, y, v = _retarded(rotor, b_lp, b, x, te)
                    psi = abs(rotor.omega) * tau + 2 * np.pi * b / rotor.n_blades
                    qf = blade_rotation(frame_rotor, psi)
                    f_blade = loads_on_blade[:, 0, None] * qf[:, :, 2] - loads_on_blade[:, 1, None] * qf[:, :, 1]
                    f_fluid = -weight[:, None] * f_blade
                    rv = x - y
                    r = np.linalg.norm(rv, axis=1)
                    mr = np.einsum("pi,pi->p", rv / r[:, None], v) / C
                    fr = np.einsum("pi,pi->p", rv / r[:, None], f_fluid)
                    acc_l += np.array([np.sum(fr / (C * r * (1 - mr))), np.sum(fr / (r * r * (1 - mr)))])
                gt.append(acc_t)
                gl.append(acc_l)
            out_t[o, j] = (gt[1] - gt[0]) / (2 * h) / (4 * np.pi)
            out_l[o, j] = ((gl[1][0] - gl[0][0]) / (2 * h) + 0.5 * (gl[1][1] + gl[0][1])) / (4 * np.pi)
    return out_t, out_l


@pytest.mark.slow
def test_formulation_1a_matches_brute_force_formulation_1_at_second_order():
    rotor = _rotor()
    ns = rotor.blade.n_span
    lift = 300.0 * rotor.blade.r / rotor.blade.radius
    drag = np.full(ns, 12.0)
    loads = strip_loads(lift, drag)
    obs = hub_observers(np.radians([180.0, 90.0, 250.0]), np.radians([0.0, -35.0, 20.0]), 3 * 2.0,
                        rotor.hub_velocity, rotor.radius)  # fmt: skip
    n_t = 32
    res = rotor_noise(rotor, obs, loads, n_tau=1024, n_t=n_t, n_chord=4, medium=MED)
    t_obs = np.arange(n_t) * rotor.period / n_t
    p1a_t = res.sources["thickness"].pressure
    p1a_l = res.sources["loading"].pressure
    errs = []
    for h in (rotor.period / 256, rotor.period / 512):
        pt, pl = _formulation1(rotor, np.stack([lift, drag], -1), obs.position, rotor.hub_velocity, t_obs, h)
        errs.append((np.abs(pt - p1a_t).max() / np.abs(p1a_t).max(), np.abs(pl - p1a_l).max() / np.abs(p1a_l).max()))
    errs = np.array(errs)
    ratio = errs[0] / errs[1]
    assert np.all(errs[1] < 0.01)
    assert np.all((ratio > 3.3) & (ratio < 4.8)), (errs, ratio)
