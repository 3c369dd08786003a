"""Hostile manoeuvre and microphone files through the real ``tablegen`` program (a subprocess per file).

Every table and key of the two file kinds is validated: a wrong type (a number where a table or a string is
expected, a table, list, bool or string where a number is expected), an unknown key at every level (a
misspelling is refused, with the known keys and the closest one, not silently ignored so that another
manoeuvre is flown), a missing key and an out-of-range value end with one line on stderr that names the
file, the key path and the value, exit code 2, no traceback and no output file. Each hostile file is a
shipped file with one change.
"""

from __future__ import annotations

import re

import pytest

from tests.conftest import REPO, run_cli

MANEUVER = (REPO / "configs" / "maneuvers" / "cyclic-climb-4425.toml").read_text(encoding="utf-8")
MICROPHONES = (REPO / "configs" / "microphones" / "seed-flight-test.toml").read_text(encoding="utf-8")
HOLD = REPO / "configs" / "maneuvers" / "trim-hold.toml"
MICS = REPO / "configs" / "microphones" / "seed-flight-test.toml"

INITIAL = "[initial]\nairspeed_kt = 75.0\nflight_path_deg = 0.0\naltitude_m = 45.0\n"
CONTROLS = "[controls.long_cyclic]\nt_s = [0.0, 1.5, 3.0]\ndelta_deg = [0.0, -3.0, -3.0]\n"
AIRCRAFT_LINE = re.search(r"^pitching_moment = .*\n", MANEUVER, re.M).group(0)


def _sub(old, new, text=MANEUVER):
    """The text with ``old`` replaced once by ``new`` (``old`` must be there: the shipped file changed?)."""
    assert old in text, f"{old!r} is not in the shipped file any more"
    return text.replace(old, new, 1)


def _top(line, *remove):
    """A top-level ``line`` in front of the file (before its first table), with the ``remove`` texts cut."""
    text = MANEUVER
    for r in remove:
        text = _sub(r, "", text)
    return line + "\n" + text


