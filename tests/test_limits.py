"""Every size and rate a user gives is bounded before memory is touched (docs/service.md, "Limits and outputs").

Each option that drives the work or the memory of a command is refused beyond its documented limit with one
line naming the option, the value and the limit, and so is the product that drives the memory (samples x
observers of a replay, nodes x steps of a wake, the records of the microphones), not only each factor. Where
a refusal used to allocate gigabytes (``qsam replay --rate 1e6``: 9 GB; a microphone 1e12 m away: 35.7 TiB),
the peak memory of the refused run is measured (``ru_maxrss`` of a fresh process, no timing).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from service.cli import main as qsam_main
from service.commands.replay import MAX_REPLAY_PREDICTIONS, MAX_REPLAY_RATE_HZ
from tablegen.cli import main as tablegen_main
from tablegen.commands.plot import MAX_DESCENTS, MAX_DIRECT_POINTS
from tablegen.commands.simulate import MAX_STEPS
from tablegen.commands.trim import MAX_TRIMS
from tablegen.commands.wake import MAX_WAKE_NODE_STEPS
from tablegen.maneuver_noise import MAX_MICROPHONE_DISTANCE_M, MAX_RECORD_SAMPLES
from tests.conftest import REPO

HOLD = str(REPO / "configs" / "maneuvers" / "trim-hold.toml")  # 10 s
STEP = str(REPO / "configs" / "maneuvers" / "step-collective.toml")  # 1.5 s
MICS = str(REPO / "configs" / "microphones" / "seed-flight-test.toml")


def refused(capsys, main, *argv) -> str:
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    lines = out.err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in out.err, out.err
    assert out.out == "", out.out  # refused before the work: no progress, no summary
    return lines[0]


def peak_rss_mb(*argv) -> tuple[subprocess.CompletedProcess, float]:
    """Run a command in a fresh wrapper process; the peak resident memory of the command itself [MB]."""
    wrapper = ("import json, resource, subprocess, sys; p = subprocess.run(sys.argv[1:], capture_output=True, "
               "text=True); print(json.dumps({'rc': p.returncode, 'err': p.stderr, 'out': p.stdout, "
               "'rss_kb': resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss}))")  # fmt: skip
    p = subprocess.run([sys.executable, "-c", wrapper, sys.executable, *map(str, argv)], capture_output=True,
                       text=True, cwd=REPO, timeout=300)  # fmt: skip
    res = json.loads(p.stdout)
    return subprocess.CompletedProcess(argv, res["rc"], res["out"], res["err"]), res["rss_kb"] / 1024.0


# ------------------------------------------------------------------------------------------------ tablegen
@pytest.mark.parametrize(("argv", "message"), [
    (["--airspeed-kt", "40:110:0.0001"], "--airspeed-kt: '40:110:0.0001' gives 700001 values; expected at most 5000"),
    (["--airspeed-kt", "0:1e300:1e-300"], "--airspeed-kt: '0:1e300:1e-300' gives inf values; expected at most 5000"),
    (["--airspeed-kt", ",".join(["75"] * 5001)], "gives 5001 values; expected at most 5000"),
    (["--airspeed-kt", "75", "--flight-path-deg", "-9:6:0.001"], "--flight-path-deg: '-9:6:0.001' gives 15001 values"),
    # each list within its bound, the sweep (their product) not
    (["--airspeed-kt", "40:110:1", "--flight-path-deg", "-9:6:0.1"],
     "--airspeed-kt x --flight-path-deg: 71 airspeeds x 151 flight-path angles = 10721 trims; expected at most 5000"),
])
def test_trim_sweeps_are_bounded_before_any_trim(argv, message, capsys):
    assert MAX_TRIMS == 5000
    assert message in refused(capsys, tablegen_main, "trim", *argv)


@pytest.mark.parametrize(("dt", "message"), [
    ("1e-7", "--dt: 1e-07 gives 1e+08 integration steps over the manoeuvre's 10 s"),
    ("8e-5", "--dt: 8e-05 gives 125000 integration steps"),  # just beyond: 10 s / 120000 = 8.3e-5 s
    ("0", "--dt: 0 s; expected a step > 0 s"),
    ("-0.001", "--dt: -0.001 s; expected a step > 0 s"),
    ("nan", "--dt: nan s; expected a step > 0 s"),
])
def test_simulate_steps_duration_over_dt_are_bounded(dt, message, capsys, tmp_path):
    line = refused(capsys, tablegen_main, "simulate", "--maneuver", HOLD, "--dt", dt, "--out", tmp_path / "s.csv")
    assert message in line and (f"expected at most {MAX_STEPS}" in line or "> 0 s" in line), line
    assert list(tmp_path.iterdir()) == []


def test_noise_observers_are_bounded_in_number_and_distance(capsys):
    line = refused(capsys, tablegen_main, "noise", "--airspeed-kt", "60", "--observer", "180,-30,1e12")
    assert line.endswith("--observer: radius 1e+12 m; expected at most 100000 m"), line
    many = [a for _ in range(201) for a in ("--observer", "180,-30")]
    assert refused(capsys, tablegen_main, "noise", "--airspeed-kt", "60", *many).endswith(
        "--observer: 201 observers; expected at most 200")
    plotted = [a for _ in range(25) for a in ("--observer", "180,-30")]
    assert refused(capsys, tablegen_main, "noise", "--airspeed-kt", "60", *plotted, "--plot", "/tmp/x.png").endswith(
        "--observer: 25 observers; expected at most 24 with --plot (one panel each)")


def test_time_integrated_wake_work_is_bounded_by_nodes_times_steps(capsys):
    # each factor within its own range (turns <= 20, dpsi >= 0.1 deg), the product 1.7e10 node steps not
    line = refused(capsys, tablegen_main, "wake", "--maneuver", HOLD, "--turns", "20", "--dpsi-deg", "0.1")
    assert "--turns x --dpsi-deg: 20 turns at 0.1 deg give 72001 nodes per filament x" in line, line
    assert line.endswith(f"node steps; expected at most {MAX_WAKE_NODE_STEPS:.0e}"), line


def test_maneuver_noise_workers_are_bounded(capsys, tmp_path):
    for w in ("0", "100000"):
        line = refused(capsys, tablegen_main, "maneuver-noise", "--maneuver", STEP, "--microphones", MICS, "--out",
                       tmp_path / "n.csv", "--workers", w)
        assert f"--workers: {w}; expected 1 to " in line and "(the number of CPUs)" in line, line


def _mic_file(path, mics):
    path.write_text("".join(f'[[microphones]]\nname = "{n}"\nned_m = [{x!r}, {y!r}, -1.2]\n\n' for n, x, y in mics))
    return path


def test_a_far_microphone_is_refused_before_its_record_is_allocated(tmp_path):
    """A microphone 1e12 m away asked for 35.7 TiB of records; refused, and the run stays small."""
    mics = _mic_file(tmp_path / "far.toml", [("near", 534.4, 0.0), ("far", 1e12, 0.0)])
    p, rss = peak_rss_mb("-m", "tablegen.cli", "maneuver-noise", "--maneuver", STEP, "--microphones", mics, "--out",
                         tmp_path / "n.csv", "--workers", "1")
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert (f"microphone far: 1e+12 m from the flight path at its closest; expected within "
            f"{MAX_MICROPHONE_DISTANCE_M:g} m") in lines[0], lines[0]
    assert rss < 1000, rss
    assert not (tmp_path / "n.csv").exists()


def test_microphone_records_are_bounded_as_a_whole(tmp_path, capsys):
    """Each microphone within the distance limit, the records of twelve of them on one time grid at the finest
    sampling (57 s of observer time x 8192 samples per revolution) are not."""
    mics = _mic_file(tmp_path / "spread.toml", [("near", 534.4, 0.0)] +
                     [(f"far{i}", 19_000.0, 100.0 * i) for i in range(11)])  # fmt: skip
    line = refused(capsys, tablegen_main, "maneuver-noise", "--maneuver", STEP, "--microphones", mics, "--out",
                   tmp_path / "n.csv", "--samples-per-rev", "8192", "--workers", "1")
    assert line.startswith("tablegen maneuver-noise: error: microphones: ") and "pressure samples" in line, line
    assert line.count(f"expected at most {MAX_RECORD_SAMPLES:.0e}") == 1, line
    assert not (tmp_path / "n.csv").exists()


def test_plot_sweep_counts_are_bounded_before_any_trim(replay_table, capsys, tmp_path):
    out = tmp_path / "s.png"
    line = refused(capsys, tablegen_main, "plot", replay_table, "--sweep", "descent", "--descent-deg", "0:10:1e-9",
                   "-o", out)
    assert f"--descent-deg: '0:10:1e-9' gives 1e+10 values; expected at most {MAX_DESCENTS}" in line, line
    line = refused(capsys, tablegen_main, "plot", replay_table, "--sweep", "descent", "--direct-step-deg", "1e-9",
                   "-o", out)
    assert f"--direct-step-deg: 1e-09 gives 1e+10 directly computed points from 0 to 10 deg; expected at most " \
           f"{MAX_DIRECT_POINTS}" in line, line
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------------------------------ qsam
@pytest.mark.parametrize("rate", ["1e9", "1e6", "1000.5", "0", "-5", "nan", "inf"])
def test_replay_rate_is_bounded_before_the_log_is_read(rate, capsys, tmp_path):
    # log and table do not exist: the rate is refused first
    line = refused(capsys, qsam_main, "replay", tmp_path / "no.tlog", "--table", tmp_path / "no.h5", "--out",
                   tmp_path / "r.csv", "--rate", rate)
    assert line == (f"qsam replay: error: --rate: {float(rate):g} Hz; expected more than 0 and at most "
                    f"{MAX_REPLAY_RATE_HZ:g} Hz"), line


def test_replay_samples_times_observers_are_bounded_before_the_state_is_built(replay_table, cyclic_climb_tlog,
                                                                               tmp_path):
    """1000 Hz (allowed) over the 5 s log and 700 direction observers (each allowed): 3.5 million predictions,
    about 5 GB, refused before the state's arrays; the refused run stays small."""
    from tests.test_replay import CONFIG

    head = CONFIG.split("[[observers]]")[0]
    tail = CONFIG[CONFIG.index("[advisories]"):]
    observers = "".join(f'[[observers]]\nname = "o{i}"\nkind = "direction"\nazimuth_deg = {i % 360}.0\n'
                        f'elevation_deg = -30.0\n\n' for i in range(700))  # fmt: skip
    cfg = tmp_path / "many.toml"
    cfg.write_text(head + observers + tail)
    out = tmp_path / "r.csv"
    p, rss = peak_rss_mb("-m", "service.cli", "replay", cyclic_climb_tlog, "--table", replay_table, "--config", cfg,
                         "--out", out, "--rate", "1000", "--quiet")
    lines = [ln for ln in p.stderr.strip().splitlines() if "warning" not in ln]
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert "--rate: 1000 Hz over the log's " in lines[0] and "x 700 observers = " in lines[0], lines[0]
    assert lines[0].endswith(f"expected at most {MAX_REPLAY_PREDICTIONS} (a lower --rate, fewer observers or a "
                             "shorter log)"), lines[0]
    assert p.stdout == "" and not out.exists() and rss < 1500, rss


