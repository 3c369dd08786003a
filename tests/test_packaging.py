"""Packaging: the shipped configs/ reach an installed wheel, and the package list matches the source tree.

The repository's ``configs/`` is the single copy of the aircraft and manoeuvre files; pyproject.toml maps it
to the package ``tablegen.data`` (``package-dir``), and ``tablegen.aircraft.CONFIG_DIR`` reads it through
``importlib.resources``. An editable install (the README's commands) is what the rest of the suite runs on;
the slow test here builds a wheel, installs it into a fresh virtual environment and runs ``tablegen`` from a
folder outside the repository, where a path into the source tree would not exist.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import sysconfig
import tomllib
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _pyproject() -> dict:
    return tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))


def test_every_python_package_of_the_source_tree_is_listed_in_pyproject():
    """A new sub-package that is not listed would be missing from the wheel (the list is explicit because
    ``tablegen.data`` lives outside ``tablegen/``)."""
    listed = set(_pyproject()["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(REPO).parts) for top in ("tablegen", "service", "qsam_contract")
             for p in (REPO / top).rglob("__init__.py") if ".venv" not in p.parts}
    assert listed == found | {"tablegen.data"}


def test_editable_install_reads_the_repository_configs():
    from tablegen.aircraft import CONFIG_DIR, DEFAULT_AIRCRAFT

    assert CONFIG_DIR.resolve() == (REPO / "configs").resolve()
    assert DEFAULT_AIRCRAFT.is_file()


def _build_requirements_present() -> bool:
    try:
        import setuptools
    except ImportError:
        return False
    return int(setuptools.__version__.split(".")[0]) >= 68


@pytest.mark.slow
def test_wheel_installed_in_a_fresh_venv_finds_the_shipped_aircraft(tmp_path):
    # build from a copy of exactly what a release contains, so that the repository gets no build/ folder
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(REPO / name, src / name)
    for name in ("tablegen", "service", "qsam_contract", "configs"):
        shutil.copytree(REPO / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    dist = tmp_path / "dist"
    isolation = ["--no-build-isolation"] if _build_requirements_present() else []  # else fetched by pip
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", *isolation, "-w", str(dist),
                    str(src)], check=True, capture_output=True, text=True)
    (wheel,) = dist.glob("qsam-*.whl")

    # the wheel carries every shipped TOML file (aircraft, manoeuvres, and grids/ etc. when they exist)
    shipped = {p.relative_to(REPO / "configs").as_posix() for p in (REPO / "configs").rglob("*.toml")}
    with zipfile.ZipFile(wheel) as z:
        carried = {n.removeprefix("tablegen/data/") for n in z.namelist()
                   if n.startswith("tablegen/data/") and n.endswith(".toml")}
    assert shipped and carried == shipped

    # a fresh venv that reuses this environment's third-party packages through a .pth line (not its
    # site-packages' own .pth files, so the editable install of this checkout is not visible there)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    fresh_site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                     check=True, capture_output=True, text=True).stdout.strip())
    (fresh_site / "_qsam_test_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps", str(wheel)],
                   check=True, capture_output=True, text=True)

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    where = subprocess.run([str(py), "-c", "import tablegen.aircraft as a; print(a.__file__); print(a.CONFIG_DIR)"],
                           cwd=elsewhere, env=env, check=True, capture_output=True, text=True).stdout.split()
    assert all(Path(w).is_relative_to(venv) for w in where), where  # the installed copy, not this checkout

    p = subprocess.run([str(venv / "bin" / "tablegen"), "trim", "--airspeed-kt", "75", "--json"],
                       cwd=elsewhere, env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["airspeed_kt"] == 75.0
    # the shipped Bell 206B-3 (R 5.08 m, 6.51 Hz, 1451 kg, configs/bell206b3.toml): mu = V cos(alpha_TPP) / (Omega R)
    # and, in level flight with a drag of a few percent of the weight, the thrust carries the weight within 5 %
    tip_speed = 6.51 * 2.0 * math.pi * 5.08
    v = 75.0 * 1852.0 / 3600.0
    assert out["mu"] == pytest.approx(v * math.cos(math.radians(out["alpha_tpp_deg"])) / tip_speed, rel=0.02)
    assert 0.95 < out["thrust_n"] / (1451.0 * 9.80665) < 1.05
