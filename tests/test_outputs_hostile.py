"""Every output that cannot be written ends with one line, before the work, and never overwrites an input.

Real subprocesses of both programs (``tablegen``, ``qsam``) with outputs that cannot be written: a symlink to
``/dev/full`` (ENOSPC, probed by a zero-byte write), a path under ``/proc`` (no new file there: ENOENT) or
``/sys`` (read-only even for root, which the tests run as), a directory, a file too large for the process's
RLIMIT_FSIZE (a failure at write time, after the work), standard output on ``/dev/full`` or on a pipe nobody
reads; and outputs that are an input of the command (the same name, ``./name``, a symlink, a hard link).
Each run exits with code 2 and one line naming the option, the path and the reason, without a traceback; the
inputs keep their bytes; where the check comes before the work nothing was written and no progress line was
printed (the commands print their summary only after the work).
"""

from __future__ import annotations

import hashlib
import os
import re
import resource
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import REPO

HOLD = str(REPO / "configs" / "maneuvers" / "trim-hold.toml")
STEP = str(REPO / "configs" / "maneuvers" / "step-collective.toml")
MICS = str(REPO / "configs" / "microphones" / "seed-flight-test.toml")
PROGRAMS = {"tablegen": "tablegen.cli", "qsam": "service.cli"}
ENOSPC = "No space left on device"


def run(prog, *args, cwd=None, stdout=subprocess.PIPE, preexec_fn=None, timeout=120.0):
    return subprocess.run([sys.executable, "-m", PROGRAMS[prog], *map(str, args)], stdout=stdout,
                          stderr=subprocess.PIPE, text=True, timeout=timeout, cwd=cwd or REPO,
                          preexec_fn=preexec_fn)  # fmt: skip


def one_line(p) -> str:
    """The single stderr line of a refused run (exit code 2, no traceback)."""
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, (p.returncode, p.stderr)
    return lines[0]