def test_ground_observers_are_bounded_in_distance():
    from service.config import MAX_GROUND_DISTANCE_M, service_config_from_dict
    from tablegen.errors import ConfigError

    base = {"table": {"path": "t.h5", "aircraft": "Bell 206B-3"}, "advisories": {"bvispl_on_db": 85.0}}
    far = {**base, "observers": [{"name": "far", "kind": "ground", "ned_m": [40e3, 40e3, -1.2]}]}
    with pytest.raises(ConfigError, match=r"observers\[0\]\.ned_m: 56\.57 km from the reference point; expected "
                                          r"within 50 km"):
        service_config_from_dict(far)
    near = {**base, "observers": [{"name": "near", "kind": "ground", "ned_m": [30e3, 30e3, -1.2]}]}
    o = service_config_from_dict(near).observers[0]  # 42 km: inside
    assert (o.north, o.east) == (30e3, 30e3) and math.hypot(o.north, o.east) < MAX_GROUND_DISTANCE_M == 50e3


# ------------------------------------------------------------------ second hostile round (real subprocesses)
def _cli(prog: str, *argv, timeout: float = 60.0) -> str:
    """The one stderr line of a refused run of the real program (exit 2, no traceback, nothing on stdout)."""
    module = {"tablegen": "tablegen.cli", "qsam": "service.cli"}[prog]
    p = subprocess.run([sys.executable, "-m", module, *map(str, argv)], capture_output=True, text=True,
                       timeout=timeout, cwd=REPO)  # fmt: skip
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, (p.returncode, p.stderr)
    assert p.stdout == "", p.stdout
    return lines[0]


