"""``qsam replay``: the online pipeline over recorded logs (service/pipeline.py, service/cli.py).

Flights of the project's own (``tablegen simulate --out FILE.tlog``, real MAVLink bytes) replayed through a
small table built once per session (tests/conftest.py ``replay_table``), and real logs written by others
(``../shared/flightlogs``, skipped with a message where absent).
"""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import REPO

FLIGHTLOGS = REPO.parent / "shared" / "flightlogs"
MANEUVERS = REPO / "configs" / "maneuvers"
#: The simulated tlog starts with a 2 s trimmed lead; the manoeuvre's t = 0 is the vehicle's boot time 60 s.
T0_TLOG = 60.0

#: Direction observers only (ground points depend on where the simulated flight happens to be).
CONFIG = """
[table]
path = "unused.h5"
aircraft = "Bell 206B-3"

[[observers]]
name = "30 deg below ahead"
kind = "direction"
azimuth_deg = 0.0
elevation_deg = -30.0

[[observers]]
name = "horizon ahead"
kind = "direction"
azimuth_deg = 0.0
elevation_deg = 0.0

[advisories]
bvispl_on_db = 88.0
hysteresis_db = 3.0
hold_s = 0.5

[propagation]
absorption = true
"""


def qsam(*args, cwd=REPO, timeout=300):
    return subprocess.run([sys.executable, "-m", "service.cli", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=timeout)  # fmt: skip


def read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) if r[k] not in ("",) else np.nan for r in rows]) if k != "advisory"
            and not k.endswith("reason") else [r[k] for r in rows] for k in rows[0]}  # fmt: skip


def simulate_flights(out, names, exts=("tlog", "csv")):
    """``tablegen simulate`` of the shipped manoeuvres ``names`` into ``out/<name>.<ext>``, and the direction
    observers' service configuration as ``out/service.toml``; returns ``out``."""
    for name in names:
        for ext in exts:
            p = subprocess.run([sys.executable, "-m", "tablegen.cli", "simulate", "--maneuver",
                                str(MANEUVERS / f"{name}.toml"), "--out", str(out / f"{name}.{ext}")],
                               capture_output=True, text=True, cwd=REPO, timeout=120)  # fmt: skip
            assert p.returncode == 0, p.stderr
    (out / "service.toml").write_text(CONFIG)
    return out


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    """The seed's §5.3 manoeuvres (4425 N m) simulated as tlogs and CSVs."""
    names = ("cyclic-climb-4425", "collective-descent-4425", "collective-climb-4425", "cyclic-descent-4425")
    return simulate_flights(tmp_path_factory.mktemp("flights"), names)


@pytest.fixture(scope="module")
def replays(flights, replay_table):
    res = {}
    for name in ("cyclic-climb-4425", "collective-descent-4425", "collective-climb-4425", "cyclic-descent-4425"):
        csv_out = flights / f"{name}-replay.csv"
        p = qsam("replay", str(flights / f"{name}.tlog"), "--table", str(replay_table), "--out", str(csv_out),
                 "--config", str(flights / "service.toml"), "--quiet")  # fmt: skip
        assert p.returncode == 0, p.stderr
        res[name] = (read_csv(csv_out), read_csv(flights / f"{name}.csv"), p.stdout)
    return res


@pytest.mark.parametrize("name", ["cyclic-climb-4425", "collective-descent-4425", "collective-climb-4425",
                                  "cyclic-descent-4425"])  # fmt: skip
def test_replayed_alpha_tpp_and_ct_follow_the_simulator(replays, name):
    """Issue acceptance: alpha_TPP within 0.5 deg and C_T within 5 % RMS after the seed's one-revolution
    quasi-steady lead (seed §4.4.1: quasi-steady flapping leads the second-order model by about a
    revolution); the simulator flies second-order flapping, the service maps with quasi-steady flapping."""
    rep, sim, _ = replays[name]
    t_rep = rep["t_s"] - T0_TLOG
    period = 1.0 / 6.51
    best = None
    for shift in np.arange(0.0, 2.01, 0.05) * period:  # the service leads: compare with the simulator later
        a_sim = np.interp(t_rep + shift, sim["t_s"], sim["alpha_tpp_deg"])
        c_sim = np.interp(t_rep + shift, sim["t_s"], sim["ct"])
        keep = (t_rep >= 0) & (t_rep + shift <= sim["t_s"][-1])
        rms_a = math.sqrt(np.mean((rep["alpha_tpp_deg"][keep] - a_sim[keep]) ** 2))
        rms_c = math.sqrt(np.mean(((rep["ct"][keep] - c_sim[keep]) / c_sim[keep]) ** 2))
        if best is None or rms_a < best[0]:
            best = (rms_a, rms_c, shift / period)
    rms_a, rms_c, lead = best
    assert rms_a < 0.5 and rms_c < 0.05, best
    assert lead <= 1.5  # about one revolution at most (seed §4.4.1), inside the 0-2 revolutions searched
    # the trimmed lead: the service recovers the trim exactly (same aircraft model, quasi-steady = steady)
    lead_in = t_rep < -0.2
    assert np.max(np.abs(rep["alpha_tpp_deg"][lead_in] - sim["alpha_tpp_deg"][0])) < 0.01