def digest(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def listing(d: Path) -> set:
    return {p.name for p in d.iterdir()}


#: Every file output option of both programs, with a command that reaches it; {out} is the output under test,
#: {tmp} a scratch folder. Inputs that are read only after the outputs are checked may be missing files.
OUTPUTS = {
    "trim --plot": ("tablegen", ["trim", "--airspeed-kt", "75", "--plot", "{out}.png"]),
    "simulate --out": ("tablegen", ["simulate", "--maneuver", HOLD, "--out", "{out}.csv"]),
    "simulate --out .tlog": ("tablegen", ["simulate", "--maneuver", HOLD, "--out", "{out}.tlog"]),
    "simulate --plot": ("tablegen", ["simulate", "--maneuver", HOLD, "--out", "{tmp}/ok.csv", "--plot", "{out}.png"]),
    "noise --plot": ("tablegen", ["noise", "--airspeed-kt", "60", "--observer", "180,-30", "--plot", "{out}.png"]),
    "wake --plot": ("tablegen", ["wake", "--airspeed-kt", "60", "--plot", "{out}.png"]),
    "wake --maneuver --csv": ("tablegen", ["wake", "--maneuver", HOLD, "--csv", "{out}.csv"]),
    "wake --maneuver --plot": ("tablegen", ["wake", "--maneuver", HOLD, "--plot", "{out}.png"]),
    "maneuver-noise --out": ("tablegen", ["maneuver-noise", "--maneuver", HOLD, "--microphones", MICS, "--out",
                                          "{out}.csv"]),
    "maneuver-noise --plot": ("tablegen", ["maneuver-noise", "--maneuver", HOLD, "--microphones", MICS, "--out",
                                           "{tmp}/ok.csv", "--plot", "{out}.png"]),
    "plot -o": ("tablegen", ["plot", "{tmp}/no-table.h5", "--mu", "0.15", "--alpha-tpp-deg", "0", "--ct", "0.0033",
                             "-o", "{out}.png"]),
    "replay --out": ("qsam", ["replay", "{tmp}/no-log.tlog", "--table", "{tmp}/no-table.h5", "--out", "{out}.csv"]),
    "replay --plot": ("qsam", ["replay", "{tmp}/no-log.tlog", "--table", "{tmp}/no-table.h5", "--out",
                               "{tmp}/ok.csv", "--plot", "{out}.png"]),
}


def _argv(case, out, tmp):
    prog, argv = OUTPUTS[case]
    return prog, [a.format(out=out, tmp=tmp) for a in argv]


def _refused(case, out_base, tmp, reason, setup=()):
    """Run ``case`` with the output at ``out_base`` + suffix: refused in one line naming the option, the path and
    ``reason``, before the work (no stdout, no file made in ``tmp`` beyond ``setup``)."""
    prog, argv = _argv(case, out_base, tmp)
    out = next(a for a in argv if a.startswith(str(out_base)))
    option = argv[argv.index(out) - 1]
    p = run(prog, *argv)
    line = one_line(p)
    assert re.search(rf"error: {re.escape(option)}(/--out)?: ", line) and repr(out) in line and reason in line, line
    assert p.stdout == "", p.stdout  # the check came before the work: no progress, no summary
    assert listing(tmp) == set(setup), listing(tmp)  # nothing written, no temporary file left
    return line


@pytest.mark.parametrize("case", sorted(OUTPUTS))
def test_a_full_device_is_refused_before_the_work(case, tmp_path):
    """A symlink to /dev/full: the zero-byte probe answers ENOSPC before any work (it used to end in a
    traceback after all the computation)."""
    full = tmp_path / "full"
    for suffix in (".png", ".csv", ".tlog"):
        (tmp_path / f"full{suffix}").symlink_to("/dev/full")
    _refused(case, full, tmp_path, ENOSPC, setup={"full.png", "full.csv", "full.tlog"})


@pytest.mark.parametrize("case", ["trim --plot", "simulate --out .tlog", "wake --maneuver --csv",
                                  "maneuver-noise --plot", "replay --out"])
def test_a_path_under_proc_is_refused_before_the_work(case, tmp_path):
    _refused(case, "/proc/qsam-hostile", tmp_path, "cannot write")


@pytest.mark.parametrize("case", ["maneuver-noise --out", "replay --plot", "plot -o"])
def test_a_read_only_sys_path_is_refused_before_the_work(case, tmp_path):
    # root may write anywhere except where the kernel refuses it: sysfs takes no new files
    _refused(case, "/sys/qsam-hostile", tmp_path, "cannot write")


@pytest.mark.parametrize("case", ["simulate --out", "maneuver-noise --out", "replay --out"])
def test_a_directory_as_the_output_is_refused(case, tmp_path):
    (tmp_path / "adir.csv").mkdir()
    line = _refused(case, tmp_path / "adir", tmp_path, "is a directory", setup={"adir.csv"})
    assert str(tmp_path / "adir.csv" / "out.csv") in line  # an example of what was expected


# ------------------------------------------------------------------------------------------------ inputs
def test_replay_never_overwrites_its_log_table_or_config(tmp_path):
    log = tmp_path / "flight.csv"  # a log may carry any name; the format is read from its bytes
    log.write_bytes(b"\xfd\x09" + bytes(range(200)))
    table = tmp_path / "table.h5"
    table.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(500))
    config = tmp_path / "service.toml"
    config.write_text((REPO / "configs" / "service.toml").read_text())
    (tmp_path / "table-link.csv").symlink_to(table)
    os.link(config, tmp_path / "config-hard.csv")
    before = {p: digest(p) for p in (log, table, config)}
    cases = [("flight.csv", "LOG"), ("./flight.csv", "LOG"), ("table-link.csv", "--table"),
             ("config-hard.csv", "--config")]
    for out, label in cases:
        p = run("qsam", "replay", "flight.csv", "--table", "table.h5", "--config", "service.toml", "--out", out,
                cwd=tmp_path)
        line = one_line(p)
        assert f"--out: {out!r} is the same file as the input {label}" in line, line
    (tmp_path / "log-link.png").symlink_to(log)
    p = run("qsam", "replay", "flight.csv", "--table", "table.h5", "--config", "service.toml", "--out", "x.csv",
            "--plot", "log-link.png", cwd=tmp_path)
    assert "--plot: 'log-link.png' is the same file as the input LOG 'flight.csv'" in one_line(p)
    assert {p: digest(p) for p in before} == before


