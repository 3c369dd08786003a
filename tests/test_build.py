"""``tablegen build`` (tablegen.build): what it writes (docs/table-format.md), resume after SIGKILL, failed
points, executors that agree bit for bit, and bad input.

Real components throughout (the table-point pipeline, h5py, real subprocesses, a real Dask cluster) on tiny
grids: a 30 deg sphere and small sample counts (grid key ``[point]``), so that one point takes a few
hundredths of a second.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import signal
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

from tablegen.cli import main
from tablegen.errors import InputRangeError

h5py = pytest.importorskip("h5py", reason="h5py (extra 'table') is needed to read the tables")

REPO = Path(__file__).resolve().parents[1]
BELL = REPO / "configs" / "bell206b3.toml"

TINY_POINT = """
[point]
sphere_step_deg = 30
n_tau_thickness = 64
n_t_thickness = 256
n_tau_loading = 64
n_t_loading = 256
n_tau_bvi = 64
n_t_bvi = 256
n_span_thickness = 4
n_span_loads = 6
n_chord = 2

[point.wake]
turns = 1
dpsi_deg = 10
wake_dpsi_deg = 10
"""

TINY = """name = "tiny"
[axes]
mu = [0.1, 0.25]
alpha_tpp_deg = [-3.0, 4.5]
ct_over_nominal = [0.8, 1.3]
""" + TINY_POINT


def grid_file(tmp_path, text, name="grid.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def run_build(*args, timeout=120.0):
    """The real ``tablegen build`` program in a subprocess; returns (CompletedProcess, summary dict or None)."""
    cp = subprocess.run([sys.executable, "-m", "tablegen.cli", "build", "--quiet", "--json", *map(str, args)],
                        capture_output=True, text=True, timeout=timeout, cwd=REPO)  # fmt: skip
    summary = json.loads(cp.stdout.strip().splitlines()[-1]) if cp.returncode == 0 else None
    return cp, summary


def datasets(path) -> dict:
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda n, o: out.__setitem__(n, o[...]) if isinstance(o, h5py.Dataset) else None)
    return out


def _digests_but_the_time(attr) -> dict:
    d = json.loads(attr)
    d["digests"].pop("/@created_utc")
    return d


def assert_same_tables(a, b):
    """Every dataset bit-identical (NaN where NaN) and every attribute equal but the creation time (and its
    checksum, in checksums_json)."""
    da, db = datasets(a), datasets(b)
    assert da.keys() == db.keys()
    for k in da:
        assert da[k].dtype == db[k].dtype, k
        assert np.array_equal(da[k], db[k], equal_nan=da[k].dtype.kind == "f"), k
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        assert set(fa.attrs) == set(fb.attrs)
        for k in fa.attrs:
            if k == "checksums_json":
                assert _digests_but_the_time(fa.attrs[k]) == _digests_but_the_time(fb.attrs[k])
            elif k != "created_utc":
                assert np.array_equal(fa.attrs[k], fb.attrs[k]), k


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny grid built once in this process's CLI subprocess, one worker (no process pool)."""
    d = tmp_path_factory.mktemp("tiny")
    g = grid_file(d, TINY)
    cp, s = run_build("--grid", g, "--out", d / "tiny.h5", "--workers", "1")
    assert cp.returncode == 0, cp.stderr
    return g, d / "tiny.h5", s


