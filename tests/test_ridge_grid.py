"""Ridge-aligned grids (docs/table-format.md, "Ridge-aligned grids"): the second axis is the offset
delta = alpha_TPP - s(mu, C_T) from the zero-inflow angle s = min(atan(C_T / (2 mu^2)), cap).

Real builds of tiny grids (tests/test_build.py's TINY_POINT: a 30 deg sphere, a few hundredths of a second a
point) into real HDF5 files, read with the real reader; the CLI in subprocesses for the resume test.
"""

from __future__ import annotations

import json
import math
import signal

import numpy as np
import pytest

from tests.test_build import (
    TINY,
    TINY_POINT,
    assert_same_tables,
    grid_file,
    kill_build_when,
    one_line_error,
    run_build,
)

h5py = pytest.importorskip("h5py", reason="h5py (extra 'table') is needed to read the tables")

MU = (0.1, 0.25)
OFFSET_DEG = (-3.0, 1.5)
CT_NOM = (0.8, 1.3)
RIDGE = f"""name = "tiny-ridge"
[axes]
mu = {list(MU)}
alpha_offset_deg = {list(OFFSET_DEG)}
ct_over_nominal = {list(CT_NOM)}
""" + TINY_POINT


def s_ridge(mu: float, ct: float, cap_deg: float = 15.0) -> float:
    """The zero-inflow angle [rad], written out here (not the module's function)."""
    return math.radians(cap_deg) if mu <= 0 else min(math.atan(ct / (2.0 * mu * mu)), math.radians(cap_deg))


@pytest.fixture(scope="module")
def ridge(tmp_path_factory):
    d = tmp_path_factory.mktemp("ridge")
    g = grid_file(d, RIDGE)
    cp, s = run_build("--grid", g, "--out", d / "ridge.h5", "--workers", "1")
    assert cp.returncode == 0, cp.stderr
    return g, d / "ridge.h5", s


def test_the_nodes_are_computed_and_returned_at_their_own_alpha_tpp(ridge, bell):
    from tablegen.build import load_grid
    from tablegen.rotor.tpp import tpp_condition
    from tablegen.table import open_table

    g, path, summary = ridge
    assert summary["points_ok"] == 8 and summary["points_failed"] == 0
    with h5py.File(path, "r") as f:
        assert f.attrs["alpha_axis"] == "alpha_offset" and f.attrs["ridge_cap_rad"] == pytest.approx(math.radians(15))
        assert "axes/alpha_offset" in f and "axes/alpha_tpp" not in f
    with open_table(path) as t:
        assert t.alpha_axis == "alpha_offset" and t.alpha_tpp is None
        np.testing.assert_allclose(np.degrees(t.alpha_offset), OFFSET_DEG)
        np.testing.assert_allclose(t.ct / t.attrs["nominal_ct"], CT_NOM)
        for i, mu in enumerate(MU):
            for j, dd in enumerate(OFFSET_DEG):
                for k in range(len(CT_NOM)):
                    ct = float(t.ct[k])
                    alpha = s_ridge(mu, ct) + math.radians(dd)
                    assert t.node_alpha_tpp[i, j, k] == pytest.approx(alpha, abs=1e-12)
                    # the point was computed at its own alpha_TPP: its stored rotor state is that state's
                    cond = tpp_condition(bell, mu, alpha, ct, float(t.attrs["density_kg_m3"]))
                    assert t.state_arrays["lambda_tpp"][i, j, k] == pytest.approx(float(cond.lambda_tpp), rel=1e-9)
                    r = t.sphere(mu, alpha, ct, metric="bvispl_db")
                    assert r.side == (0, 0, 0) and not r.outside_envelope
                    assert np.array_equal(r.values, t.point(i, j, k, "bvispl_db"))
                    assert r.alpha_tpp == pytest.approx(alpha, abs=1e-12)
        # the alpha_TPP of the nodes moves along each column: this is not a plain grid
        assert np.ptp(np.degrees(t.node_alpha_tpp[0, 0])) > 4.0
    grid = load_grid(g, bell)
    assert grid.ridge and np.array_equal(grid.node_alpha_tpp(), t.node_alpha_tpp)


