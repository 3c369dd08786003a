"""The quick grid (configs/grids/quick.toml) covers the states the README's main job, ``qsam demo``, flies: the
seed's §5.3 cyclic climb (4425 N m) mapped to table points (service.qsam) lies inside the grid's μ, α_TPP and
C_T ranges at every sample, so that none of its levels is clamped to an edge of the table."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pymavlink")


def test_the_demo_flight_lies_inside_the_quick_grid(cyclic_climb_tlog):
    from service.cli import build_parser
    from service.qsam import QsamModel, map_states
    from service.state import build_state
    from service.telemetry import read_log
    from tablegen.aircraft import load_aircraft
    from tablegen.build import load_grid

    assert build_parser().parse_args(["demo"]).maneuver == "cyclic-climb-4425"  # the flight the fixture simulates
    aircraft = load_aircraft()
    grid = load_grid("quick", aircraft)
    st = build_state(read_log(cyclic_climb_tlog), aircraft=aircraft)
    tp = map_states(QsamModel.from_aircraft(aircraft), rho=st.density, u=st.u, w=st.w, q=st.q, fx=st.fx, fz=st.fz,
                    omega=st.omega, theta0=st.theta0, B1=st.B1)  # fmt: skip
    ok = ~np.asarray(tp.outside_model)
    assert ok.sum() > 200
    mu, alpha, ct = (np.asarray(x)[ok] for x in (tp.mu, tp.alpha_tpp, tp.ct))
    # the demo flies C_T up to 1.32 x nominal and alpha_TPP -2.9..+3.2 deg at mu 0.17-0.19
    assert ct.max() > 1.25 * grid.nominal_ct
    for name, v, axis in (("mu", mu, grid.mu), ("alpha_TPP", alpha, grid.alpha_tpp), ("C_T", ct, grid.ct)):
        assert axis[0] < v.min() and v.max() < axis[-1], (name, v.min(), v.max(), axis[0], axis[-1])