def test_table_layout_round_trip(tiny, bell):
    """Every axis, attribute and dataset of the table as docs/table-format.md (format version 3) says, and one
    point equal to the pipeline's own result computed here (thickness of the column's middle C_T) to within
    half the quantisation step: 0.04 dB for the total, 0.25 dB for the per-source split."""
    from tablegen.atmosphere import isa
    from tablegen.point import PointSettings, table_point, thickness_field
    from tablegen.rotor.tpp import tpp_condition
    from tablegen.table import decode_sphere
    from tablegen.wake.loads import WakeOptions

    gpath, out, summary = tiny
    assert summary["points_ok"] == 8 and summary["points_failed"] == 0 and summary["units_computed"] == 4
    assert not Path(str(out) + ".parts").exists()  # the work folder is removed
    atm = isa(0.0)
    rho = float(atm.density)
    r = bell.rotor
    ct0 = bell.airframe.mass * 9.80665 / (rho * math.pi * r.radius**2 * (r.omega * r.radius) ** 2)
    settings = PointSettings(sphere_step_deg=30, n_tau_thickness=64, n_t_thickness=256, n_tau_loading=64,
                             n_t_loading=256, n_tau_bvi=64, n_t_bvi=256, n_span_thickness=4, n_span_loads=6, n_chord=2,
                             wake=WakeOptions(turns=1, dpsi=math.radians(10), wake_dpsi=math.radians(10)))  # fmt: skip
    with h5py.File(out, "r") as f:
        a = f.attrs
        assert a["format"] == "qsam-table" and a["format_version"] == 3 and bool(a["complete"]) is True
        assert list(a["harmonic_sources"]) == ["total"] and "check_json" not in a and "check" not in f
        assert a["aircraft_name"] == "Bell 206B-3"
        assert a["aircraft_toml"] == BELL.read_text(encoding="utf-8")
        assert a["aircraft_sha256"] == hashlib.sha256(BELL.read_bytes()).hexdigest()
        assert a["grid_name"] == "tiny" and a["grid_toml"] == gpath.read_text(encoding="utf-8")
        assert json.loads(a["point_settings_json"]) == json.loads(json.dumps(settings.to_dict()))
        assert a["reference_radius_m"] == pytest.approx(20 * r.radius)
        assert a["density_kg_m3"] == pytest.approx(1.225, rel=1e-6)
        assert a["speed_of_sound_m_s"] == pytest.approx(340.294, rel=1e-5)
        assert a["n_blades"] == 2 and a["bpf_hz"] == pytest.approx(2 * r.omega / (2 * math.pi))
        assert a["rotor_radius_m"] == pytest.approx(r.radius) and a["tip_speed_m_s"] == pytest.approx(r.tip_speed)
        assert a["nominal_ct"] == pytest.approx(ct0, rel=1e-12)
        assert list(a["sources"]) == ["total", "thickness", "loading", "bvi"]
        assert list(a["metrics"]) == ["oaspl_db", "lf_db", "bvispl_db", "oaspl_dba"] and a["n_harmonics"] == 40
        bands = json.loads(a["bands_json"])
        assert bands["lf_db"] == [1, 6] and bands["bvispl_db"] == [6, 40] and "61672" in bands["oaspl_dba"]
        ax = f["axes"]
        assert np.array_equal(ax["mu"][...], [0.1, 0.25]) and ax["mu"].attrs["unit"] == "1"
        assert np.allclose(ax["alpha_tpp"][...], np.radians([-3.0, 4.5]), rtol=0, atol=1e-15)
        assert ax["alpha_tpp"].attrs["unit"] == "rad"
        assert np.allclose(ax["ct"][...], [0.8 * ct0, 1.3 * ct0], rtol=1e-12) and ax["ct"].attrs["unit"] == "1"
        assert np.allclose(ax["azimuth"][...], np.radians(np.arange(0, 360, 30)), atol=1e-12)
        assert np.allclose(ax["elevation"][...], np.radians(np.arange(-90, 91, 30)), atol=1e-12)
        assert ax["azimuth"].attrs["unit"] == "rad" and ax["elevation"].attrs["unit"] == "rad"
        shape = (2, 2, 2, 12, 7)
        steps = {"total": 0.08, "thickness": 0.5, "loading": 0.5, "bvi": 0.5}
        for src in ("total", "thickness", "loading", "bvi"):
            for m, unit in (("oaspl_db", "dB"), ("lf_db", "dB"), ("bvispl_db", "dB"), ("oaspl_dba", "dBA")):
                d = f[f"levels/{src}/{m}"]
                assert d.shape == shape and d.dtype == np.uint16 and d.attrs["unit"] == unit
                assert d.attrs["encoding"] == "qsam-db-u16-azimuth-delta-zigzag"
                assert d.attrs["step_db"] == steps[src] and d.attrs["offset_db"] == 0.0
                assert d.chunks == (1, 1, 1, 12, 7) and d.compression == "gzip" and d.compression_opts == 6
                assert d.shuffle
            assert (f"harmonics/{src}" in f) == (src == "total")  # the per-source harmonics only on request
        h = f["harmonics/total"]
        assert h.shape == (*shape, 40) and h.dtype == np.uint16 and h.attrs["unit"] == "dB"
        assert h.attrs["step_db"] == 0.08 and h.chunks == (1, 1, 1, 12, 7, 40) and h.compression == "gzip"
        st = f["state"]
        units = {"lambda_tpp": "1", "lambda_i": "1", "theta0": "rad", "A1": "rad", "B1": "rad", "a0": "rad",
                 "airspeed": "m/s", "thrust": "N", "miss_distance": "m"}  # fmt: skip
        for name, unit in units.items():
            assert st[name].shape == (2, 2, 2) and st[name].dtype == np.float64 and st[name].attrs["unit"] == unit
        assert st["status"].dtype == np.int8 and np.all(st["status"][...] == 1)
        reasons = st["reason"].asstr()[...]
        assert reasons.shape == (2, 2, 2) and all(x == "" for x in reasons.ravel())
        # one point, (mu, alpha, C_T) index (1, 0, 1), from the pipeline itself
        mu, alpha, ct = 0.25, math.radians(-3.0), float(ax["ct"][1])
        c = float(atm.speed_of_sound)
        th = thickness_field(bell, tpp_condition(bell, mu, alpha, float(ax["ct"][0]), rho), None, settings, c)
        ref = table_point(bell, mu, alpha, ct, rho=rho, speed_of_sound=c, settings=settings, thickness=th, catch=True)
        for src in ("total", "thickness", "loading", "bvi"):
            for m in ("oaspl_db", "lf_db", "bvispl_db", "oaspl_dba"):
                got = decode_sphere(f[f"levels/{src}/{m}"][1, 0, 1], steps[src])
                want = np.maximum(ref.grid(m, src).astype(np.float32), 0.0)  # below 0 dB: the reader's floor
                assert np.max(np.abs(got - want)) <= 0.5 * steps[src] + 2e-5, (src, m)
        got = decode_sphere(f["harmonics/total"][1, 0, 1], 0.08)
        ms = ref.levels["total"].harmonic_ms.reshape(12, 7, 40).astype(np.float32).astype(np.float64)
        want = np.maximum(10.0 * np.log10(np.maximum(ms, 1e-30) / 4e-10), 0.0)
        assert np.max(np.abs(got - want)) <= 0.04 + 2e-5
        assert st["thrust"][1, 0, 1] == ref.state.thrust and st["theta0"][1, 0, 1] == ref.state.theta0
        # integrity (docs/table-format.md, "Integrity"): a CRC-32 per point sphere, and of everything else
        for src in ("total", "thickness", "loading", "bvi"):
            for key in [f"levels/{src}/{m}" for m in ("oaspl_db", "lf_db", "bvispl_db", "oaspl_dba")] + (
                    ["harmonics/total"] if src == "total" else []):  # fmt: skip
                c = f[f"checksums/{key}"]
                assert c.shape == (2, 2, 2) and c.dtype == np.uint32
                data = f[key][...]
                for ijk in np.ndindex(2, 2, 2):
                    assert int(c[ijk]) == zlib.crc32(np.ascontiguousarray(data[ijk], dtype="<u2").tobytes()), key
        rec = json.loads(a["checksums_json"])
        assert rec["algorithm"] == "crc32"
        want = {"/@" + k for k in a if k != "checksums_json"}
        want |= {"/axes/" + n for n in ("mu", "alpha_tpp", "ct", "azimuth", "elevation")}
        want |= {"/state/" + n for n in (*units, "status", "reason")} | {"/axes/mu@unit", "/levels/total/lf_db@unit"}
        assert want <= set(rec["digests"]) and not any(k.startswith(("/levels/", "/harmonics/")) and "@" not in k
                                                       for k in rec["digests"])  # fmt: skip
        assert rec["digests"]["/axes/mu"] == f"{zlib.crc32(b'<f8(2,)' + ax['mu'][...].astype('<f8').tobytes()):08x}"
        assert st["airspeed"][1, 0, 1] == pytest.approx(0.25 * r.tip_speed / math.cos(alpha))