#: id -> (the hostile manoeuvre file, the texts its one-line error must contain)
MANEUVER_CASES = {
    # the examples
    "controls-number": (_top("controls = 5", CONTROLS), ["controls: 5 is not a table"]),
    "aircraft-number": (_top("aircraft = 3", "[aircraft]\n", AIRCRAFT_LINE), ["aircraft: 3 is not a table"]),
    "initial-flight_path-misspelled": (_sub("flight_path_deg = 0.0", "flight_path = -6.0"),
                                       ["initial.flight_path: unknown key (= -6.0)", "'flight_path_deg'"]),
    "initial-altitude-misspelled": (_sub("altitude_m = 45.0", "altitude = 300.0"),
                                    ["initial.altitude: unknown key (= 300.0)", "'altitude_m'"]),
    # wrong types, top level
    "initial-number": (_top("initial = 5", INITIAL), ["initial: 5 is not a table"]),
    "initial-list": (_top("initial = [75.0, 0.0]", INITIAL), ["initial: [75.0, 0.0] is not a table"]),
    "name-number": (_sub('name = "cyclic-climb-4425"', "name = 5"), ["name: 5 is not"]),
    "name-table": (_sub('name = "cyclic-climb-4425"', "name = { a = 1 }"), ["name: {'a': 1} is not"]),
    "description-table": (_sub("description = ", "description = { a = 1 }\n# "), ["description: {'a': 1} is not"]),
    "description-list": (_sub("description = ", 'description = ["a"]\n# '), ["description: ['a'] is not a string"]),
    "source-number": (_sub("source = ", "source = 3\n# "), ["source: 3 is not a string"]),
    "duration-string": (_sub("duration_s = 3.0", 'duration_s = "3 s"'), ["duration_s: '3 s' is not"]),
    "duration-bool": (_sub("duration_s = 3.0", "duration_s = true"), ["duration_s: True is not"]),
    # wrong types, [initial]
    "airspeed-bool": (_sub("airspeed_kt = 75.0", "airspeed_kt = true"), ["initial.airspeed_kt: True is not"]),
    "airspeed-list": (_sub("airspeed_kt = 75.0", "airspeed_kt = [75.0]"), ["initial.airspeed_kt: [75.0] is not"]),
    "airspeed-table": (_sub("airspeed_kt = 75.0", "airspeed_kt = { value = 75.0 }"),
                       ["initial.airspeed_kt: {'value': 75.0} is not"]),
    "flight_path-string": (_sub("flight_path_deg = 0.0", 'flight_path_deg = "-6"'),
                           ["initial.flight_path_deg: '-6' is not"]),
    # wrong types, [controls]
    "control-number": (_sub(CONTROLS, "[controls]\nlong_cyclic = 5\n"), ["controls.long_cyclic: 5 is not a table"]),
    "t_s-string": (_sub("t_s = [0.0, 1.5, 3.0]", 't_s = "0 1.5 3"'), ["controls.long_cyclic.t_s: '0 1.5 3' is not"]),
    "t_s-bool-element": (_sub("t_s = [0.0, 1.5, 3.0]", "t_s = [0.0, true, 3.0]"),
                         ["controls.long_cyclic.t_s[1]: True is not"]),
    "delta-list-element": (_sub("delta_deg = [0.0, -3.0, -3.0]", "delta_deg = [[0.0], -3.0, -3.0]"),
                           ["controls.long_cyclic.delta_deg[0]: [0.0] is not"]),
    "delta-number": (_sub("delta_deg = [0.0, -3.0, -3.0]", "delta_deg = -3.0"),
                     ["controls.long_cyclic.delta_deg: -3.0 is not a non-empty list"]),
    # wrong types, [aircraft]
    "override-number": (_sub(AIRCRAFT_LINE, "pitching_moment = 4425.0\n"),
                        ["aircraft.pitching_moment: 4425.0 is not a table"]),
    "override-value-string": (_sub("value = 4425.0", 'value = "big"'), ["aircraft.pitching_moment.value: 'big'"]),
    "override-unit": (_sub('unit = "N m"', 'unit = "m"'), ["aircraft.pitching_moment.unit: 'm'"]),
    # unknown keys at every level
    "top-misspelled": (_sub("duration_s = 3.0", "duration = 3.0"), ["duration: unknown key (= 3.0)", "'duration_s'"]),
    "top-table-misspelled": (_sub("[controls.long_cyclic]", "[control.long_cyclic]"),
                             ["control: unknown key", "'controls'"]),
    "control-misspelled": (_sub("[controls.long_cyclic]", "[controls.long_cylic]"),
                           ["controls.long_cylic: unknown key", "'long_cyclic'"]),
    "control-key-misspelled": (_sub("delta_deg = ", "delta = "),
                               ["controls.long_cyclic.delta: unknown key (= [0.0, -3.0, -3.0])", "'delta_deg'"]),
    "override-misspelled": (_sub("pitching_moment = ", "pitch_moment = "),
                            ["aircraft.pitch_moment: unknown key", "'pitching_moment'"]),
    "override-key-misspelled": (_sub('source = "seed §5.3.1', 'sorce = "seed §5.3.1'),
                                ["aircraft.pitching_moment.sorce: unknown key", "'source'"]),
    "initial-extra-key": (_sub("altitude_m = 45.0", "altitude_m = 45.0\nheading_deg = 90.0"),
                          ["initial.heading_deg: unknown key (= 90.0)"]),
    # missing keys
    "airspeed-missing": (_sub("airspeed_kt = 75.0\n", ""), ["initial.airspeed_kt: missing"]),
    "delta-missing": (_sub("delta_deg = [0.0, -3.0, -3.0]\n", ""), ["controls.long_cyclic.delta_deg: missing"]),
    "override-value-missing": (_sub("value = 4425.0, ", ""), ["aircraft.pitching_moment.value: missing"]),
    # out of range
    "delta-out-of-range": (_sub("delta_deg = [0.0, -3.0, -3.0]", "delta_deg = [0.0, -30.0, -3.0]"),
                           ["controls.long_cyclic.delta_deg[1]: -30 deg is outside"]),
    "lists-of-two-lengths": (_sub("delta_deg = [0.0, -3.0, -3.0]", "delta_deg = [0.0, -3.0]"),
                             ["controls.long_cyclic: t_s has 3 times and delta_deg 2"]),
    "override-tip-speed": (_sub(AIRCRAFT_LINE, AIRCRAFT_LINE + 'rotor_speed = { value = 1400.0, unit = "rpm" }\n'),
                           ["aircraft: rotor_speed", "tip speed"]),
}