def test_tablegen_outputs_never_overwrite_their_inputs(tmp_path):
    man = tmp_path / "m.toml"
    man.write_text(Path(HOLD).read_text())
    mics = tmp_path / "mics.toml"
    mics.write_text(Path(MICS).read_text())
    ac = tmp_path / "ac.png"  # an aircraft file may carry any name too
    ac.write_text((REPO / "configs" / "bell206b3.toml").read_text())
    table = tmp_path / "t.h5"
    table.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(500))
    (tmp_path / "m-link.csv").symlink_to(man)
    (tmp_path / "mics-link.csv").symlink_to(mics)
    (tmp_path / "t-link.png").symlink_to(table)
    os.link(man, tmp_path / "m-hard.tlog")
    before = {p: digest(p) for p in (man, mics, ac, table)}
    cases = [
        (["simulate", "--maneuver", "m.toml", "--out", "./m.toml"], "--out", "--maneuver"),
        (["simulate", "--maneuver", "m.toml", "--out", "m-link.csv"], "--out", "--maneuver"),
        (["simulate", "--maneuver", "m.toml", "--out", "m-hard.tlog"], "--out", "--maneuver"),
        (["wake", "--maneuver", "m.toml", "--csv", "m-link.csv"], "--csv", "--maneuver"),
        (["maneuver-noise", "--maneuver", "m.toml", "--microphones", "mics.toml", "--out", "mics-link.csv"], "--out",
         "--microphones"),
        (["trim", "--airspeed-kt", "75", "--aircraft", "ac.png", "--plot", "ac.png"], "--plot", "--aircraft"),
        (["plot", "t.h5", "--mu", "0.15", "--alpha-tpp-deg", "0", "--ct", "0.0033", "-o", "t-link.png"], "-o/--out",
         "FILE"),
    ]
    for argv, option, label in cases:
        p = run("tablegen", *argv, cwd=tmp_path)
        line = one_line(p)
        assert f"{option}: " in line and f"is the same file as the input {label}" in line, line
        assert p.stdout == ""
    # two outputs of one command that are one file
    line = one_line(run("tablegen", "wake", "--maneuver", "m.toml", "--csv", "w.png", "--plot", "./w.png",
                        cwd=tmp_path))
    assert "--plot: './w.png' is the same file as --csv 'w.png'" in line, line
    assert {p: digest(p) for p in before} == before


def test_qsam_demo_refuses_a_table_it_would_overwrite(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    table = out / "cyclic-climb-4425.tlog"  # the demo's simulation would be written over it
    table.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(500))
    before = digest(table)
    line = one_line(run("qsam", "demo", "--out-dir", out, "--table", table))
    assert f"is the same file as the input --table {str(table)!r}" in line, line
    assert digest(table) == before and listing(out) == {"cyclic-climb-4425.tlog"}


@pytest.mark.parametrize("prog", ["tablegen", "qsam"])
def test_demo_out_dir_that_cannot_be_made_is_refused_before_the_work(prog, tmp_path):
    for bad, reason in (("/proc/qsam-demo", "cannot make the folder '/proc/qsam-demo'"),
                        ("/sys/qsam-demo", "cannot make the folder '/sys/qsam-demo'"),
                        (str(tmp_path / "f"), "exists and is not a directory")):  # fmt: skip
        (tmp_path / "f").write_text("x")
        p = run(prog, "demo", "--out-dir", bad)
        line = one_line(p)
        assert line.startswith(f"{prog} demo: error: --out-dir: ") and reason in line, line
        assert p.stdout == ""


# ------------------------------------------------------------------------------------------------ write time
def _fsize_limit(n_bytes):
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (n_bytes, n_bytes))  # writes beyond it fail with EFBIG

    return limit