def test_local_processes_and_a_dask_cluster_equal_the_single_process_build(tiny, tmp_path):
    """--workers 2 (process pool, one numba thread each) and --scheduler (Dask LocalCluster, 2 worker
    processes) give the same table, bit for bit, as one process with the multi-threaded kernel."""
    gpath, ref, _ = tiny
    cp, s = run_build("--grid", gpath, "--out", tmp_path / "pool.h5", "--workers", "2")
    assert cp.returncode == 0, cp.stderr
    assert s["executor"] == "2 local processes"
    assert_same_tables(ref, tmp_path / "pool.h5")
    distributed = pytest.importorskip("dask.distributed", reason="dask[distributed] (extra 'cluster') not installed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc:
        cp, s = run_build("--grid", gpath, "--out", tmp_path / "dask.h5", "--scheduler", lc.scheduler_address)
    assert cp.returncode == 0, cp.stderr
    assert s["executor"].startswith("dask") and s["units_computed"] == 4
    assert_same_tables(ref, tmp_path / "dask.h5")


def test_a_failing_point_is_stored_with_its_reason_and_the_build_goes_on(tmp_path):
    """At 11 km and ISA-60 K (c = 251 m/s) the Bell 206B-3's advancing tip at mu = 0.3 is supersonic
    ((1 + 0.3) x 208 m/s = 270 m/s): those points fail in the FW-H model, the hover column does not."""
    g = grid_file(tmp_path, """name = "cold"
[axes]
mu = [0.0, 0.3]
alpha_tpp_deg = [0.0, 5.0]
ct_over_nominal = [1.0]
[atmosphere]
altitude_m = 11000
isa_dt = -60
""" + TINY_POINT)
    cp, s = run_build("--grid", g, "--out", tmp_path / "cold.h5", "--workers", "1")
    assert cp.returncode == 0, cp.stderr
    assert s["points_ok"] == 2 and s["points_failed"] == 2
    with h5py.File(tmp_path / "cold.h5", "r") as f:
        assert f.attrs["speed_of_sound_m_s"] == pytest.approx(250.9, abs=0.1)
        assert bool(f.attrs["complete"])
        status = f["state/status"][...]
        reason = f["state/reason"].asstr()[...]
        assert np.array_equal(status[:, :, 0], [[1, 1], [2, 2]])
        assert reason[0, 0, 0] == "" and "Mach number" in reason[1, 0, 0] and "Mach number" in reason[1, 1, 0]
    from tablegen.table import decode_sphere, open_table

    with h5py.File(tmp_path / "cold.h5", "r") as f:
        for src in ("total", "thickness", "loading", "bvi"):
            lv = f[f"levels/{src}/oaspl_db"]
            for ijk in np.ndindex(2, 2, 1):  # a failed point: code 65535 (NaN) everywhere
                v = decode_sphere(lv[ijk], 0.5)
                assert np.all(np.isnan(v)) if ijk[0] == 1 else np.all(np.isfinite(v))
        assert np.all(np.isnan(decode_sphere(f["harmonics/total"][1, 0, 0], 0.08)))
    with open_table(tmp_path / "cold.h5") as t:
        assert np.all(np.isnan(t.point(1, 1, 0))) and np.all(np.isfinite(t.point(0, 1, 0)))
    with h5py.File(tmp_path / "cold.h5", "r") as f:
        assert np.all(np.isnan(f["state/thrust"][1])) and np.all(np.isfinite(f["state/thrust"][0]))


RESUME = """name = "resume"
[axes]
mu = [0.05, 0.15, 0.25]
alpha_tpp_deg = [-4.0, 0.0, 2.0, 6.0]
ct_over_nominal = [0.9, 1.1]
""" + TINY_POINT.replace("n_span_loads = 6", "n_span_loads = 16")


def group_alive(pgid: int) -> list[int]:
    """Live (not zombie) processes of a process group, from /proc."""
    alive = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            rest = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(rest[2]) == pgid and rest[0] not in ("Z", "X"):
            alive.append(int(stat.parent.name))
    return alive


def kill_build_when(grid, out, n_files: int, *, pattern: str = "u*.npz", workers: int = 2, timeout: float = 90.0,
                    poll: float = 0.01, grace: float = 10.0) -> tuple[int | None, list]:
    """Run the real ``tablegen build --grid grid --out out`` in its own process group and SIGKILL it once its
    work folder holds ``n_files`` files matching ``pattern``; wait up to ``grace`` s for the group (the pool's
    workers see their parent gone and exit: 1 s watchdog), then kill what is left. Returns the build's return
    code and the processes that outlived it (killed since)."""
    out = Path(out)
    parts = out.with_name(out.name + ".parts")
    cmd = [sys.executable, "-m", "tablegen.cli", "build", "--quiet", "--json", "--grid", str(grid), "--out", str(out),
           "--workers", str(workers)]  # fmt: skip
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # fmt: skip
    try:
        deadline = time.monotonic() + timeout
        while proc.poll() is None and time.monotonic() < deadline:
            if parts.is_dir() and len(list(parts.glob(pattern))) >= n_files:
                proc.send_signal(signal.SIGKILL)
                break
            time.sleep(poll)
        proc.wait(timeout=30)
    finally:
        deadline = time.monotonic() + grace
        while group_alive(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        leftover = group_alive(proc.pid)
        if leftover:
            os.killpg(proc.pid, signal.SIGKILL)
    return proc.returncode, leftover


def test_sigkill_then_the_same_command_resumes_and_recomputes_only_what_was_missing(tmp_path):
    g = grid_file(tmp_path, RESUME)
    out = tmp_path / "resume.h5"
    parts = tmp_path / "resume.h5.parts"
    returncode, leftover = kill_build_when(g, out, 2)
    assert returncode == -signal.SIGKILL, "the build finished before it could be killed"
    assert not leftover, "worker processes outlived the killed build"
    done = len(list(parts.glob("u*.npz")))
    assert 2 <= done < 12 and not out.exists()

    # another configuration (the grid text changed) is refused, nothing is touched
    g2 = grid_file(tmp_path, RESUME.replace('name = "resume"', 'name = "other"'), "other.toml")
    cp, _ = run_build("--grid", g2, "--out", out)
    assert cp.returncode == 2
    line = cp.stderr.strip().splitlines()[-1]
    assert "another configuration" in line and "grid_sha256" in line and "--force" in line, cp.stderr
    assert len(list(parts.glob("u*.npz"))) == done

    # a unit file cut short (a disk that lost its tail) is recomputed, a stale temporary file is removed
    victim = sorted(parts.glob("u*.npz"))[0]
    victim.write_bytes(victim.read_bytes()[:1000])
    (parts / f".{victim.name}.999.tmp").write_bytes(b"partial")
    cp, s = run_build("--grid", g, "--out", out, "--workers", "2")
    assert cp.returncode == 0, cp.stderr
    assert s["units_reused"] == done - 1 and s["units_computed"] == 12 - done + 1 and s["points_ok"] == 24
    assert not parts.exists()
    cp, _ = run_build("--grid", g, "--out", tmp_path / "straight.h5", "--workers", "1")
    assert cp.returncode == 0, cp.stderr
    assert_same_tables(out, tmp_path / "straight.h5")


# ------------------------------------------------------------------------------------------------ bad input


def one_line_error(capsys, *argv) -> str:
    code = main(["build", "--quiet", *map(str, argv)])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


BAD_GRIDS = {
    "unknown axis key": ("[axes]\nmus = [0.1]\nalpha_tpp_deg = [0.0]\nct = [0.004]\n", "unknown key 'mus'"),
    "unknown top key": ('nmae = "x"\n[axes]\nmu = [0.1]\nalpha_tpp_deg = [0.0]\nct = [0.004]\n',
                        "unknown key 'nmae'"),
    "unknown point key": ("[axes]\nmu = [0.1]\nalpha_tpp_deg = [0.0]\nct = [0.004]\n[point]\nsphere_stp = 30\n",
                          "[point]: unknown key 'sphere_stp'"),
    "empty axis": ("[axes]\nmu = []\nalpha_tpp_deg = [0.0]\nct = [0.004]\n",
                   "axes.mu: []; expected a non-empty list"),
    "descending axis": ("[axes]\nmu = [0.1]\nalpha_tpp_deg = [5.0, 0.0]\nct = [0.004]\n",
                        "axes.alpha_tpp_deg: 5 followed by 0; expected strictly increasing"),
    "repeated axis": ("[axes]\nmu = [0.1]\nalpha_tpp_deg = [0.0]\nct_over_nominal = [1.0, 1.0]\n",
                      "axes.ct_over_nominal: 1 followed by 1; expected strictly increasing"),
    "mu out of range": ("[axes]\nmu = [0.1, 0.5]\nalpha_tpp_deg = [0.0]\nct = [0.004]\n",
                        "axes.mu: 0.5; expected values in [0, 0.45]"),
    "alpha out of range": ("[axes]\nmu = [0.1]\nalpha_tpp_deg = [-40.0, 0.0]\nct = [0.004]\n",
                           "axes.alpha_tpp_deg: -40; expected values in [-30, 30]"),
    "ct and ct_over_nominal": ("[axes]\nmu = [0.1]\nalpha_tpp_deg = [0.0]\nct = [0.004]\nct_over_nominal = [1.0]\n",
                               "exactly one of ct and ct_over_nominal"),
    "bad point setting": ("[axes]\nmu = [0.1]\nalpha_tpp_deg = [0.0]\nct = [0.004]\n[point]\nsphere_step_deg = 7\n",
                          "sphere_step_deg: 7.0; expected a divisor of 180"),
    "point setting type": ("[axes]\nmu = [0.1]\nalpha_tpp_deg = [0.0]\nct = [0.004]\n[point]\nn_t_bvi = 1024.5\n",
                           "point.n_t_bvi: 1024.5; expected an integer"),
    "unknown check key": ("[axes]\nmu = [0.1]\nalpha_tpp_deg = [0.0]\nct = [0.004]\n[check]\npoint = 3\n",
                          "[check]: unknown key 'point'"),
    "check points type": ("[axes]\nmu = [0.1]\nalpha_tpp_deg = [0.0]\nct = [0.004]\n[check]\npoints = 2.5\n",
                          "check.points: 2.5; expected an integer"),
    "negative check points": ("[axes]\nmu = [0.1]\nalpha_tpp_deg = [0.0]\nct = [0.004]\n[check]\npoints = -1\n",
                              "check.points: -1; expected an integer 0..100000"),
    "no check points": ("[axes]\nmu = [0.1]\nalpha_tpp_deg = [0.0]\nct = [0.004]\n[check]\nseed = 3\n",
                        "[check]: no check points"),
    "check directions": ("[axes]\nmu = [0.1]\nalpha_tpp_deg = [0.0]\nct = [0.004]\n[check]\npoints = 2\n"
                         "directions = 0\n", "check.directions: 0; expected an integer 1..10000"),
    "table key": ("[axes]\nmu = [0.1]\nalpha_tpp_deg = [0.0]\nct = [0.004]\n[table]\nsource_harmonic = true\n",
                  "[table]: unknown key 'source_harmonic'"),
    "table value": ("[axes]\nmu = [0.1]\nalpha_tpp_deg = [0.0]\nct = [0.004]\n[table]\nsource_harmonics = 1\n",
                    "table.source_harmonics: 1; expected true or false"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(BAD_GRIDS))
def test_bad_grid_is_one_line_naming_key_value_and_expectation(case, tmp_path, capsys):
    text, expect = BAD_GRIDS[case]
    g = grid_file(tmp_path, text)
    line = one_line_error(capsys, "--grid", g, "--out", tmp_path / "x.h5")
    assert expect in line and str(g) in line, line
    assert list(tmp_path.iterdir()) == [g]  # nothing written


def test_unknown_grid_name_and_unwritable_output(tmp_path, capsys):
    line = one_line_error(capsys, "--grid", "nosuchgrid", "--out", tmp_path / "x.h5")
    assert "'nosuchgrid' is neither a grid file nor a shipped grid name" in line and "quick" in line
    g = grid_file(tmp_path, TINY)
    blocker = tmp_path / "afile"
    blocker.write_text("not a folder")
    line = one_line_error(capsys, "--grid", g, "--out", blocker / "x.h5")
    assert f"--out: directory {str(blocker)!r} does not exist" in line
    line = one_line_error(capsys, "--grid", g, "--out", tmp_path / "no" / "such" / "x.h5")
    assert f"--out: directory {str(tmp_path / 'no' / 'such')!r} does not exist" in line
    assert not (tmp_path / "no").exists()
    line = one_line_error(capsys, "--grid", g, "--out", tmp_path / "x.csv")
    assert "expected a file name ending in .h5" in line


def test_an_existing_output_is_not_overwritten_without_force(tiny, tmp_path, capsys):
    gpath, ref, _ = tiny
    before = ref.read_bytes()
    line = one_line_error(capsys, "--grid", gpath, "--out", ref)
    assert f"--out: {str(ref)!r} is a complete table already" in line and "--force" in line
    assert ref.read_bytes() == before and not Path(str(ref) + ".parts").exists()
    foreign = tmp_path / "notes.h5"
    foreign.write_text("my notes")
    line = one_line_error(capsys, "--grid", gpath, "--out", foreign)
    assert "exists and is not a complete Q-SAM table" in line and "--force" in line
    assert foreign.read_text() == "my notes"


def test_shipped_grids_cover_the_documented_ranges(bell):
    """configs/grids: quick (3 x 5 x 4) and default (ridge-aligned: mu 0-0.40, C_T 0.6-1.6 x nominal, every
    alpha_TPP of -15..+15 deg inside the offsets at every mu and C_T (from -14 deg where s is capped), nodes
    at most 0.5 deg apart over the ridge -4.5..+1.5 deg, mu at most 0.005 apart over 0.05-0.25), both at the
    default point settings, the default within the issue's budget (1 GB at about 106 kB a point: < 9400
    points)."""
    from tablegen.build import load_grid
    from tablegen.point import PointSettings
    from tablegen.table import ridge_angle

    q = load_grid("quick", bell)
    assert q.shape == (3, 5, 4) and q.settings == PointSettings() and not q.ridge
    d = load_grid("default", bell)
    assert d.settings == PointSettings() and d.ridge and d.n_points < 9400
    assert d.mu[0] == 0.0 and d.mu[-1] == pytest.approx(0.40)
    band = d.mu[(d.mu >= 0.05 - 1e-9) & (d.mu <= 0.25 + 1e-9)]
    assert band[0] == pytest.approx(0.05) and band[-1] == pytest.approx(0.25) and np.diff(band).max() <= 0.005 + 1e-9
    off = np.degrees(d.alpha_tpp)
    ridge = off[(off >= -4.5 - 1e-9) & (off <= 1.5 + 1e-9)]
    assert ridge[0] == pytest.approx(-4.5) and ridge[-1] == pytest.approx(1.5)
    assert np.all(np.diff(ridge) <= 0.5 + 1e-9) and np.diff(off).max() > 0.5  # coarser away from the ridge
    k = d.ct_over_nominal
    assert k[0] == pytest.approx(0.6) and k[-1] == pytest.approx(1.6)
    # alpha_TPP -15..+15 deg covered at every node mu and C_T (s + first offset <= -15, s + last offset >= +15)
    # except where s is at its 30 deg cap (hover, and mu < 0.06 at the highest C_T): from -14 deg there
    s = np.degrees(ridge_angle(d.mu[:, None], d.ct[None, :], d.ridge_cap))
    assert np.all(s + off[-1] >= 14.95) and np.all(s + off[0] <= -14.0 + 1e-9)  # 14.96 deg at mu 0.40, 0.6 x
    assert np.all((s + off[0] <= -15.0 + 1e-9) | (s >= 29.0))
    nodes = np.degrees(d.node_alpha_tpp())
    assert nodes.min() >= -30.0 - 1e-9 and nodes.max() <= 30.0 + 1e-9



def test_without_dask_the_scheduler_option_is_one_line_naming_the_extra(tiny, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import fails as if dask were not installed
    gpath, _, _ = tiny
    line = one_line_error(capsys, "--grid", gpath, "--out", tmp_path / "x.h5", "--scheduler", "tcp://127.0.0.1:1")
    assert "--scheduler" in line and "dask.distributed is not installed" in line and "qsam[cluster]" in line
    assert list(tmp_path.iterdir()) == []  # no work folder


def test_without_tqdm_progress_is_a_plain_counter_line(monkeypatch, capsys):
    """tqdm is optional (extra 'table'): without it each finished unit prints points done, rate and ETA."""
    from tablegen.build import _Progress

    monkeypatch.setitem(sys.modules, "tqdm", None)
    bar = _Progress(total=12, initial=4, enabled=True)
    time.sleep(0.01)
    bar.update(4)
    bar.close()
    line = capsys.readouterr().err.strip()
    assert line.startswith("tablegen build: 8/12 points, ") and "points/h, ETA " in line and line.endswith(" s")


def test_a_symlink_to_an_output_being_built_shares_its_lock(tiny, tmp_path):
    """Issue 17 class 2 (rerun): `--out l.h5 --force` with l.h5 -> u.h5 while a build of u.h5 holds its work
    folder's lock is refused (the work folder and lock are those of the file the link names), and nothing of
    that build is deleted."""
    import fcntl

    from tablegen.parts import LOCK, PARTS_SUFFIX

    gpath, _, _ = tiny
    real = tmp_path / "u.h5"
    link = tmp_path / "l.h5"
    link.symlink_to(real.name)
    parts = tmp_path / ("u.h5" + PARTS_SUFFIX)
    parts.mkdir()
    (parts / "keep.npz").write_bytes(b"finished work of the other build")
    fd = os.open(parts / LOCK, os.O_RDWR | os.O_CREAT)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # another build holds it
        cp = run_build("--grid", gpath, "--out", link, "--workers", "1", "--force")[0]
    finally:
        os.close(fd)
    assert cp.returncode == 2 and "Traceback" not in cp.stderr, cp.stderr
    assert (parts / "keep.npz").read_bytes() == b"finished work of the other build"
    assert not (tmp_path / ("l.h5" + PARTS_SUFFIX)).exists()


def test_check_points_times_directions_are_bounded_up_front(tmp_path, bell):
    from tablegen.grid import MAX_CHECK_DIRECTION_STATES, load_grid

    g = grid_file(tmp_path, TINY + "[check]\npoints = 100000\ndirections = 10000\n")
    with pytest.raises(InputRangeError) as e:
        load_grid(g, bell)
    assert f"expected at most {MAX_CHECK_DIRECTION_STATES}" in str(e.value) and "directions" in str(e.value)


@pytest.mark.parametrize("key", ["name", "description"])
def test_a_grid_name_with_a_nul_is_refused_before_the_work(tmp_path, bell, key):
    from tablegen.grid import load_grid

    g = grid_file(tmp_path, f'{key} = "a\\u0000b"\n' + TINY.replace('name = "tiny"\n', "") if key == "name" else
                  TINY.replace('name = "tiny"\n', f'name = "tiny"\n{key} = "a\\u0000b"\n'))
    with pytest.raises(InputRangeError) as e:
        load_grid(g, bell)
    assert f"{key}:" in str(e.value) and "control characters" in str(e.value)