#: id -> (the hostile microphone file, the texts its one-line error must contain)
MICROPHONE_CASES = {
    "microphones-number": ("microphones = 5\n", ["microphones: 5 is not a non-empty array of tables"]),
    "microphones-one-table": ('[microphones]\nname = "a"\nned_m = [1.0, 2.0, -1.2]\n',
                              ["microphones: {'name': 'a', 'ned_m': [1.0, 2.0, -1.2]} is not a non-empty array"]),
    "microphone-number": ("microphones = [1, 2]\n", ["microphones[0]: 1 is not a table"]),
    "top-misspelled": (_sub("[[microphones]]", "[[microphone]]", MICROPHONES),
                       ["microphone: unknown key", "'microphones'"]),
    "key-misspelled": (_sub("ned_m", "ned", MICROPHONES), ["microphones[0].ned: unknown key (= [534.4, 0.0, -1.2])",
                                                          "'ned_m'"]),
    "extra-key": (_sub('name = "centre"', 'name = "centre"\nheight_m = 1.2', MICROPHONES),
                  ["microphones[0].height_m: unknown key (= 1.2)"]),
    "name-missing": (_sub('name = "centre"\n', "", MICROPHONES), ["microphones[0].name: missing"]),
    "ned-string": (_sub("ned_m = [534.4, 0.0, -1.2]", 'ned_m = "534.4 0 -1.2"', MICROPHONES),
                   ["microphones[0].ned_m: '534.4 0 -1.2'"]),
    "ned-table": (_sub("ned_m = [534.4, 0.0, -1.2]", "ned_m = { n = 534.4 }", MICROPHONES),
                  ["microphones[0].ned_m: {'n': 534.4}"]),
    "file-name-number": (_sub('name = "seed-flight-test"', "name = 5", MICROPHONES), ["name: 5 is not a string"]),
    "description-list": (_sub("description = ", 'description = ["a"]\n# ', MICROPHONES),
                         ["description: ['a'] is not a string"]),
}


def _refused(p, name, expected, out):
    """One line naming the file and the expected texts, exit code 2, no traceback, nothing written."""
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2, (p.returncode, p.stderr[-2000:])
    assert "Traceback" not in p.stderr and len(lines) == 1, p.stderr[-2000:]
    assert f"{name}: " in lines[0], lines[0]
    for text in expected:
        assert text in lines[0], (text, lines[0])
    assert not out.exists()


@pytest.mark.parametrize("case", sorted(MANEUVER_CASES))
def test_hostile_maneuver_file_is_refused_by_simulate(case, tmp_path):
    text, expected = MANEUVER_CASES[case]
    bad = tmp_path / "hostile.toml"
    bad.write_text(text, encoding="utf-8")
    out = tmp_path / "x.csv"
    _refused(run_cli("simulate", "--maneuver", str(bad), "--out", str(out)), bad.name, expected, out)


COMMANDS = {
    "wake": lambda man, out: ("wake", "--maneuver", man, "--csv", out),
    "maneuver-noise": lambda man, out: ("maneuver-noise", "--maneuver", man, "--microphones", str(MICS), "--out", out),
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("case", ["controls-number", "aircraft-number", "initial-flight_path-misspelled",
                                  "initial-altitude-misspelled"])
def test_hostile_maneuver_file_is_refused_by_every_command(command, case, tmp_path):
    """The issue's four examples through the other commands that read a manoeuvre file."""
    text, expected = MANEUVER_CASES[case]
    bad = tmp_path / "hostile.toml"
    bad.write_text(text, encoding="utf-8")
    out = tmp_path / "x.csv"
    _refused(run_cli(*COMMANDS[command](str(bad), str(out))), bad.name, expected, out)


@pytest.mark.parametrize("case", sorted(MICROPHONE_CASES))
def test_hostile_microphone_file_is_refused_by_maneuver_noise(case, tmp_path):
    text, expected = MICROPHONE_CASES[case]
    bad = tmp_path / "hostile-mics.toml"
    bad.write_text(text, encoding="utf-8")
    out = tmp_path / "x.csv"
    p = run_cli("maneuver-noise", "--maneuver", str(HOLD), "--microphones", str(bad), "--out", str(out))
    _refused(p, bad.name, expected, out)


def test_the_shipped_files_pass_the_validation():
    """The same validation accepts every shipped manoeuvre (with its overrides applied) and microphone file."""
    from tablegen.aircraft import load_aircraft
    from tablegen.maneuver import load_maneuver
    from tablegen.maneuver_noise import load_microphones

    aircraft = load_aircraft()
    files = sorted((REPO / "configs" / "maneuvers").glob("*.toml"))
    assert files
    for f in files:
        m = load_maneuver(f)
        assert m.name == f.stem
        m.apply(aircraft)
    for f in sorted((REPO / "configs" / "microphones").glob("*.toml")):
        assert load_microphones(f)