def test_a_write_that_fails_after_the_work_keeps_the_previous_file(tmp_path):
    """The writability check passes, the file grows past the process's file-size limit while it is written:
    one line, and the previous output is left as it was (the new one is written beside it and renamed)."""
    out = tmp_path / "out.csv"
    out.write_text("the previous run's output\n")
    p = run("tablegen", "simulate", "--maneuver", STEP, "--out", out, preexec_fn=_fsize_limit(20_000))
    line = one_line(p)
    assert line == f"tablegen simulate: error: --out: cannot write {str(out)!r}: File too large", line
    assert out.read_text() == "the previous run's output\n" and listing(tmp_path) == {"out.csv"}
    # without the limit the same command replaces it whole, through a symlink that stays a symlink
    link = tmp_path / "link.csv"
    link.symlink_to(out)
    p = run("tablegen", "simulate", "--maneuver", STEP, "--out", link)
    assert p.returncode == 0, p.stderr
    assert link.is_symlink() and out.read_text().startswith("t_s,u_mps") and listing(tmp_path) == {"out.csv",
                                                                                                   "link.csv"}


def test_a_character_device_is_written_in_place():
    """/dev/null is a fine output (written in place, never replaced by a renamed file)."""
    p = run("tablegen", "simulate", "--maneuver", STEP, "--out", "/dev/null")
    assert p.returncode == 0 and "-> /dev/null" in p.stdout, p.stderr
    assert Path("/dev/null").is_char_device()


def test_replay_output_too_large_at_write_time_is_one_line(replay_table, cyclic_climb_tlog, tmp_path):
    out = tmp_path / "replay.csv"
    p = run("qsam", "replay", cyclic_climb_tlog, "--table", replay_table, "--out", out, "--quiet",
            preexec_fn=_fsize_limit(30_000))
    line = one_line(p)
    assert line == f"qsam replay: error: --out: cannot write {str(out)!r}: File too large", line
    assert listing(tmp_path) == set()


# ------------------------------------------------------------------------------------------------ stdout
@pytest.mark.parametrize(("prog", "argv"), [
    ("tablegen", ["trim", "--airspeed-kt", "75"]),
    ("tablegen", ["demo", "--out-dir", "{tmp}/demo"]),
    ("qsam", ["replay", "{tmp}/no-log.tlog", "--table", "{tmp}/no.h5", "--out", "{tmp}/r.csv"]),
    ("qsam", ["demo", "--out-dir", "{tmp}/demo"]),
])
def test_stdout_on_a_full_device_is_refused_before_the_work(prog, argv, tmp_path):
    with open("/dev/full", "w") as full:
        p = run(prog, *[a.format(tmp=tmp_path) for a in argv], stdout=full)
    line = one_line(p)
    assert line.endswith(f"error: stdout: cannot write the output: {ENOSPC}"), line
    assert listing(tmp_path) == set()  # no demo folder, no replay CSV: refused before the work


def test_info_to_a_full_stdout_is_one_line(replay_table):
    with open("/dev/full", "w") as full:
        p = run("tablegen", "info", replay_table, "--json", stdout=full)
    assert one_line(p).endswith(f"stdout: cannot write the output: {ENOSPC}")


def _closed_pipe():
    r, w = os.pipe()
    os.close(r)  # nobody reads: every write gets EPIPE
    return w


def test_stdout_on_a_closed_pipe_is_one_line_and_a_non_zero_exit(tmp_path):
    w = _closed_pipe()
    try:
        p = run("tablegen", "trim", "--airspeed-kt", "40:110:10", stdout=w)
    finally:
        os.close(w)
    assert one_line(p) == "tablegen trim: error: stdout: cannot write the output: Broken pipe"


def test_replay_to_a_closed_pipe_keeps_its_csv(replay_table, cyclic_climb_tlog, tmp_path):
    out = tmp_path / "replay.csv"
    w = _closed_pipe()
    try:
        p = run("qsam", "replay", cyclic_climb_tlog, "--table", replay_table, "--out", out, "--quiet", stdout=w)
    finally:
        os.close(w)
    assert one_line(p) == "qsam replay: error: stdout: cannot write the output: Broken pipe"
    assert out.read_text().startswith("t_s,") and len(out.read_text().splitlines()) > 100  # the work is kept


