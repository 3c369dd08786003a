"""Shared fixtures. Tests read shared inputs (flight logs) from ../shared and skip with a message if absent."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("QSAM_SHARED", REPO.parent / "shared"))


@pytest.fixture(scope="session")
def bell():
    from tablegen.aircraft import load_aircraft

    return load_aircraft()


@pytest.fixture(scope="session")
def flightlogs() -> Path:
    d = SHARED / "flightlogs"
    if not d.is_dir():
        pytest.skip(f"recorded flight logs not found at {d} (set QSAM_SHARED to the shared folder)")
    return d


def run_cli(*args: str, timeout: float = 120.0):
    """Run the real ``tablegen`` program in a subprocess; returns CompletedProcess."""
    import subprocess

    return subprocess.run([sys.executable, "-m", "tablegen.cli", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO)
