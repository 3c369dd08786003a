"""Output names a user will give that the output helper (tablegen.files.output) mishandled: found by a rerun of
issue 17's hostile cases with other inputs.

- a ``--plot x.png`` that is a symlink to a file of another suffix: the temporary file took the target's suffix
  and matplotlib refused it (a traceback, after the work); the format is the name's as given;
- a valid file name of 250 bytes: the temporary name beside it (``.NAME.XXXXXXXX.tmp.SUFFIX``) exceeded 255
  bytes and the output was refused; it is now shortened;
- ``--out dir/x.csv/``: pathlib dropped the slash and the command wrote ``dir/x.csv`` (exit 0); a trailing
  ``/`` (or ``/.``) names a directory and is refused;
- standard output closed (``>&-``): ``print`` wrote nothing and the command exited 0 with its JSON lost; it is
  refused before the work like ``> /dev/full``.
"""

from __future__ import annotations

import os
import subprocess
import sys

from tests.conftest import REPO, run_cli

STEP = str(REPO / "configs" / "maneuvers" / "step-collective.toml")


def _one_line(p) -> str:
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, (p.returncode, p.stderr)
    return lines[0]


def test_the_temporary_name_fits_and_keeps_the_given_suffix(tmp_path):
    from tablegen.files import NAME_MAX, _temp_name

    for stem in ("a" * 251, "é" * 125, "x"):
        t = _temp_name(tmp_path / f"{stem}.csv")
        assert len(os.fsencode(t.name)) <= NAME_MAX and t.suffix == ".csv" and t.name.startswith(".")
        t.write_text("")  # the file system takes it
    assert _temp_name(tmp_path / "y.toml", ".png").suffix == ".png"


def test_a_plot_symlinked_to_a_file_of_another_suffix_is_written_as_png(tmp_path):
    target = tmp_path / "notes.toml"
    target.write_text("x = 1\n")
    link = tmp_path / "trim.png"
    link.symlink_to(target)
    p = run_cli("trim", "--airspeed-kt", "60,80", "--plot", str(link))
    assert p.returncode == 0 and "Traceback" not in p.stderr, p.stderr
    assert link.is_symlink() and target.read_bytes().startswith(b"\x89PNG")
    assert sorted(f.name for f in tmp_path.iterdir()) == ["notes.toml", "trim.png"]  # no temporary file left


def test_a_valid_name_of_250_bytes_is_written(tmp_path):
    out = tmp_path / ("a" * 246 + ".csv")
    p = run_cli("simulate", "--maneuver", STEP, "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert out.read_text().startswith("t_s,") and [f.name for f in tmp_path.iterdir()] == [out.name]


def test_an_output_name_ending_in_a_slash_is_refused(tmp_path):
    for given in (f"{tmp_path}/x.csv/", f"{tmp_path}/x.csv/."):
        line = _one_line(run_cli("simulate", "--maneuver", STEP, "--out", given))
        assert "--out" in line and "names a directory" in line, line
    assert list(tmp_path.iterdir()) == []


def test_a_closed_standard_output_is_refused_before_the_work():
    p = subprocess.run([sys.executable, "-m", "tablegen.cli", "trim", "--airspeed-kt", "75", "--json"],
                       stderr=subprocess.PIPE, text=True, timeout=120, cwd=REPO, preexec_fn=lambda: os.close(1))
    line = _one_line(p)
    assert line == "tablegen trim: error: stdout: cannot write the output: standard output is closed", line