# ------------------------------------------------------------------------------------------------ daemon sink
def test_daemon_refuses_a_csv_sink_it_cannot_write_at_start_up(replay_table, tmp_path):
    from tests.test_replay import CONFIG

    (tmp_path / "full.csv").symlink_to("/dev/full")
    for target, reason in ((tmp_path / "full.csv", ENOSPC), ("/proc/qsam-live.csv", "cannot write"),
                           ("/sys/qsam-live.csv", "cannot write")):  # fmt: skip
        cfg = tmp_path / "service.toml"
        cfg.write_text(CONFIG + f'\n[output]\nsinks = ["csv"]\ncsv = "{target}"\n\n[zenoh]\nenabled = false\n')
        p = run("qsam", "run", "--config", cfg, "--table", replay_table, "--mavlink", "", timeout=60)
        lines = [ln for ln in p.stderr.strip().splitlines() if not ln.startswith("{")]  # the daemon's JSON log
        assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
        assert f"output.csv: cannot write {str(target)!r}" in lines[0] and reason in lines[0], lines[0]


SINK_SCRIPT = """
import json, math, sys
from service.links.csv_sink import CsvSink, row
sink = CsvSink(sys.argv[1], ["school"], rate_hz=1000.0)
obs = [(80.0, 70.0, 60.0, 75.0, math.pi, -0.5, 100.0, math.nan)]
results = [sink.write(0.01 * i, row(t=0.01 * i, airspeed=38.0, flight_path=0.0, pitch=0.03, q=0.0, mu=0.15,
                                    alpha_tpp=-0.05, ct=0.0035, theta0=0.25, B1=0.04, a1=0.02, stale=False,
                                    outside_model=False, outside_envelope=False, outside_reason="",
                                    observers=obs, advisory=""))
           for i in range(2000)]
sink.flush()
sink.close()
print(json.dumps({"written": sum(results), "rows": sink.rows, "dropped": sink.dropped, "failed": sink.failed}))
"""


def test_daemon_csv_sink_that_fills_up_in_flight_stops_recording_without_raising(tmp_path):
    """A disk that fills while the daemon flies (here: the file-size limit) never raises into the daemon: the
    sink logs one csv_failed error naming the file and the reason, and counts the rows it could not record."""
    out = tmp_path / "live.csv"
    p = subprocess.run([sys.executable, "-c", SINK_SCRIPT, str(out)], capture_output=True, text=True, cwd=REPO,
                       timeout=60, preexec_fn=_fsize_limit(50_000))  # fmt: skip
    assert p.returncode == 0 and "Traceback" not in p.stderr, p.stderr
    import json

    res = json.loads(p.stdout)
    assert res["failed"] == "File too large" and res["dropped"] > 0 and res["rows"] + res["dropped"] == 2000
    logs = [json.loads(ln) for ln in p.stderr.strip().splitlines()]
    assert [rec["event"] for rec in logs] == ["csv_failed"] and logs[0]["path"] == str(out), logs
    assert out.stat().st_size <= 50_000 and out.read_text().startswith("t_s,")


# --------------------------------------------------------------------------- paths that cannot be inspected
LONG = "a" * 300  # one name over the 255 bytes a directory entry may have: ENAMETOOLONG from stat itself


def _path_refused(p, option: str, reason: str) -> str:
    """One line naming ``option`` and ``reason``, the huge path shortened (the line stays short)."""
    line = one_line(p)
    assert f"error: {option}" in line and reason in line and len(line) < 400, line
    return line


@pytest.mark.parametrize("case", sorted(OUTPUTS))
def test_an_output_name_too_long_or_in_a_symlink_loop_is_one_line(case, tmp_path):
    """A file name of 300 bytes crashed every command in ``p.is_dir()`` (OSError ENAMETOOLONG); a path
    through a symlink loop (ELOOP) is the same class: one line naming the option, the path and the reason."""
    prog, argv = _argv(case, tmp_path / LONG, tmp_path)
    option = argv[next(i for i, a in enumerate(argv) if LONG in a) - 1]
    line = _path_refused(run(prog, *argv), option, "File name too long")
    assert "characters)" in line  # shortened
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    prog, argv = _argv(case, tmp_path / "loop" / "x", tmp_path)
    _path_refused(run(prog, *argv), option, "Too many levels of symbolic links")
    assert listing(tmp_path) == {"loop"}


