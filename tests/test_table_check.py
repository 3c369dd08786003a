"""The table knows its own error (docs/table-format.md, "The table's own error"): a grid file's ``[check]``
adds check points to the build, computed as work units in the same crash-safe store (and resumed like the
grid's units); the assembled table's interpolation is compared with them, and the largest error per grid
cell is stored, returned with every look-up and listed by ``tablegen info``.

Real components: the real ``tablegen build`` (a subprocess, killed with SIGKILL for the resume), the table
point pipeline for an independent direct level, real HDF5. Tiny grids (tests/test_build.py's TINY_POINT).
"""

from __future__ import annotations

import json
import math
import signal

import numpy as np
import pytest

from .test_build import BELL, TINY_POINT, datasets, grid_file, kill_build_when, run_build

h5py = pytest.importorskip("h5py", reason="h5py (extra 'table') is needed for the tables")

from tablegen.table import open_table  # noqa: E402

AXES = """[axes]
mu = [0.1, 0.25]
alpha_tpp_deg = [-3.0, 4.5]
ct_over_nominal = [0.8, 1.3]
"""
CHECK = """[check]
points = 3
seed = 7
cell_centres = true
directions = 40
"""
CHECKED = 'name = "checked"\n' + AXES + CHECK + TINY_POINT
PLAIN = 'name = "checked"\n' + AXES + TINY_POINT


@pytest.fixture(scope="module")
def checked(tmp_path_factory):
    d = tmp_path_factory.mktemp("checked")
    g = grid_file(d, CHECKED)
    cp, s = run_build("--grid", g, "--out", d / "checked.h5", "--workers", "1")
    assert cp.returncode == 0, cp.stderr
    return d / "checked.h5", s


def test_the_check_points_measure_the_tables_own_interpolation_error(checked, bell):
    """Each check point's direct levels are the pipeline's at its state and directions (recomputed here for
    one of them); the stored cell error is the largest |table - direct| over the loud directions, recomputed
    here from the reader's own look-ups; every look-up in that cell returns it."""
    from tablegen.point import Directions, PointSettings, table_point
    from tablegen.wake.loads import WakeOptions

    out, s = checked
    assert s["check_points"] == 4 and s["units_total"] == 4 + 4 and s["points_ok"] == 8
    with h5py.File(out, "r") as f:
        settings = json.loads(f.attrs["check_json"])
        assert settings["points"] == 3 and settings["cell_centres"] is True and settings["directions"] == 40
        p = {k: f[f"check/points/{k}"][...] for k in ("mu", "alpha_tpp", "ct", "azimuth", "elevation", "status")}
        direct = {m: f[f"check/points/direct/{m}"][...] for m in ("bvispl_db", "oaspl_db")}
        cells = {m: f[f"check/cells/{m}"][...] for m in ("bvispl_db", "oaspl_db", "count")}
        ct0 = float(f.attrs["nominal_ct"])
    assert np.all(p["status"] == 1) and p["azimuth"].shape == (4, 40)
    # the first check point is the only cell's centre; the others lie inside the grid
    assert (p["mu"][0], p["ct"][0] / ct0) == (pytest.approx(0.175), pytest.approx(1.05))
    assert np.all((p["mu"] >= 0.1) & (p["mu"] <= 0.25)) and len(set(p["mu"].tolist())) == 4
    # one check point's direct levels from the pipeline itself (its own thickness noise)
    tiny = PointSettings(sphere_step_deg=30, n_tau_thickness=64, n_t_thickness=256, n_tau_loading=64,
                         n_t_loading=256, n_tau_bvi=64, n_t_bvi=256, n_span_thickness=4, n_span_loads=6, n_chord=2,
                         wake=WakeOptions(turns=1, dpsi=math.radians(10), wake_dpsi=math.radians(10)))  # fmt: skip
    c = 2
    ref = table_point(bell, float(p["mu"][c]), float(p["alpha_tpp"][c]), float(p["ct"][c]), settings=tiny,
                      directions=Directions.of(p["azimuth"][c], p["elevation"][c], 20.0 * bell.rotor.radius))
    for m in ("bvispl_db", "oaspl_db"):
        want = np.maximum(np.asarray(getattr(ref.levels["total"], m)), 0.0).astype(np.float32)
        # (the build ran in another process: the FW-H kernel's sums may run in another order there)
        np.testing.assert_allclose(direct[m][c], want, rtol=0, atol=0.01)
    assert cells["count"].shape == (1, 1, 1) and int(cells["count"][0, 0, 0]) == 4
    with open_table(out) as t:
        loud = {"bvispl_db": 80.0, "oaspl_db": 85.0}
        for m in ("bvispl_db", "oaspl_db"):
            worst = -1.0
            for k in range(4):
                look = t.level(p["mu"][k], p["alpha_tpp"][k], p["ct"][k], p["azimuth"][k], p["elevation"][k], metric=m)
                e = np.abs(look.values - direct[m][k])[direct[m][k] >= loud[m]]
                worst = max(worst, float(e.max()) if e.size else -1.0)
            assert worst > 0.0, f"no loud direction of {m}: the test would measure nothing"
            assert cells[m][0, 0, 0] == pytest.approx(worst, abs=1e-4)
        r = t.harmonics(0.2, 0.01, 0.0035, 1.0, -0.3)
        assert r.interp_error_db == pytest.approx({m: float(cells[m][0, 0, 0]) for m in ("bvispl_db", "oaspl_db")})
        report = t.check_report()
    assert report["points"] == 4 and report["cells_checked"] == 1 and report["above_limits"][0]["cell"] == [0, 0, 0]
    assert s["check"]["max_error_db"] == report["max_error_db"]