def test_build_workers_are_capped_at_the_cpus(tmp_path):
    """``tablegen build --workers 100`` was accepted (limit 1..1024; 8 workers used 2 GB): capped at the CPUs
    this process may run on, as maneuver-noise --workers is."""
    from tablegen.commands.maneuver_noise import max_worker_processes

    cpus = max_worker_processes()
    for n in (cpus + 1, 100, 0):
        line = _cli("tablegen", "build", "--grid", "quick", "--out", tmp_path / "t.h5", "--workers", n, "--quiet")
        assert f"--workers: {n}; expected 1 to {cpus}" in line, line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("value", ["1e308", "1e6"])
def test_wake_interval_revs_is_bounded(value, tmp_path):
    """``--interval-revs 1e308`` was an OverflowError (float infinity converted to an int)."""
    from tablegen.commands.wake import MAX_INTERVAL_REVS

    line = _cli("tablegen", "wake", "--maneuver", STEP, "--interval-revs", value)
    assert f"--interval-revs: {float(value):g}" in line and f"at most {MAX_INTERVAL_REVS:g}" in line, line


@pytest.mark.parametrize("option, value, expected", [
    ("--direct-step-deg", "1e-308", "--direct-step-deg: 1e-308 gives inf directly computed points"),
    ("--azimuth", "1e308", "--azimuth: 1e+308; expected -360 to 360"),
    ("--azimuth", "-400", "--azimuth: -400; expected -360 to 360"),
])
def test_plot_sweep_direction_and_step_are_bounded(replay_table, option, value, expected, tmp_path):
    """``plot --sweep descent --direct-step-deg 1e-308`` was an OverflowError (floor of infinity before the
    size check); ``--azimuth 1e308`` was accepted (the elevation was bounded, the azimuth not)."""
    line = _cli("tablegen", "plot", replay_table, "--sweep", "descent", option, value, "-o", tmp_path / "p.png")
    assert expected in line, line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv", [
    ("tablegen", "noise", "--airspeed-kt", "60", "--observer", "1e308,0"),
    ("tablegen", "noise", "--airspeed-kt", "60", "--observer", "-361,-30"),
])
def test_observer_azimuth_is_bounded(argv):
    """``noise --observer 1e308,0`` exited 0 with an overflow warning and meaningless levels."""
    line = _cli(*argv)
    assert "--observer: azimuth" in line and "expected -360..360 deg" in line, line