def test_lookups_between_nodes_are_trilinear_in_mu_offset_and_ct(ridge):
    from tablegen.table import open_table

    _, path, _ = ridge
    rng = np.random.default_rng(3)
    with open_table(path) as t:
        corner = {(i, j, k): t.point(i, j, k, "oaspl_db").astype(np.float64) for i in range(2) for j in range(2)
                  for k in range(2)}  # fmt: skip
        states = []
        for _ in range(6):
            fm, fd, fc = rng.uniform(0.05, 0.95, 3)
            mu = MU[0] + fm * (MU[1] - MU[0])
            ct = float(t.ct[0] + fc * (t.ct[1] - t.ct[0]))
            alpha = s_ridge(mu, ct) + math.radians(OFFSET_DEG[0] + fd * (OFFSET_DEG[1] - OFFSET_DEG[0]))
            want = sum((fm if i else 1 - fm) * (fd if j else 1 - fd) * (fc if k else 1 - fc) * corner[i, j, k]
                       for i in range(2) for j in range(2) for k in range(2))  # fmt: skip
            r = t.sphere(mu, alpha, ct, metric="oaspl_db")
            assert not r.outside_envelope
            np.testing.assert_allclose(r.values, want, atol=1e-9)
            # trilinear in alpha_TPP itself would differ (the columns are sheared): the test can fail
            states.append((mu, alpha, ct))
        # the replay's vectorised path and the cell errors follow the same axis
        mu, alpha, ct = (np.array(v) for v in zip(*states, strict=True))
        az = rng.uniform(0, 2 * math.pi, (mu.size, 3))
        el = rng.uniform(-1.2, 1.2, (mu.size, 3))
        d = t.directions(az, el)
        ms, outside, failed = t.harmonics_series(mu, alpha, ct, d)
        assert not outside.any() and not failed.any()
        for n in range(mu.size):
            one = t.harmonics(mu[n], alpha[n], ct[n], az[n], el[n]).values
            np.testing.assert_allclose(ms[n], one, rtol=2e-5)


def test_clamping_is_outside_the_offsets_covered_at_that_mu_and_ct(ridge):
    from tablegen.table import open_table

    _, path, _ = ridge
    with open_table(path) as t:
        ct = float(t.ct[0])
        s = s_ridge(0.2, ct)
        inside = t.level(0.2, s + math.radians(1.0), ct, 0.0, 0.0)
        above = t.level(0.2, s + math.radians(1.6), ct, 0.0, 0.0)
        below = t.level(0.2, s + math.radians(-3.2), ct, 0.0, 0.0)
        assert inside.side == (0, 0, 0) and above.side == (0, 1, 0) and below.side == (0, -1, 0)
        assert above.outside == {"alpha_tpp": 1} and above.alpha_tpp == pytest.approx(s + math.radians(1.5))
        edge = t.level(0.2, s + math.radians(1.5), ct, 0.0, 0.0)
        assert above.values == edge.values
        # a state above the C_T axis: C_T clamped first, the offset taken from s at the clamped C_T
        hi = t.level(0.2, s_ridge(0.2, float(t.ct[1])), 1.5 * float(t.ct[1]), 0.0, 0.0)
        assert hi.side == (0, 0, 1) and hi.ct == float(t.ct[1])
        # the same alpha_TPP is inside at one mu and outside at another: the covered range moves with mu
        a = s_ridge(0.25, ct)
        assert t.level(0.25, a, ct, 0.0, 0.0).side[1] == 0 and t.level(0.1, a, ct, 0.0, 0.0).side[1] == -1
        _, out, _ = t.harmonics_series(np.array([0.25, 0.1]), np.array([a, a]), np.array([ct, ct]),
                                       t.directions(np.zeros((2, 1)), np.zeros((2, 1))))  # fmt: skip
        assert out.tolist() == [False, True]