def test_an_input_name_too_long_is_one_line_naming_the_option(tmp_path):
    """``info FILE``, ``plot FILE``, ``build --grid``, ``replay --table/--config``, ``run --config``,
    ``demo --table``: a name of 300 bytes is one line naming the option (it was a traceback)."""
    long = str(tmp_path / LONG)
    cases = [
        ("tablegen", ["info", long + ".h5"], "FILE"),
        ("tablegen", ["plot", long + ".h5", "--mu", "0.15", "--alpha-tpp-deg", "0", "--ct", "0.0033", "-o",
                      tmp_path / "p.png"], "FILE"),
        ("tablegen", ["build", "--grid", long + ".toml", "--out", tmp_path / "t.h5"], "--grid"),
        ("tablegen", ["build", "--grid", "quick", "--out", long + ".h5"], "--out"),
        ("qsam", ["replay", tmp_path / "no.tlog", "--table", long + ".h5", "--out", tmp_path / "r.csv"], "--table"),
        ("qsam", ["replay", tmp_path / "no.tlog", "--table", tmp_path / "no.h5", "--config", long + ".toml", "--out",
                  tmp_path / "r.csv"], "--config"),
        ("qsam", ["run", "--config", long + ".toml"], "--config"),
        ("qsam", ["replay", long + ".tlog", "--table", tmp_path / "no.h5", "--out", tmp_path / "r.csv"], "LOG"),
        ("qsam", ["demo", "--table", long + ".h5", "--out-dir", tmp_path / "demo"], "--table"),
    ]
    for prog, argv, option in cases:
        line = _path_refused(run(prog, *argv, timeout=60), option, "File name too long")
        assert "characters)" in line, line
    assert not any(LONG in n for n in listing(tmp_path))


def test_build_out_that_is_a_symlink_to_its_aircraft_is_refused(tmp_path):
    """``tablegen build --out`` a symlink to the aircraft file ran and replaced the symlink by a table; it is
    checked like every other output now, before any work."""
    aircraft = tmp_path / "aircraft.toml"
    aircraft.write_bytes((REPO / "configs" / "bell206b3.toml").read_bytes())
    before = digest(aircraft)
    (tmp_path / "link.h5").symlink_to(aircraft.name)
    line = one_line(run("tablegen", "build", "--aircraft", aircraft, "--grid", "quick", "--out", tmp_path / "link.h5",
                        "--force", "--quiet"))
    assert "--out" in line and "same file as the input --aircraft" in line, line
    assert (tmp_path / "link.h5").is_symlink() and digest(aircraft) == before
    assert listing(tmp_path) == {"aircraft.toml", "link.h5"}


@pytest.mark.parametrize("argv", [("tablegen", "--help"), ("tablegen", "--version"), ("tablegen", "build", "--help"),
                                  ("qsam", "--help"), ("qsam", "run", "--version"), ("qsam", "replay", "--help")])
def test_help_and_version_into_a_full_stdout_are_one_line_and_exit_2(argv):
    """argparse prints ``--help``/``--version`` and exits inside ``parse_args``, ignoring a failed write: into
    /dev/full both programs exited 0 with nothing written."""
    with open("/dev/full", "w") as full:
        p = run(argv[0], *argv[1:], stdout=full, timeout=60)
    line = one_line(p)
    assert "stdout" in line and ENOSPC in line, line
    ok = run(argv[0], *argv[1:], timeout=60)  # the same into a pipe: the text and exit 0
    assert ok.returncode == 0 and ok.stdout.strip(), ok


@pytest.mark.parametrize("prog", ["tablegen", "qsam"])
def test_no_command_into_a_full_stdout_is_one_line_and_exit_2(prog):
    """Without a command both programs print the help and exit 2; into /dev/full the help was lost silently."""
    with open("/dev/full", "w") as full:
        p = run(prog, stdout=full, timeout=60)
    line = one_line(p)
    assert "stdout" in line and ENOSPC in line, line
    ok = run(prog, timeout=60)
    assert ok.returncode == 2 and "usage:" in ok.stdout, ok