@pytest.mark.parametrize("system_id", ["-1", "0", "256", "99999999999999"])
def test_replay_system_id_out_of_range_is_named(system_id, tmp_path):
    """``qsam replay --system-id -1`` said "no attitude samples" after reading the whole log."""
    line = _cli("qsam", "replay", tmp_path / "no-log.tlog", "--table", tmp_path / "no-table.h5", "--out",
                tmp_path / "r.csv", "--system-id", system_id)
    assert f"--system-id: {int(system_id)}; expected a MAVLink system id 1..255" in line, line


@pytest.mark.parametrize("ned, ok", [([0, 0, -49999], False), ([0, 0, -20001], False), ([0, 0, 501], False),
                                     ([0, 0, -19999], True), ([0, 0, 499], True)])
def test_ground_observer_height_is_bounded(ned, ok, tmp_path):
    """A ground observer 50 km up was accepted; its height is bounded to -500 m .. 20 km of the reference."""
    text = (REPO / "configs" / "service.toml").read_text()
    cfg = tmp_path / "service.toml"
    cfg.write_text(text + f'\n[[observers]]\nname = "hostile"\nkind = "ground"\nned_m = {ned}\n')
    p = subprocess.run([sys.executable, "-c", "import sys; from service.config import load_service_config; "
                        "load_service_config(sys.argv[1])", cfg], capture_output=True, text=True, cwd=REPO)
    if ok:
        assert p.returncode == 0, p.stderr
        return
    line = _cli("qsam", "replay", tmp_path / "no-log.tlog", "--table", tmp_path / "no-table.h5", "--config", cfg,
                "--out", tmp_path / "r.csv")
    assert "ned_m" in line and f"{-ned[2]:g} m above the reference point" in line and "20 km" in line, line
