"""Hostile inputs read by name (issue 17, second round): a FIFO, a directory or a device where a file is read,
absurd TOML files, wrong types inside a parameter table, and bad zenoh key expressions and endpoints.

Every case runs the real command line in a subprocess and must end with one line on stderr and exit code 2:
never a hang (a FIFO without a writer blocks a plain ``open``; the subprocess timeout fails the test), never
a traceback (tomllib's ``RecursionError``, ``TypeError: unhashable type``, ``zenoh.ZError``).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from tests.conftest import REPO, free_ports, run_cli
from tests.test_build import TINY_POINT
from tests.test_replay import CONFIG, qsam

#: A hang is what these tests catch: the subprocess is killed after this long and the test fails.
TIMEOUT = 60.0
BELL = REPO / "configs" / "bell206b3.toml"
CYCLIC = REPO / "configs" / "maneuvers" / "cyclic-climb-4425.toml"
HOLD = REPO / "configs" / "maneuvers" / "trim-hold.toml"
#: A grid whose build is refused before any point is computed (the cases below never get that far).
TINY_GRID = """
name = "tiny"
[axes]
mu = [0.1, 0.25]
alpha_tpp_deg = [-3.0, 4.5]
ct_over_nominal = [0.8, 1.3]
""" + TINY_POINT


def one_line(p) -> str:
    """The single stderr line of a refused command (exit code 2, no traceback)."""
    assert p.returncode == 2, (p.returncode, p.stderr[-3000:])
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr[-3000:]
    return lines[0]


def tablegen(*args):
    return run_cli(*map(str, args), timeout=TIMEOUT)


def qsam_cli(*args):
    return qsam(*map(str, args), timeout=TIMEOUT)


def not_a_file(tmp_path: Path, kind: str, name: str) -> tuple[Path, str]:
    """A path of ``kind`` where a file is read, and the words the refusal must use for it."""
    if kind == "fifo":
        p = tmp_path / name
        os.mkfifo(p)
        return p, "is a FIFO"
    if kind == "directory":
        p = tmp_path / name
        p.mkdir()
        return p, "is a directory"
    if not os.path.exists("/dev/null"):
        pytest.skip("no /dev/null here")
    p = tmp_path / name
    os.symlink("/dev/null", p)  # a character device behind a name of the right kind
    return p, "is a character device"


def service_config(tmp_path: Path, extra: str = "") -> Path:
    """A service configuration on a free loopback port (for ``qsam run``), with ``extra`` TOML appended."""
    (port,) = free_ports(1)
    path = tmp_path / "service.toml"
    path.write_text(CONFIG + f'\n[output]\nsinks = ["zenoh"]\n\n[zenoh]\nlisten = ["tcp/127.0.0.1:{port}"]\n'
                    + extra)  # fmt: skip
    return path


# --------------------------------------------------------------------------------------------------------
# 1. the table, the build's lock and --out: a FIFO or a device is refused, never opened for a blocking read
TABLE_COMMANDS = {
    "tablegen info": lambda t, d, log: tablegen("info", t),
    "tablegen info --verify": lambda t, d, log: tablegen("info", t, "--verify"),
    "tablegen plot": lambda t, d, log: tablegen("plot", t, "--mu", "0.15", "--alpha-tpp-deg", "3", "--ct", "0.0033",
                                                "-o", d / "sphere.png"),
    "qsam replay": lambda t, d, log: qsam_cli("replay", log, "--table", t, "--out", d / "o.csv", "--config",
                                              service_config(d)),
    "qsam run": lambda t, d, log: qsam_cli("run", "--table", t, "--config", service_config(d)),
}


@pytest.mark.parametrize("kind", ["fifo", "directory", "device"])
@pytest.mark.parametrize("command", list(TABLE_COMMANDS))
def test_a_table_that_is_not_a_regular_file_is_refused_in_one_line(command, kind, tmp_path, cyclic_climb_tlog):
    table, what = not_a_file(tmp_path, kind, "table.h5")
    line = one_line(TABLE_COMMANDS[command](table, tmp_path, cyclic_climb_tlog))
    assert str(table) in line and what in line, line


@pytest.mark.parametrize("force", [False, True], ids=["resume", "--force"])
@pytest.mark.parametrize("kind", ["fifo", "directory", "device"])
def test_a_build_lock_that_is_not_a_regular_file_is_refused_and_nothing_is_deleted(kind, force, tmp_path):
    grid = tmp_path / "tiny.toml"
    grid.write_text(TINY_GRID)
    out = tmp_path / "t.h5"
    parts = tmp_path / "t.h5.parts"
    parts.mkdir()
    lock, what = not_a_file(parts, kind, "lock")
    kept = parts / "u0000_0000.npz"
    kept.write_bytes(b"finished work of another build")
    line = one_line(tablegen("build", "--grid", grid, "--out", out, "--quiet", *(["--force"] if force else [])))
    assert "lock file" in line and str(lock) in line and what in line, line
    assert kept.read_bytes() == b"finished work of another build" and os.path.lexists(lock) and not out.exists()


@pytest.mark.parametrize("force", [False, True], ids=["new", "--force"])
def test_a_fifo_as_the_build_output_is_refused_not_read_nor_replaced(force, tmp_path):
    grid = tmp_path / "tiny.toml"
    grid.write_text(TINY_GRID)
    out = tmp_path / "t.h5"
    os.mkfifo(out)
    line = one_line(tablegen("build", "--grid", grid, "--out", out, "--quiet", *(["--force"] if force else [])))
    assert "--out: " in line and str(out) in line, line
    assert stat.S_ISFIFO(os.stat(out).st_mode) and not (tmp_path / "t.h5.parts").exists()


# --------------------------------------------------------------------------------------------------------
# 2. every TOML reader: one helper (tablegen.files.read_toml), one line for any file it cannot use
def _toml_commands(d: Path) -> dict:
    grid = d / "tiny.toml"
    grid.write_text(TINY_GRID)
    return {
        "simulate --maneuver": lambda f: tablegen("simulate", "--maneuver", f, "--out", d / "s.csv"),
        "wake --maneuver": lambda f: tablegen("wake", "--maneuver", f),
        "maneuver-noise --microphones": lambda f: tablegen("maneuver-noise", "--maneuver", CYCLIC, "--microphones", f,
                                                           "--out", d / "p.csv"),
        "trim --aircraft": lambda f: tablegen("trim", "--airspeed-kt", "60", "--aircraft", f),
        "build --aircraft": lambda f: tablegen("build", "--aircraft", f, "--grid", grid, "--out", d / "t.h5"),
        "build --grid": lambda f: tablegen("build", "--grid", f, "--out", d / "t.h5"),
        "qsam replay --config": lambda f: qsam_cli("replay", d / "no.tlog", "--table", d / "no.h5", "--out",
                                                   d / "o.csv", "--config", f),
        "qsam run --config": lambda f: qsam_cli("run", "--config", f),
    }


OPTION = {"simulate --maneuver": "--maneuver", "wake --maneuver": "--maneuver",
          "maneuver-noise --microphones": "--microphones", "trim --aircraft": "--aircraft",
          "build --aircraft": "--aircraft", "build --grid": "--grid", "qsam replay --config": "--config",
          "qsam run --config": "--config"}  # fmt: skip
DEEP = {
    "nested arrays": "name = " + "[" * 3000 + "]" * 3000 + "\n",  # tomllib: RecursionError
    "nested inline tables": "name = " + "{ a = " * 1000 + "1" + " }" * 1000 + "\n",  # tomllib: RecursionError
}


@pytest.mark.parametrize("case", list(DEEP))
@pytest.mark.parametrize("command", list(OPTION))
def test_deeply_nested_toml_is_one_line_in_every_reader(command, case, tmp_path):
    f = tmp_path / "deep.toml"
    f.write_text(DEEP[case])
    line = one_line(_toml_commands(tmp_path)[command](f))
    assert f"{OPTION[command]}: {f}: tables and arrays nested more than 32 levels deep" in line, line


@pytest.mark.parametrize("command", list(OPTION))
def test_a_fifo_as_a_toml_file_is_named_as_a_fifo_in_every_reader(command, tmp_path):
    f = tmp_path / "fifo.toml"
    os.mkfifo(f)
    line = one_line(_toml_commands(tmp_path)[command](f))
    assert f"{OPTION[command]}: {str(f)!r} is a FIFO (named pipe), not a regular file" in line, line


BAD_FILES = {
    # deep table headers parse (tomllib builds them without recursion) but nest 3000 dictionaries
    "deep table headers": (lambda f: f.write_text("[" + ".".join(["a"] * 3000) + "]\nx = 1\n"),
                           "tables and arrays nested more than 32 levels deep"),
    "larger than 1 MB": (lambda f: f.write_text("# " + "x" * (1 << 20) + "\n"),
                         "bytes, more than the 1048576 bytes a file read here may have"),
    "a directory": (lambda f: f.mkdir(), "is a directory"),
    "a character device": (lambda f: os.symlink("/dev/null", f), "is a character device, not a regular file"),
    "a symlink loop": (lambda f: os.symlink(f.name, f), "cannot be opened (Too many levels of symbolic links)"),
    "not UTF-8": (lambda f: f.write_bytes(b'name = "\xe9"\n'), "byte 0xe9 at offset 8 is not UTF-8"),
}


@pytest.mark.parametrize("case", list(BAD_FILES))
@pytest.mark.parametrize("command", ["simulate --maneuver", "qsam run --config"])
def test_a_toml_file_the_helper_cannot_use_is_one_line(command, case, tmp_path):
    f = tmp_path / "bad.toml"
    make, words = BAD_FILES[case]
    make(f)
    line = one_line(_toml_commands(tmp_path)[command](f))
    assert OPTION[command] in line and str(f) in line and words in line, line


def test_a_byte_order_mark_is_skipped(tmp_path):
    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbf" + BELL.read_bytes())
    p = tablegen("trim", "--airspeed-kt", "60", "--aircraft", f, "--json")
    assert p.returncode == 0, p.stderr


def test_a_configuration_of_exactly_the_size_limit_is_read(tmp_path):
    from service.config import load_service_config
    from tablegen.files import MAX_CONFIG_BYTES

    f = service_config(tmp_path)
    text = f.read_text()
    f.write_text(text + "#" * (MAX_CONFIG_BYTES - len(text.encode()) - 1) + "\n")
    assert f.stat().st_size == MAX_CONFIG_BYTES
    assert load_service_config(f).observers


# --------------------------------------------------------------------------------------------------------
# 3. every field of a parameter table type-checked before it is used (a list is not hashable)
PARAM_CASES = {
    "unit a list": ('unit = "m"', "unit = []", "rotor.radius.unit: [] is not a string"),
    "unit a list of the unit": ('unit = "m"', 'unit = ["m"]', "rotor.radius.unit: ['m'] is not a string"),
    "unit a table": ('unit = "m"', "unit = { name = 'm' }", "rotor.radius.unit: {'name': 'm'} is not a string"),
    "unit a number": ('unit = "m"', "unit = 1", "rotor.radius.unit: 1 is not a string"),
    "value a string": ("value = 5.08", 'value = "5.08"', "rotor.radius.value: '5.08' is not a finite number"),
    "value a table": ("value = 5.08", "value = { m = 5.08 }", "rotor.radius.value: {'m': 5.08} is not a finite number"),
    "source a list": ('source = "seed §2.2.2: 10.16 m diameter"', "source = []",
                      "rotor.radius.source: [] is not a string"),
}


@pytest.mark.parametrize("case", list(PARAM_CASES))
def test_a_wrongly_typed_field_of_an_aircraft_parameter_is_one_line(case, tmp_path):
    old, new, words = PARAM_CASES[case]
    lines = BELL.read_text(encoding="utf-8").splitlines()
    i = next(i for i, line in enumerate(lines) if line.startswith("radius = "))
    assert old in lines[i]
    lines[i] = lines[i].replace(old, new, 1)
    f = tmp_path / "aircraft.toml"
    f.write_text("\n".join(lines) + "\n", encoding="utf-8")
    line = one_line(tablegen("trim", "--airspeed-kt", "60", "--aircraft", f))
    assert words in line and "expected" in line, line


@pytest.mark.parametrize("unit", ["[]", "{ a = 1 }", "[['N m']]"])
def test_a_wrongly_typed_unit_in_a_manoeuvre_override_is_one_line(unit, tmp_path):
    f = tmp_path / "m.toml"
    f.write_text(HOLD.read_text(encoding="utf-8")
                 + f'\n[aircraft]\npitching_moment = {{ value = 4425.0, unit = {unit}, source = "x" }}\n')
    line = one_line(tablegen("simulate", "--maneuver", f, "--out", tmp_path / "s.csv"))
    assert "m.toml: aircraft.pitching_moment.unit:" in line and "is not a string" in line and "'N m'" in line, line
    assert not (tmp_path / "s.csv").exists()


# --------------------------------------------------------------------------------------------------------
# 4. zenoh key expressions and endpoints in [zenoh], refused at start-up in one line
ZENOH_CASES = {
    "state_key with an empty chunk": ('state_key = "a//b"', "zenoh.state_key: 'a//b' is not a valid zenoh key"),
    "state_key with #": ('state_key = "a#b"', "zenoh.state_key: 'a#b' is not a valid zenoh key"),
    "state_key with ?": ('state_key = "a?b"', "zenoh.state_key: 'a?b' is not a valid zenoh key"),
    "state_key with a lone $*": ('state_key = "qsam/*/x/$*"', "zenoh.state_key: 'qsam/*/x/$*' is not a valid"),
    "state_key with a trailing /": ('state_key = "qsam/state/"', "zenoh.state_key: 'qsam/state/' is not a valid"),
    "state_key matching the outputs": ('state_key = "qsam/**"', "zenoh.state_key: 'qsam/**' matches the daemon's "
                                                                "own output 'qsam/prediction'"),
    "prefix with an empty chunk": ('prefix = "qsam//x"', "zenoh.prefix: 'qsam//x' is not a valid zenoh key"),
    "prefix with a wildcard": ('prefix = "qsam/*"', "zenoh.prefix: 'qsam/*' is not a valid zenoh key"),
    "listen port out of range": ('listen = ["tcp/127.0.0.1:99999"]', "zenoh.listen[0]: 'tcp/127.0.0.1:99999' is "
                                                                     "not a zenoh endpoint (port '99999'"),
    "listen without an address": ('listen = ["tcp/"]', "zenoh.listen[0]: 'tcp/' is not a zenoh endpoint"),
    "listen of an unknown protocol": ('listen = ["foo/bar"]', "zenoh.listen[0]: 'foo/bar' is not a zenoh endpoint "
                                                              "(protocol 'foo'"),
    "connect without a port": ('connect = ["tcp/127.0.0.1"]', "zenoh.connect[0]: 'tcp/127.0.0.1' is not a zenoh "
                                                              "endpoint"),
}


@pytest.mark.parametrize("case", list(ZENOH_CASES))
def test_a_bad_zenoh_key_or_endpoint_stops_the_daemon_at_start_up_in_one_line(case, tmp_path, replay_table):
    setting, words = ZENOH_CASES[case]
    key = setting.split(" =", 1)[0]
    cfg = service_config(tmp_path)
    text = cfg.read_text()
    if key == "listen":
        text = "".join(line for line in text.splitlines(keepends=True) if not line.startswith("listen ="))
    cfg.write_text(text.replace("[zenoh]\n", f"[zenoh]\n{setting}\n"))
    line = one_line(qsam_cli("run", "--config", cfg, "--table", replay_table))
    assert line.startswith("qsam run: error: ") and words in line and "expected" in line, line
    assert "/.cargo/" not in line, line  # zenoh's own messages carry the source paths of its build


#: Key expressions and zenoh's verdict on each (eclipse-zenoh 1.x, canon form).
KEYS = ["qsam/state", "a//b", "a#b", "a?b", "qsam/*/x/$*", "/a", "a/", "", "a/**/b", "a/**/**", "a*", "a/$*b", "a$b",
        "a/*/**", "a/**/*", "qsam/x$*", "$*", "a/$*$*", "a/$*$b", "**/**", "*/**", "**", "*", "a/***", "a/$**",
        "a/*$*", "a/$*x$*", "@/x", "qsam/@x"]  # fmt: skip


@pytest.mark.parametrize("key", KEYS)
def test_the_key_rules_agree_with_zenoh(key):
    zenoh = pytest.importorskip("zenoh", reason="eclipse-zenoh (extra 'service') is the reference")
    from service.config import _key_problem

    try:
        zenoh.KeyExpr(key)
        valid = True
    except zenoh.ZError:
        valid = False
    assert (_key_problem(key, wildcards=True) is None) == valid, key


@pytest.mark.parametrize("pattern", ["qsam/*", "qsam/**", "**", "qsam/pred$*", "*/prediction", "qsam/state",
                                     "q$*/**", "*/*/**", "qsam/**/prediction", "@x/*"])
def test_the_self_match_check_agrees_with_zenoh(pattern):
    zenoh = pytest.importorskip("zenoh", reason="eclipse-zenoh (extra 'service') is the reference")
    from service.config import key_matches

    for key in ("qsam/prediction", "qsam/alive", "fleet/h1/prediction", "@x/prediction", "qsam/@p", "q/prediction"):
        assert key_matches(pattern, key) == zenoh.KeyExpr(pattern).intersects(zenoh.KeyExpr(key)), (pattern, key)


def test_wildcard_state_keys_and_a_nested_prefix_are_accepted(tmp_path):
    from service.config import load_service_config

    for state_key, prefix in (("fleet/*/state", "fleet/h1"), ("qsam/state/**", "qsam"), ("", "qsam"),
                              ("qsam/in$*", "qsam")):  # fmt: skip
        cfg = service_config(tmp_path, extra=f'state_key = "{state_key}"\nprefix = "{prefix}"\n')
        z = load_service_config(cfg).zenoh
        assert (z.state_key, z.prefix) == (state_key, prefix)


def test_a_table_that_is_a_symlink_loop_is_named_so(tmp_path):
    """A symlink loop given as the table: one line that says so (it said "no such file")."""
    from tests.conftest import run_cli

    (tmp_path / "a.h5").symlink_to(tmp_path / "b.h5")
    (tmp_path / "b.h5").symlink_to(tmp_path / "a.h5")
    p = run_cli("info", str(tmp_path / "a.h5"))
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert "symbolic links" in lines[0] and "no such file" not in lines[0], lines[0]