def test_info_lists_the_cells_the_build_found_above_the_limits(checked):
    from tests.conftest import run_cli

    out, _ = checked
    with h5py.File(out, "r") as f:
        b, o = float(f["check/cells/bvispl_db"][0, 0, 0]), float(f["check/cells/oaspl_db"][0, 0, 0])
    assert b > 1.5 or o > 1.0  # the tiny grid is far too coarse: its one cell is above the limits
    p = run_cli("info", str(out))
    assert p.returncode == 0, p.stderr
    assert "cells above the limits (BVISPL 1.5 dB, OASPL 1 dB): 1:" in p.stdout
    assert f"cell (0, 0, 0): mu 0.1..0.25, alpha_TPP -3..4.5 deg, C_T 0.8..1.3 x nominal: BVISPL {b:.2f} dB, " \
           f"OASPL {o:.2f} dB (4 check points)" in p.stdout  # fmt: skip
    p = run_cli("info", str(out), "--json")
    c = json.loads(p.stdout)["check"]
    assert c["above_limits"][0]["bvispl_db"] == pytest.approx(b) and c["points_ok"] == 4


def test_the_check_does_not_change_the_table_and_a_grid_without_it_builds_as_before(checked, tmp_path):
    """The grid's datasets of a build with [check] are those of the same grid without it, bit for bit; without
    [check] there is no /check, no check_json, and look-ups return NaN errors."""
    out, _ = checked
    g = grid_file(tmp_path, PLAIN)
    cp, s = run_build("--grid", g, "--out", tmp_path / "plain.h5", "--workers", "1")
    assert cp.returncode == 0, cp.stderr
    assert s["check_points"] == 0 and s["check"] is None and s["units_total"] == 4
    a, b = datasets(out), datasets(tmp_path / "plain.h5")
    grid_keys = {k for k in a if not k.startswith("check/")}
    assert grid_keys == set(b) and any(k.startswith("check/cells/") for k in a)
    for k in b:
        assert np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k
    with open_table(tmp_path / "plain.h5") as t:
        assert t.check is None and "check_json" not in t.attrs
        assert all(math.isnan(v) for v in t.level(0.2, 0.0, 0.0035, 0.0, 0.0).interp_error_db.values())


def test_check_points_are_units_a_killed_build_resumes(tmp_path):
    """Check points go through the grid's crash-safe unit store: killed with SIGKILL once some were written,
    the same build reuses them, computes a damaged one again, and gives the table of a build straight through."""
    from tablegen.build import build_table

    g = grid_file(tmp_path, CHECKED.replace("points = 3", "points = 4").replace("directions = 40", "directions = 10"))
    out, parts = tmp_path / "resume.h5", tmp_path / "resume.h5.parts"
    returncode, _ = kill_build_when(g, out, 2, pattern="c*.npz", workers=1, timeout=120, poll=0.002)
    assert returncode == -signal.SIGKILL, "the build finished before it could be killed"
    done = sorted(parts.glob("c*.npz"))
    assert 2 <= len(done) < 5 and len(list(parts.glob("u*.npz"))) == 4 and not out.exists()
    victim = done[0]
    raw = bytearray(victim.read_bytes())
    raw[len(raw) // 2] ^= 0x10
    victim.write_bytes(bytes(raw))
    log = []
    s = build_table(BELL, g, out, workers=1, progress=False, log=log.append)
    assert s.units_reused == 4 + len(done) - 1 and s.units_damaged == 1, log
    assert s.units_computed == 5 - len(done) + 1 and s.check_points == 5
    assert any(victim.name in line and "computing it again" in line for line in log), log
    build_table(BELL, g, tmp_path / "straight.h5", workers=1, progress=False, log=lambda m: None)
    a, b = datasets(out), datasets(tmp_path / "straight.h5")
    assert a.keys() == b.keys() and "check/cells/bvispl_db" in a
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k


def test_check_units_are_deterministic_and_inside_the_grid(bell, tmp_path):
    from tablegen.build import check_units, load_grid

    grid = load_grid(grid_file(tmp_path, CHECKED.replace("points = 3", "points = 50")), bell)
    a, b = check_units(grid, bell), check_units(grid, bell)
    assert len(a) == 51 and [u.name for u in a[:2]] == ["c000000", "c000001"]
    assert all((x.mu, x.alpha_tpp, x.ct, x.azimuth) == (y.mu, y.alpha_tpp, y.ct, y.azimuth)
               for x, y in zip(a, b, strict=True))  # fmt: skip
    mu = np.array([u.mu for u in a[1:]])
    ct = np.array([u.ct for u in a[1:]]) / grid.nominal_ct
    assert mu.min() >= 0.1 and mu.max() <= 0.25 and ct.min() >= 0.8 and ct.max() <= 1.3
    el = np.concatenate([u.elevation for u in a])
    # uniform over the sphere: sin(elevation) uniform, so half the directions within 30 deg of the horizon
    assert abs(np.mean(np.abs(el) < math.radians(30.0)) - 0.5) < 0.05
    assert load_grid(grid_file(tmp_path, PLAIN, "plain.toml"), bell).check is None
