"""scripts/descent_sweep.py, the README's command for the seed's §4.2 sweep, as a hostile user runs it: every
bad input ended in a traceback (a directory as the aircraft, an airspeed beyond the model, an unparsable or huge
descent list, a plot path under /proc or on a read-only file system, after the whole sweep), and a plot on a
full device was lost with exit 0. Now as tablegen's commands: checked before the work, one line, exit code 2.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.conftest import REPO

SCRIPT = REPO / "scripts" / "descent_sweep.py"


def _run(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True,
                          timeout=120, cwd=REPO)


@pytest.mark.parametrize("case", ["full", "proc", "dir", "aircraft-dir", "airspeed", "descents-nan",
                                  "descents-many"])
def test_a_bad_input_or_output_is_one_line_before_the_work(case, tmp_path):
    (tmp_path / "full.png").symlink_to("/dev/full")
    args, words = {
        "full": (["--plot", tmp_path / "full.png"], "No space left on device"),
        "proc": (["--plot", "/proc/qsam-sweep.png"], "cannot write"),
        "dir": (["--plot", tmp_path], "is a directory"),
        "aircraft-dir": (["--aircraft", tmp_path], "is a directory"),
        "airspeed": (["--airspeed-kt", "1e9"], "outside"),
        "descents-nan": (["--descent-deg", "nan"], "is not a number"),
        "descents-many": (["--descent-deg", "0:100:1"], "at most 50"),
    }[case]
    p = _run(*args, "--json")
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, (p.returncode, p.stderr)
    assert lines[0].startswith("descent_sweep.py: error: ") and words in lines[0], lines[0]
    assert p.stdout == ""  # refused before the sweep
