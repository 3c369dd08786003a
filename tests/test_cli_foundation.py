"""The real ``tablegen trim`` / ``tablegen simulate`` programs, run as subprocesses (foundation issue)."""

import csv
import json

import pytest

from tests.conftest import REPO, run_cli

TRIM_KEYS = {"mu", "ct", "alpha_tpp_deg", "collective_deg", "long_cyclic_deg", "a1_deg", "b1_deg", "pitch_deg",
             "inflow_tpp"}


def test_trim_json_prints_one_object_with_the_public_keys():
    p = run_cli("trim", "--aircraft", "configs/bell206b3.toml", "--airspeed-kt", "75", "--flight-path-deg", "0",
                "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert TRIM_KEYS <= set(d)
    assert 0.18 <= d["mu"] <= 0.20 and -3.5 < d["alpha_tpp_deg"] < -1.0


def test_trim_sweep_table_and_negative_flight_paths():
    p = run_cli("trim", "--airspeed-kt", "40:110:35", "--flight-path-deg", "-9,0,6")
    assert p.returncode == 0, p.stderr
    lines = p.stdout.strip().splitlines()
    assert len(lines) == 2 + 9 and "a_TPP [deg]" in lines[1]
    assert "nan" not in p.stdout.lower()
    p = run_cli("trim", "--airspeed-kt", "60,70", "--flight-path-deg", "-4.5", "--json")
    assert [round(r["flight_path_deg"], 3) for r in json.loads(p.stdout)] == [-4.5, -4.5]


def test_trim_sweep_plot(tmp_path):
    png = tmp_path / "trim.png"
    p = run_cli("trim", "--airspeed-kt", "40:100:30", "--flight-path-deg", "-6,0", "--plot", str(png))
    assert p.returncode == 0, p.stderr
    assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size > 10_000


def test_simulate_writes_the_time_history_and_plot(tmp_path):
    out, png = tmp_path / "pullup.csv", tmp_path / "pullup.png"
    p = run_cli("simulate", "--maneuver", "configs/maneuvers/cyclic-climb-4425.toml", "--flapping", "quasi-steady",
                "--out", str(out), "--plot", str(png))
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 601
    for col in ("t_s", "u_mps", "w_mps", "q_degps", "theta_b_deg", "x_m", "h_m", "a1_deg", "b1_deg",
                "alpha_tpp_deg", "ct", "mu", "collective_deg", "long_cyclic_deg"):
        assert col in rows[0]
    assert float(rows[-1]["q_degps"]) > 1.0
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(("args", "message"), [
    (("trim", "--airspeed-kt", "500"), "airspeed: 500 kt is outside"),
    (("trim", "--airspeed-kt", "fast"), "--airspeed-kt: 'fast' is not a number"),
    (("trim", "--airspeed-kt", ","), "--airspeed-kt: ',' is not a number"),
    (("trim", "--airspeed-kt", "75", "--flight-path-deg", ""), "--flight-path-deg: '' is not a number"),
    (("trim", "--airspeed-kt", "75", "--aircraft", "no/such.toml"), "is not a file"),
    (("trim", "--airspeed-kt", "75", "--altitude-m", "40000"), "altitude_m"),
    (("simulate", "--maneuver", "configs/maneuvers/none.toml", "--out", "x.csv"), "--maneuver"),
    (("trim", "--airspeed-kt", "75", "--plot", "no/such/dir/trim.png"), "--plot: directory 'no/such/dir'"),
    (("simulate", "--maneuver", "configs/maneuvers/trim-hold.toml", "--out", "x.csv", "--plot", "no/such/dir/s.png"),
     "--plot: directory 'no/such/dir'"),
])
def test_bad_cli_input_gives_one_clear_line_and_exit_code_2(args, message):
    p = run_cli(*args)
    assert p.returncode == 2
    assert message in p.stderr
    assert "Traceback" not in p.stderr and p.stdout == ""


def test_bad_aircraft_file_error_names_the_key(tmp_path):
    bad = tmp_path / "bad.toml"
    text = (REPO / "configs" / "bell206b3.toml").read_text()
    bad.write_text(text.replace('mass = { value = 1451.0, unit = "kg"', 'mass = { value = -5, unit = "kg"'))
    p = run_cli("trim", "--airspeed-kt", "75", "--aircraft", str(bad))
    assert p.returncode == 2 and "airframe.mass: -5 kg is outside" in p.stderr


def test_non_converging_trim_is_a_trim_error_not_a_traceback(tmp_path):
    heavy = tmp_path / "heavy.toml"
    text = (REPO / "configs" / "bell206b3.toml").read_text()
    heavy.write_text(text.replace('mass = { value = 1451.0', 'mass = { value = 9000.0'))
    p = run_cli("trim", "--airspeed-kt", "100", "--flight-path-deg", "20", "--aircraft", str(heavy), "--json")
    assert p.returncode == 2 and "no trim at 100 kt" in p.stderr and "Traceback" not in p.stderr


def test_help_lists_the_subcommands():
    p = run_cli("--help")
    assert p.returncode == 0 and "trim" in p.stdout and "simulate" in p.stdout
    p = run_cli("simulate", "--help")
    assert p.returncode == 0 and "second-order" in p.stdout and "--maneuver" in p.stdout


def test_manoeuvre_file_with_a_missing_key_says_missing(tmp_path):
    text = (REPO / "configs" / "maneuvers" / "trim-hold.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("duration_s = 10.0\n", ""))
    p = run_cli("simulate", "--maneuver", str(bad), "--out", str(tmp_path / "x.csv"))
    assert p.returncode == 2 and "duration_s: missing" in p.stderr


def test_plot_without_matplotlib_is_refused_before_any_work(tmp_path):
    """With matplotlib absent (blocked in the subprocess), every --plot gives one clear line and exit code 2."""
    import subprocess
    import sys

    block = ("import sys; sys.modules['matplotlib'] = None; from tablegen.cli import main; "
             "sys.exit(main(sys.argv[1:]))")
    png = str(tmp_path / "x.png")
    for args in (["trim", "--airspeed-kt", "75", "--plot", png],
                 ["wake", "--airspeed-kt", "60", "--plot", png],
                 ["noise", "--airspeed-kt", "60", "--observer", "180,-30", "--plot", png],
                 ["simulate", "--maneuver", "configs/maneuvers/trim-hold.toml", "--out", str(tmp_path / "x.csv"),
                  "--plot", png]):
        p = subprocess.run([sys.executable, "-c", block, *args], capture_output=True, text=True, cwd=REPO,
                           timeout=120)
        assert p.returncode == 2, (args, p.stderr)
        assert "--plot needs matplotlib" in p.stderr and "Traceback" not in p.stderr
        assert not (tmp_path / "x.csv").exists()  # refused before the simulation wrote anything