def test_each_ridge_point_is_stored_with_the_columns_reused_thickness_at_its_own_alpha(ridge, bell):
    """The build's rule, exactly: the column's thickness is computed at its middle C_T's node and reused, at
    its own alpha_TPP, by every point of the column (the stored levels are those of that rule to the codes'
    rounding)."""
    from dataclasses import replace

    from tablegen.build import load_grid
    from tablegen.point import table_point, thickness_field
    from tablegen.rotor.tpp import tpp_condition
    from tablegen.table import open_table

    g, path, _ = ridge
    grid = load_grid(g, bell)
    with open_table(path) as t:
        for i in range(2):
            for j in range(2):
                mid = tpp_condition(bell, grid.mu[i], float(t.node_alpha_tpp[i, j, 0]), float(t.ct[0]), 1.225)
                th = thickness_field(bell, mid, None, grid.settings, grid.speed_of_sound)
                for k in range(2):
                    a = float(t.node_alpha_tpp[i, j, k])
                    res = table_point(bell, grid.mu[i], a, float(t.ct[k]), rho=1.225,
                                      speed_of_sound=grid.speed_of_sound, settings=grid.settings,
                                      thickness=replace(th, alpha_tpp=a))  # fmt: skip
                    for m in ("bvispl_db", "oaspl_db"):
                        direct = np.maximum(res.grid(m), 0.0)
                        direct[:, 0], direct[:, -1] = direct[:, 0].mean(), direct[:, -1].mean()
                        assert np.abs(t.point(i, j, k, m) - direct).max() <= 0.041, (i, j, k, m)


@pytest.mark.parametrize("mu", [0.08, 0.15, 0.3])
@pytest.mark.parametrize("ct_over_nominal", [0.6, 1.6])
def test_the_ridge_is_the_models_own_zero_inflow_angle(bell, mu, ct_over_nominal):
    """s(mu, C_T) = atan(C_T / (2 mu^2)) (seed eqs. D.11, D.14 with lambda_TPP = 0) against the model's own
    condition there (tablegen.rotor.tpp): lambda_TPP within 1 % of the induced inflow, and of opposite signs
    1 deg either side (the net inflow changes sign across the ridge)."""
    from tablegen.build import nominal_ct
    from tablegen.rotor.tpp import tpp_condition
    from tablegen.table import ridge_angle

    ct = ct_over_nominal * nominal_ct(bell, 1.225)
    s = float(ridge_angle(mu, ct, math.radians(30.0)))
    assert s == pytest.approx(s_ridge(mu, ct, 30.0), abs=1e-15)
    lam = [float(tpp_condition(bell, mu, s + d, ct, 1.225).lambda_tpp) for d in (-math.radians(1), 0.0,
                                                                                 math.radians(1))]  # fmt: skip
    li = float(tpp_condition(bell, mu, s, ct, 1.225).lambda_i)
    assert abs(lam[1]) <= 0.01 * abs(li), (lam, li)
    assert lam[0] * lam[2] < 0


