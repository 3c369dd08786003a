"""Shared fixtures and the subprocess runner for the real command-line programs."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def bell():
    from tablegen.aircraft import load_aircraft

    return load_aircraft()


def run_cli(*args: str, timeout: float = 120.0):
    """Run the real ``tablegen`` program in a subprocess; returns CompletedProcess."""
    import subprocess

    return subprocess.run([sys.executable, "-m", "tablegen.cli", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO)
