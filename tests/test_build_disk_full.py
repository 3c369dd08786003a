"""A build whose work folder cannot take a unit file (a full disk, a quota, a file-size limit) ends in one line
and keeps its finished work (issue 17 classes 2 and 4, found by a rerun with a 1.6 MB file system): it ended
in an OSError traceback from the unit writer. Here a file-size limit (RLIMIT_FSIZE: EFBIG at the first unit,
after the manifest) stands in for the full disk; the same command without it resumes and completes."""

from __future__ import annotations

import json
import resource
import subprocess
import sys

import pytest

from tests.conftest import REPO
from tests.test_build import TINY

pytest.importorskip("h5py")

GRID = TINY  # the 8-point tiny grid of tests/test_build.py


def _build(grid, out, limit=None):
    def fsize():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return subprocess.run([sys.executable, "-m", "tablegen.cli", "build", "--grid", str(grid), "--out", str(out),
                           "--workers", "1", "--quiet", "--json"], capture_output=True, text=True, timeout=600,
                          cwd=REPO, preexec_fn=fsize if limit else None)  # fmt: skip


def test_a_unit_that_cannot_be_written_is_one_line_and_the_build_resumes(tmp_path):
    grid = tmp_path / "tiny.toml"
    grid.write_text(GRID)
    out = tmp_path / "t.h5"
    p = _build(grid, out, limit=4096)  # the manifest (about 1 kB) fits, a unit file does not
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and "Traceback" not in p.stderr, (p.returncode, p.stderr[-2000:])
    assert lines[-1].startswith("tablegen build: error: --out: cannot write ") and "File too large" in lines[-1]
    assert "run the same command again to resume" in lines[-1], lines[-1]
    assert (tmp_path / "t.h5.parts" / "manifest.json").is_file() and not out.exists()
    p = _build(grid, out)
    assert p.returncode == 0, p.stderr[-2000:]
    s = json.loads(p.stdout.strip().splitlines()[-1])
    assert s["points_ok"] == 8 and out.is_file() and not (tmp_path / "t.h5.parts").exists()