@pytest.mark.parametrize("mu", [0.1, 0.3, 0.4])
def test_the_reused_thickness_along_a_ridge_column_stays_small(mu, bell):
    """At the table's point resolution (on a 30 deg sphere, for speed: the error is per direction), the
    thickness of the column's middle C_T reused at the column's ends (C_T 0.6 and 1.6 x nominal, alpha_TPP
    moved by up to 5.4 deg at mu 0.1) against each end computed with its own: at most 0.35 dB on the loud
    directions (BVISPL >= 80 dB, OASPL >= 85 dB at r_ref; measured on the 5 deg sphere at mu 0.05-0.40, delta
    -3 and 0 deg: <= 0.17 dB at mu 0.1, 0.07 at 0.2, 0.18 at 0.3, 0.32 at 0.4, where alpha_TPP moves by only
    0.2-0.4 deg: there the rest of the rotor state's change with C_T, which a plain grid's columns share too,
    is presumably most of it)."""
    from dataclasses import replace

    from tablegen.build import nominal_ct
    from tablegen.point import PointSettings, table_point, thickness_field
    from tablegen.rotor.tpp import tpp_condition

    s = PointSettings(sphere_step_deg=30.0)
    ct0 = nominal_ct(bell, 1.225)
    cts = (0.6 * ct0, ct0, 1.6 * ct0)
    alphas = [s_ridge(mu, ct) for ct in cts]
    th = thickness_field(bell, tpp_condition(bell, mu, alphas[1], cts[1], 1.225), None, s, 340.294)
    worst, n_loud = 0.0, 0
    for k in (0, 2):
        kw = {"rho": 1.225, "speed_of_sound": 340.294, "settings": s}
        own = table_point(bell, mu, alphas[k], cts[k], **kw)
        re = table_point(bell, mu, alphas[k], cts[k], thickness=replace(th, alpha_tpp=alphas[k]), **kw)
        for m, lim in (("bvispl_db", 80.0), ("oaspl_db", 85.0)):
            loud = own.grid(m) >= lim
            n_loud += int(loud.sum())
            if loud.any():
                worst = max(worst, float(np.abs(own.grid(m) - re.grid(m))[loud].max()))
    assert n_loud > 20 and worst <= 0.35, (worst, n_loud)


def test_a_plain_grid_builds_the_plain_layout(tmp_path, bell):
    """No ridge attribute, /axes/alpha_tpp, and the look-up trilinear in alpha_TPP itself."""
    from tablegen.table import open_table

    g = grid_file(tmp_path, TINY)
    cp, _ = run_build("--grid", g, "--out", tmp_path / "plain.h5", "--workers", "1")
    assert cp.returncode == 0, cp.stderr
    with h5py.File(tmp_path / "plain.h5", "r") as f:
        assert "alpha_axis" not in f.attrs and "ridge_cap_rad" not in f.attrs and "axes/alpha_offset" not in f
    with open_table(tmp_path / "plain.h5") as t:
        assert t.alpha_axis == "alpha_tpp" and t.ridge_cap is None and t.alpha_offset is None
        corner = {(i, j, k): t.point(i, j, k).astype(np.float64) for i in range(2) for j in range(2) for k in range(2)}
        fm, fa, fc = 0.3, 0.6, 0.45
        mu = t.mu[0] + fm * (t.mu[1] - t.mu[0])
        alpha = t.alpha_tpp[0] + fa * (t.alpha_tpp[1] - t.alpha_tpp[0])
        ct = t.ct[0] + fc * (t.ct[1] - t.ct[0])
        want = sum((fm if i else 1 - fm) * (fa if j else 1 - fa) * (fc if k else 1 - fc) * corner[i, j, k]
                   for i in range(2) for j in range(2) for k in range(2))  # fmt: skip
        np.testing.assert_allclose(t.sphere(mu, alpha, ct).values, want, atol=1e-9)


