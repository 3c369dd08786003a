"""The container image (Dockerfile), built and run: ``scripts/container-check.sh`` builds it with podman on a
local Debian bookworm base, lists what it holds, and runs the daemon in it with a table mounted read-only and a
MAVLink flight sent from the host (docs/service.md §7). It needs podman and runc (and, the first time, root
and debootstrap for the base): skipped where they are missing, as on a fresh CI machine."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

from tests.conftest import REPO

SCRIPT = REPO / "scripts" / "container-check.sh"


def _runc() -> str | None:
    return shutil.which("runc") or ("/usr/sbin/runc" if os.access("/usr/sbin/runc", os.X_OK) else None)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("podman") is None or _runc() is None,
                    reason="podman and runc are not installed: the container check (scripts/container-check.sh) "
                           "builds and runs the image with them")  # fmt: skip
def test_the_image_builds_holds_no_tests_and_its_daemon_serves_a_ground_station(replay_table, cyclic_climb_tlog):
    """The script's checks (its exit code 0): the image builds, holds no repository, tests, benches or pip cache,
    runs as a non-root user; the daemon in it sends the ground station HEARTBEATs from component 191 and the
    QS_* NAMED_VALUE_FLOATs (QS_STALE 0 and QS_BVI finite while the flight plays, QS_STALE 1 once it stopped),
    and exits 0 on SIGTERM. Exit 77: the machine cannot run it (said why): skipped."""
    pytest.importorskip("pymavlink")
    p = subprocess.run([str(SCRIPT), "--table", str(replay_table), "--flight", str(cyclic_climb_tlog)],
                       capture_output=True, text=True, timeout=1800, cwd=REPO,
                       env={**os.environ, "PYTHON": sys.executable})  # fmt: skip
    if p.returncode == 77:
        pytest.skip(p.stderr.strip().splitlines()[-1])
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-6000:]
    seen = json.loads(next(line for line in p.stdout.splitlines() if line.startswith("{")))
    stale = seen["qs_stale_during_flight"]
    assert seen["heartbeats"] > 0 and 0.0 in stale and seen["qs_bvi_during_flight"]
    assert 1.0 in seen["qs_stale_after_flight"] and seen["exit_code"] == "0"
    assert "stopped" in seen["log_events"] and "Traceback" not in p.stderr
    assert any(line.startswith("image ") and " MB " in line for line in p.stdout.splitlines())  # its size