def test_bvi_advisory_fires_in_the_cyclic_climb_and_collective_descent_only(replays):
    """Seed §5.3: tilting the TPP back into the wake (cyclic climb) or reducing the inflow (collective
    descent) raises BVI toward 30 deg below ahead; the collective climb and the cyclic descent move the wake
    away from the rotor. The remedy comes from the table's gradient."""
    for name, expect in (("cyclic-climb-4425", True), ("collective-descent-4425", True),
                         ("collective-climb-4425", False), ("cyclic-descent-4425", False)):  # fmt: skip
        rep, _, out = replays[name]
        fired = any("BVI toward 30 deg below ahead high" in a for a in rep["advisory"])
        assert fired == expect, (name, out)
        if expect:
            assert "raised  BVI toward 30 deg below ahead high" in out
            msg = next(a for a in rep["advisory"] if a)
            assert " - " in msg and ("descent" in msg or "collective" in msg or "cyclic" in msg), msg
        lead_in = rep["t_s"] < T0_TLOG - 0.2
        assert np.all(rep["30_deg_below_ahead_bvispl_db"][lead_in] < 88.0)  # trimmed 75 kt level: no BVI


def test_predictions_csv_has_the_columns_and_plot(flights, replay_table, tmp_path):
    out, png = tmp_path / "p.csv", tmp_path / "p.png"
    p = qsam("replay", str(flights / "cyclic-climb-4425.tlog"), "--table", str(replay_table), "--out", str(out),
             "--config", str(flights / "service.toml"), "--plot", str(png), "--quiet")  # fmt: skip
    assert p.returncode == 0, p.stderr
    rep = read_csv(out)
    for col in ("t_s", "mu", "alpha_tpp_deg", "ct", "stale", "outside_model", "outside_envelope",
                "horizon_ahead_oaspl_db", "horizon_ahead_lf_db", "horizon_ahead_bvispl_db", "horizon_ahead_oaspl_dba",
                "30_deg_below_ahead_azimuth_deg", "30_deg_below_ahead_elevation_deg", "advisory"):  # fmt: skip
        assert col in rep, col
    assert png.stat().st_size > 20_000
    assert "messages read 8" in p.stdout and "predictions written: " in p.stdout
    # 30 deg below the horizon ahead, in TPP axes: azimuth 180, elevation -(30 deg + alpha_TPP + gamma)
    lead_in = rep["t_s"] < T0_TLOG - 0.2
    el = rep["30_deg_below_ahead_elevation_deg"][lead_in]
    np.testing.assert_allclose(el, -30.0 - rep["alpha_tpp_deg"][lead_in] - rep["flight_path_deg"][lead_in], atol=0.05)


@pytest.mark.parametrize("log", ["tradheli_brownout.log", "log171.bin", "vtol.tlog", "sample.ulg"])
def test_real_logs_replay_to_the_end_flagged_outside_the_envelope(log, replay_table, tmp_path):
    """Logs written by others (none of them a full-size helicopter): replayed to the end, counters printed,
    states outside the Bell 206B-3 table flagged, never silently clamped."""
    path = FLIGHTLOGS / log
    if not path.exists():
        pytest.skip(f"real flight log not found: expected {path} (see the repository's flightlogs sources)")
    out = tmp_path / "real.csv"
    p = qsam("replay", str(path), "--table", str(replay_table), "--out", str(out), "--quiet")
    assert p.returncode == 0, p.stderr
    assert "messages read" in p.stdout and "dropped" in p.stdout and "predictions written" in p.stdout
    rep = read_csv(out)
    n = rep["t_s"].size
    assert n > 50
    flagged = (rep["stale"] > 0) | (rep["outside_model"] > 0) | (rep["outside_envelope"] > 0)
    assert flagged.mean() > 0.5, flagged.mean()  # a small multicopter is not a Bell 206B-3
    with_levels = np.isfinite(rep["horizon_ahead_oaspl_db"])
    assert not np.any(rep["stale"][with_levels] > 0)  # never a prediction from stale data