def test_info_shows_the_offset_axis_and_the_alpha_tpp_covered(ridge, capsys):
    from tablegen.cli import main

    _, path, _ = ridge
    assert main(["info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert set(info["axes"]) == {"mu", "alpha_offset", "ct", "azimuth", "elevation"}
    assert info["alpha_axis"] == "alpha_offset" and info["ridge"]["cap_deg"] == pytest.approx(15.0)
    by = info["ridge"]["alpha_tpp_deg_by_mu"]
    assert [b["mu"] for b in by] == list(MU) and by[0]["min_deg"] > by[1]["min_deg"]  # s falls with mu
    assert main(["info", str(path)]) == 0
    assert "ridge-aligned" in capsys.readouterr().out


BAD_RIDGE = {
    "both second axes": ("alpha_tpp_deg = [0.0]\nalpha_offset_deg = [0.0]\n", "exactly one of alpha_tpp_deg and "
                         "alpha_offset_deg"),
    "cap without offsets": ("alpha_tpp_deg = [0.0]\nridge_cap_deg = 10\n", "axes.ridge_cap_deg: 10 without "
                            "axes.alpha_offset_deg"),
    "cap out of range": ("alpha_offset_deg = [0.0]\nridge_cap_deg = 40\n", "axes.ridge_cap_deg: 40; expected a cap "
                         "of the zero-inflow angle in (0, 30] deg"),
    "cap not a number": ('alpha_offset_deg = [0.0]\nridge_cap_deg = "15"\n', "axes.ridge_cap_deg: '15'; expected a "
                         "number"),
    "offsets descending": ("alpha_offset_deg = [1.0, -1.0]\n", "axes.alpha_offset_deg: 1 followed by -1; expected "
                           "strictly increasing"),
    "no second axis": ("", "axes.alpha_tpp_deg missing; expected a list (or alpha_offset_deg"),
}  # fmt: skip


def test_nodes_beyond_the_models_range_are_computed_at_its_edge_and_states_beyond_it_flagged(tmp_path, bell):
    """A cap of 30 deg with offsets down to -45 deg: the nodes s + delta beyond +-30 deg are computed at
    +-30 deg (clipped, the model's range, tablegen.rotor.tpp.ALPHA_MAX); a state beyond +-30 deg is read at the
    edge and flagged outside, per call and vectorised."""
    from tablegen.rotor.tpp import ALPHA_MAX, tpp_condition
    from tablegen.table import NODE_ALPHA_LIMIT, open_table

    assert NODE_ALPHA_LIMIT == pytest.approx(float(ALPHA_MAX), abs=1e-15)
    g = grid_file(tmp_path, """name = "clip"
[axes]
mu = [0.06, 0.3]
alpha_offset_deg = [-45.0, 0.0, 10.0]
ridge_cap_deg = 30
ct_over_nominal = [0.8, 1.3]
""" + TINY_POINT)
    cp, summary = run_build("--grid", g, "--out", tmp_path / "clip.h5", "--workers", "1")
    assert cp.returncode == 0, cp.stderr
    assert summary["points_ok"] == 12
    with open_table(tmp_path / "clip.h5") as t:
        nodes = np.degrees(t.node_alpha_tpp)
        want = np.clip([[[s_ridge(mu, float(c), 30.0) * 180 / math.pi + d for c in t.ct] for d in (-45, 0, 10)]
                        for mu in (0.06, 0.3)], -30.0, 30.0)  # fmt: skip
        np.testing.assert_allclose(nodes, want, atol=1e-9)
        assert nodes.min() == pytest.approx(-30.0) and nodes.max() == pytest.approx(30.0)  # both edges used
        i, j, k = (int(v) for v in np.argwhere(np.isclose(nodes, -30.0))[0])
        cond = tpp_condition(bell, float(t.mu[i]), math.radians(-30.0), float(t.ct[k]), 1.225)
        assert t.state_arrays["lambda_tpp"][i, j, k] == pytest.approx(float(cond.lambda_tpp), rel=1e-9)
        ct = float(t.ct[0])
        edge = t.level(0.3, -NODE_ALPHA_LIMIT, ct, 0.0, 0.0)
        beyond = t.level(0.3, math.radians(-34.0), ct, 0.0, 0.0)
        inside = t.level(0.3, math.radians(-29.0), ct, 0.0, 0.0)
        assert beyond.side == (0, -1, 0) and beyond.values == edge.values and edge.side == (0, 0, 0)
        assert inside.side == (0, 0, 0) and beyond.alpha_tpp == pytest.approx(-NODE_ALPHA_LIMIT)
        _, out, _ = t.harmonics_series(np.array([0.3, 0.3, 0.3]), np.radians([-34.0, -29.0, 31.0]),
                                       np.full(3, ct), t.directions(np.zeros((3, 1)), np.zeros((3, 1))))  # fmt: skip
        assert out.tolist() == [True, False, True]


@pytest.mark.parametrize("case", sorted(BAD_RIDGE))
def test_a_bad_ridge_grid_is_one_line(case, tmp_path, capsys):
    axes, expect = BAD_RIDGE[case]
    mu = "[0.0, 0.1]" if "mu 0" in case else "[0.1]"
    g = grid_file(tmp_path, f"[axes]\nmu = {mu}\n{axes}ct_over_nominal = [1.0]\n")
    line = one_line_error(capsys, "--grid", g, "--out", tmp_path / "x.h5")
    assert expect in line and str(g) in line, line
    assert list(tmp_path.iterdir()) == [g]  # nothing written


RESUME = """name = "ridge-resume"
[axes]
mu = [0.05, 0.15, 0.25]
alpha_offset_deg = [-4.0, 0.0, 2.0, 6.0]
ridge_cap_deg = 12
ct_over_nominal = [0.9, 1.1]
""" + TINY_POINT.replace("n_span_loads = 6", "n_span_loads = 16")


def test_a_killed_ridge_build_resumes_to_the_same_table(tmp_path):
    g = grid_file(tmp_path, RESUME)
    out = tmp_path / "resume.h5"
    parts = tmp_path / "resume.h5.parts"
    returncode, _ = kill_build_when(g, out, 2)
    assert returncode == -signal.SIGKILL, "the build finished before it could be killed"
    done = len(list(parts.glob("u*.npz")))
    assert 2 <= done < 12 and not out.exists()
    cp, s = run_build("--grid", g, "--out", out, "--workers", "2")
    assert cp.returncode == 0, cp.stderr
    assert s["units_reused"] == done and s["units_computed"] == 12 - done and s["points_ok"] == 24
    assert not parts.exists()
    cp, _ = run_build("--grid", g, "--out", tmp_path / "straight.h5", "--workers", "1")
    assert cp.returncode == 0, cp.stderr
    assert_same_tables(out, tmp_path / "straight.h5")
    with h5py.File(out, "r") as f:
        assert f.attrs["ridge_cap_rad"] == pytest.approx(math.radians(12.0))


def test_a_unit_file_of_another_ridge_column_is_computed_again(tmp_path, bell):
    """The unit file's alpha_TPP per point is checked: a column's file put in another column's place (same
    offset index, another mu) is refused and computed again."""
    from tablegen.build import Unit, _expect, _manifest, _read_unit, _save_unit, compute_unit, load_grid

    g = grid_file(tmp_path, RIDGE)
    grid = load_grid(g, bell)
    nodes = grid.node_alpha_tpp()

    def unit(i, j):
        return Unit(i, j, float(grid.mu[i]), float(grid.alpha_tpp[j]), tuple(float(c) for c in grid.ct), bell,
                    grid.settings, grid.density, grid.speed_of_sound,
                    node_alpha_tpp=tuple(float(x) for x in nodes[i, j]))  # fmt: skip

    expect = _expect(_manifest("aircraft", grid), grid)
    res = compute_unit(unit(0, 1))
    assert res["node_alpha_tpp"].tolist() == list(unit(0, 1).node_alpha_tpp)
    _save_unit(tmp_path, "u0000_0001", res, expect.fingerprint)
    d, why = _read_unit(tmp_path / "u0000_0001.npz", unit(0, 1), expect)
    assert d is not None and why == ""
    moved = {**res, "node_alpha_tpp": np.asarray(nodes[1, 1])}
    _save_unit(tmp_path, "u0000_0001", moved, expect.fingerprint)
    d, why = _read_unit(tmp_path / "u0000_0001.npz", unit(0, 1), expect)
    assert d is None and "alpha_TPP values of its ridge-aligned column" in why