def test_bad_input_is_one_line_and_exit_2(flights, replay_table, tmp_path):
    tlog = flights / "cyclic-climb-4425.tlog"
    cases = []
    tiny = tmp_path / "tiny.tlog"
    tiny.write_bytes(tlog.read_bytes()[:30])
    cases.append(([str(tiny), "--table", str(replay_table)], "tiny.tlog"))
    junk = tmp_path / "notes.txt"
    junk.write_text("this is not a flight log\n" * 20)
    cases.append(([str(junk), "--table", str(replay_table)], "expected a MAVLink telemetry log"))
    cases.append(([str(tlog), "--table", str(tmp_path / "missing.h5")], "missing.h5"))
    import h5py

    wrong = tmp_path / "v2.h5"
    wrong.write_bytes(Path(replay_table).read_bytes())
    with h5py.File(wrong, "r+") as f:
        f.attrs["format_version"] = 99  # a version no reader supports
    cases.append(([str(tlog), "--table", str(wrong)], "version"))
    other = tmp_path / "other.toml"
    other.write_text(CONFIG.replace('aircraft = "Bell 206B-3"', 'aircraft = "Robinson R44"'))
    cases.append(([str(tlog), "--table", str(replay_table), "--config", str(other)], "Robinson R44"))
    for args, message in cases:
        p = qsam("replay", *args, "--out", str(tmp_path / "x.csv"), "--quiet")
        lines = p.stderr.strip().splitlines()
        assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, (args, p.stderr)
        assert message in lines[0], (message, lines[0])
    assert not (tmp_path / "x.csv").exists()


def test_a_log_truncated_mid_packet_replays_up_to_the_damage(flights, replay_table, tmp_path):
    data = (flights / "cyclic-climb-4425.tlog").read_bytes()
    cut = tmp_path / "cut.tlog"
    cut.write_bytes(data[: len(data) // 2 + 7])
    p = qsam("replay", str(cut), "--table", str(replay_table), "--out", str(tmp_path / "c.csv"),
             "--config", str(flights / "service.toml"), "--quiet")  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert "truncated" in p.stdout


@pytest.mark.parametrize("name", ["cyclic-climb-4425", "collective-descent-4425"])
def test_without_reported_controls_the_mapping_solves_them(flights, replay_table, name):
    """Most vehicles do not report their swashplate: with theta0 and B1 removed from the state the service
    solves them from the rotor force (seed eqs. 3.12-3.13, 3.40-3.41) and still follows the simulator."""
    from dataclasses import replace

    from service.config import load_service_config
    from service.pipeline import Pipeline
    from service.state import build_state
    from service.telemetry import read_log
    from tablegen.table import open_table

    with open_table(replay_table) as table:
        pipe = Pipeline(table, load_service_config(flights / "service.toml"))
        state = build_state(read_log(flights / f"{name}.tlog"), aircraft=pipe.aircraft)
        assert state.source("theta0") == "measured"
        state = replace(state, fields={k: v for k, v in state.fields.items() if k not in ("theta0", "A1", "B1")})
        pred = pipe.run(state)
    sim = read_csv(flights / f"{name}.csv")
    t = pred.t - T0_TLOG
    keep = t >= 0
    # the measured force already carries the simulator's flapping, so the solved TPP needs no lead
    a_sim = np.interp(t, sim["t_s"], sim["alpha_tpp_deg"])
    rms = math.sqrt(np.mean((np.degrees(pred.alpha_tpp[keep]) - a_sim[keep]) ** 2))
    assert rms < 0.5, rms
    c_sim = np.interp(t, sim["t_s"], sim["ct"])
    assert math.sqrt(np.mean(((pred.ct[keep] - c_sim[keep]) / c_sim[keep]) ** 2)) < 0.05
    np.testing.assert_allclose(np.degrees(pred.theta0[~keep]), sim["collective_deg"][0], atol=0.05)
