"""Issue 17, class 2: the table build never loses finished work or assembles a wrong table, and the reader
never accepts a damaged table (docs/table-format.md, "Work units, resume, crash safety" and "Integrity").

Real components: the real ``tablegen build`` (a real killed build leaves the work folder the resume tests
damage; a real second process holds the work folder's lock), real HDF5 files damaged byte by byte, and the
real ``tablegen info --verify``. One tiny grid (8 units of 2 points on a 30 deg sphere) is built once per
module as the reference the resumed builds must equal dataset for dataset.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import signal
import struct
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tablegen.cli import main

from .test_build import TINY_POINT, assert_same_tables, kill_build_when

h5py = pytest.importorskip("h5py", reason="h5py (extra 'table') is needed for the tables")

from tablegen.errors import TableError  # noqa: E402
from tablegen.table import open_table  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
BELL = REPO / "configs" / "bell206b3.toml"
GRID = """name = "integrity"
[axes]
mu = [0.1, 0.25]
alpha_tpp_deg = [-3.0, 1.0, 4.5, 8.0]
ct_over_nominal = [0.8, 1.3]
""" + TINY_POINT
N_UNITS = 8


def build(grid, out, **kw):
    """The real build in this process (one worker); returns (summary, log lines)."""
    from tablegen.build import build_table

    lines = []
    s = build_table(BELL, grid, out, workers=1, progress=False, log=lines.append, **kw)
    return s, lines


def one_line_error(capsys, *argv) -> str:
    code = main([*map(str, argv)])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def snapshot(folder: Path) -> dict:
    """Every entry of a folder: a file's sha256, "dir", or where a symbolic link points."""
    return {p.name: (f"-> {os.readlink(p)}" if p.is_symlink() else "dir" if p.is_dir()
                     else hashlib.sha256(p.read_bytes()).hexdigest()) for p in sorted(folder.iterdir())}  # fmt: skip


@pytest.fixture(scope="module")
def grid(tmp_path_factory) -> Path:
    g = tmp_path_factory.mktemp("grid") / "integrity.toml"
    g.write_text(GRID, encoding="utf-8")
    return g


@pytest.fixture(scope="module")
def reference(grid, tmp_path_factory) -> Path:
    """A clean build of the grid, straight through."""
    out = tmp_path_factory.mktemp("reference") / "reference.h5"
    s, _ = build(grid, out)
    assert s.units_computed == N_UNITS and s.points_failed == 0
    return out


@pytest.fixture(scope="module")
def killed_parts(grid, tmp_path_factory) -> Path:
    """The work folder of a real ``tablegen build`` killed with SIGKILL once 5 of its 8 units were written."""
    d = tmp_path_factory.mktemp("killed")
    out, parts = d / "killed.h5", d / "killed.h5.parts"
    returncode, _ = kill_build_when(grid, out, 5, workers=1, timeout=120, poll=0.002)
    assert returncode == -signal.SIGKILL, "the build finished before it could be killed"
    assert 5 <= len(list(parts.glob("u*.npz"))) < N_UNITS and not out.exists()
    return parts


def resume_copy(killed_parts: Path, tmp_path: Path, name="resume") -> tuple[Path, Path]:
    """A copy of the killed build's work folder for a new output in tmp_path: (out, parts)."""
    out = tmp_path / f"{name}.h5"
    parts = tmp_path / f"{name}.h5.parts"
    shutil.copytree(killed_parts, parts)
    return out, parts


# ------------------------------------------------------------------------------------------------- the lock


def test_force_is_refused_while_another_process_holds_the_lock_and_nothing_is_deleted(grid, killed_parts,
                                                                                      reference, tmp_path, capsys):
    """--force used to remove the work folder before it took the lock: a running build lost its finished
    units. Now the lock comes first, and --force (like any second build) is refused while it is held."""
    out, parts = resume_copy(killed_parts, tmp_path)
    holder = subprocess.Popen([sys.executable, "-c", (
        "import fcntl, sys\n"
        "fh = open(sys.argv[1], 'a')\n"
        "fcntl.flock(fh.fileno(), fcntl.LOCK_EX)\n"
        "print('locked', flush=True)\n"
        "sys.stdin.read()\n"), str(parts / "lock")], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
        text=True)  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "locked"
        before = snapshot(parts)
        for extra in (["--force"], []):
            line = one_line_error(capsys, "build", "--quiet", "--grid", grid, "--out", out, *extra)
            assert "another build is running" in line and str(parts) in line, line
            assert snapshot(parts) == before and not out.exists()
        shutil.copy(reference, out)  # an existing output is not touched either
        kept = out.read_bytes()
        line = one_line_error(capsys, "build", "--quiet", "--grid", grid, "--out", out, "--force")
        assert "another build is running" in line, line
        assert snapshot(parts) == before and out.read_bytes() == kept
    finally:
        holder.stdin.close()
        holder.wait(timeout=30)
    # the lock released: --force discards the folder and builds the table from scratch
    s, _ = build(grid, out, force=True)
    assert s.units_reused == 0 and s.units_computed == N_UNITS
    assert_same_tables(reference, out)
    assert not parts.exists()


# ------------------------------------------------------------------------------------------ damaged units


def member_offsets(path: Path) -> dict:
    """Per .npy member of an .npz: (first byte of its array data, end) in the file, and its header's span."""
    out = {}
    raw = path.read_bytes()
    with zipfile.ZipFile(path) as z:
        for zi in z.infolist():
            assert zi.compress_type == zipfile.ZIP_STORED
            n_name, n_extra = struct.unpack("<HH", raw[zi.header_offset + 26:zi.header_offset + 30])
            start = zi.header_offset + 30 + n_name + n_extra
            end = start + zi.file_size
            major = raw[start + 6]
            n_head = struct.unpack("<H" if major == 1 else "<I", raw[start + 8:start + (10 if major == 1 else 12)])[0]
            head = start + (10 if major == 1 else 12)
            out[zi.filename.removesuffix(".npy")] = {"data": (head + n_head, end), "header": (head, head + n_head)}
    return out


def flip(path: Path, pos: int, bit: int) -> None:
    b = bytearray(path.read_bytes())
    b[pos] ^= 1 << bit
    path.write_bytes(bytes(b))


def test_bit_flips_in_unit_files_are_found_on_resume_and_those_units_computed_again(grid, killed_parts, reference,
                                                                                    tmp_path):
    """One bit flipped in each of the killed build's unit files: in the levels' and the harmonics' data, in
    the rotor state, in an array's header and at a random place. Every unit whose content changed is
    computed again and the table equals the clean build's; nothing raises."""
    rng = np.random.default_rng(17)
    out, parts = resume_copy(killed_parts, tmp_path)
    files = sorted(parts.glob("u*.npz"))
    must = set()
    for n, f in enumerate(files):
        m = member_offsets(f)
        if n < 4:
            member, span = [("levels", "data"), ("harmonics", "data"), ("state", "data"), ("status", "header")][n]
            lo, hi = m[member][span]
            flip(f, int(rng.integers(lo, hi)), int(rng.integers(8)))
            must.add(f.name)
        else:
            flip(f, int(rng.integers(f.stat().st_size)), int(rng.integers(8)))
    s, log = build(grid, out)
    again = {line.split("unit file ")[1].split()[0] for line in log if "computing it again" in line}
    assert must <= again, log
    assert s.units_damaged == len(again) and s.units_reused == len(files) - len(again)
    assert s.units_computed == N_UNITS - s.units_reused
    assert_same_tables(reference, out)


def test_400_single_bit_flips_of_a_unit_file_never_pass_for_a_good_unit(grid, killed_parts, tmp_path):
    """The class of the issue (366 of 400 flips counted as done, some raising TypeError or TokenError): a
    unit file with any one bit flipped is either refused by the resume's check, or reads back exactly the
    original arrays (a flip in zip bookkeeping that numpy does not use). Nothing raises."""
    from tablegen.aircraft import load_aircraft
    from tablegen.build import Unit, _expect, _manifest, _read_unit, load_grid

    aircraft = load_aircraft(BELL)
    g = load_grid(grid, aircraft)
    expect = _expect(_manifest(BELL.read_text(encoding="utf-8"), g), g)
    src = sorted(killed_parts.glob("u*.npz"))[0]
    i, j = int(src.stem[1:5]), int(src.stem[6:10])
    unit = Unit(i, j, float(g.mu[i]), float(g.alpha_tpp[j]), tuple(float(c) for c in g.ct), aircraft, g.settings,
                g.density, g.speed_of_sound)  # fmt: skip
    good, why = _read_unit(src, unit, expect)
    assert good is not None, why
    data = src.read_bytes()
    rng = np.random.default_rng(400)
    path = tmp_path / src.name
    refused = 0
    for pos, bit in zip(rng.integers(len(data), size=400), rng.integers(8, size=400), strict=True):
        b = bytearray(data)
        b[pos] ^= 1 << bit
        path.write_bytes(bytes(b))
        got, why = _read_unit(path, unit, expect)
        if got is None:
            refused += 1
            continue
        assert got.keys() == good.keys() and all(np.array_equal(got[k], good[k]) for k in good), (pos, bit)
    # the arrays are nearly all of the file: nearly every flip is refused
    assert refused >= 360, refused


def test_swapped_and_renamed_unit_files_are_computed_again_not_assembled_in_the_wrong_place(grid, killed_parts,
                                                                                            reference, tmp_path):
    """Two unit files exchanged (two alpha_TPP columns) and one renamed onto a unit not computed yet: each
    holds another unit than its name says, so each is computed again; the table equals the clean build's."""
    out, parts = resume_copy(killed_parts, tmp_path)
    have = sorted(p.name for p in parts.glob("u*.npz"))
    missing = sorted({f"u{i:04d}_{j:04d}.npz" for i in range(2) for j in range(4)} - set(have))
    a, b, c = (parts / n for n in have[:3])
    tmp = parts / "swap"
    a.rename(tmp)
    b.rename(a)
    tmp.rename(b)
    c.rename(parts / missing[0])
    s, log = build(grid, out)
    again = {line.split("unit file ")[1].split()[0] for line in log if "computing it again" in line}
    assert again == {a.name, b.name, missing[0]}, log
    assert all("renamed or moved" in line for line in log if "computing it again" in line), log
    assert s.units_damaged == 3 and s.units_reused == len(have) - 3
    assert_same_tables(reference, out)


# ------------------------------------------------------------------------------------- odd folder contents


def _manifest_as(value):
    return lambda parts: (parts / "manifest.json").write_text(json.dumps(value))


def _replace_by_dir(name):
    def edit(parts):
        p = parts / name
        if p.exists():
            p.unlink()
        p.mkdir()
        (p / "something").write_text("kept")

    return edit


def _symlink(p, target):
    p.unlink()
    p.symlink_to(target)


def _symlink_unit(parts, target):
    _symlink(sorted(parts.glob("u*.npz"))[0], target)


def _unit_as_dir(parts):
    _replace_by_dir(sorted(p.name for p in parts.glob("u*.npz"))[0])(parts)


def _missing_unit_as_dir(parts):
    have = {p.name for p in parts.glob("u*.npz")}
    _replace_by_dir(sorted({f"u{i:04d}_{j:04d}.npz" for i in range(2) for j in range(4)} - have)[0])(parts)


ODD = {
    "manifest is a JSON array": (_manifest_as([1, 2, 3]), "manifest.json holds an array"),
    "manifest is a JSON string": (_manifest_as("manifest"), "manifest.json holds a string"),
    "manifest is a JSON number": (_manifest_as(17), "manifest.json holds a number"),
    "manifest is null": (_manifest_as(None), "manifest.json holds null"),
    "manifest nested too deep": (lambda parts: (parts / "manifest.json").write_text("[" * 100_000 + "]" * 100_000),
                                 "no readable manifest.json"),
    "a unit file is a device": (lambda parts: _symlink_unit(parts, "/dev/zero"), ".npz is not a regular file"),
    "manifest is a device": (lambda parts: _symlink(parts / "manifest.json", "/dev/zero"),
                             "manifest.json is not a regular file"),
    "manifest of odd values": (_manifest_as({"format": ["x"], "shape": {"a": 1}}), "another configuration"),
    "manifest is a directory": (_replace_by_dir("manifest.json"), "manifest.json is a directory"),
    "a unit file is a directory": (_unit_as_dir, ".npz is a directory"),
    "a missing unit is a directory": (_missing_unit_as_dir, ".npz is a directory"),
    "the lock is a directory": (_replace_by_dir("lock"), "lock file"),
    "the table's temporary file is a directory": (_replace_by_dir("table.h5.tmp"), "table.h5.tmp is a directory"),
    "a stale temporary file is a directory": (_replace_by_dir(".u0001_0003.npz.99.tmp"), ".tmp is a directory"),
}


@pytest.mark.parametrize("case", sorted(ODD))
def test_odd_work_folder_contents_are_one_line_and_nothing_is_lost(case, grid, killed_parts, tmp_path, capsys):
    edit, expect = ODD[case]
    out, parts = resume_copy(killed_parts, tmp_path)
    (parts / "lock").unlink()
    edit(parts)

    def content():  # the build may create its lock file
        s = snapshot(parts)
        if s.get("lock") != "dir":
            s.pop("lock", None)
        return s

    before = content()
    line = one_line_error(capsys, "build", "--quiet", "--grid", grid, "--out", out)
    assert expect in line and str(parts) in line, line
    assert content() == before and not out.exists()


# ------------------------------------------------------------------------------------------ the table file


def copy_of(reference: Path, tmp_path: Path, name: str) -> Path:
    p = tmp_path / name
    shutil.copy(reference, p)
    return p


def flip_at(path: Path, offset: int, bit: int) -> None:
    with open(path, "r+b") as fh:
        fh.seek(offset)
        b = fh.read(1)[0]
        fh.seek(offset)
        fh.write(bytes([b ^ (1 << bit)]))


def refused_at_open(path: Path, capsys, *names) -> str:
    with pytest.raises(TableError) as exc:
        open_table(path)
    msg = str(exc.value)
    assert "\n" not in msg and str(path) in msg and all(n in msg for n in names), msg
    line = one_line_error(capsys, "info", path, "--verify")
    assert all(n in line for n in names), line
    return msg


def test_a_bit_flip_in_an_axis_a_state_or_a_root_attribute_is_refused_at_open(reference, tmp_path, capsys):
    """The issue's case: one bit of /axes/mu flipped (0.25 -> 0.2499...), still a valid increasing axis, was
    read as the truth and shifted every level. Now every attribute and small dataset has its CRC-32."""
    axis = copy_of(reference, tmp_path, "axis.h5")
    with h5py.File(axis, "r") as f:
        off = f["axes/mu"].id.get_offset()
        mu1 = float(f["axes/mu"][1])
        state = f["state/theta0"].id.get_offset()
        r_ref = float(f.attrs["reference_radius_m"])
    flip_at(axis, off + 8 + 5, 2)  # mu[1]: a mantissa bit of the float64
    with h5py.File(axis, "r") as f:
        assert float(f["axes/mu"][1]) != mu1 and np.all(np.diff(f["axes/mu"][...]) > 0)  # a plausible axis
    refused_at_open(axis, capsys, "dataset /axes/mu", "checksum")

    theta = copy_of(reference, tmp_path, "theta.h5")
    flip_at(theta, state + 8 * 3 + 2, 0)
    refused_at_open(theta, capsys, "dataset /state/theta0", "checksum")

    attr = copy_of(reference, tmp_path, "attr.h5")
    raw = attr.read_bytes()
    assert raw.count(struct.pack("<d", r_ref)) == 1
    flip_at(attr, raw.index(struct.pack("<d", r_ref)) + 1, 3)
    with h5py.File(attr, "r") as f:
        assert float(f.attrs["reference_radius_m"]) != r_ref
    refused_at_open(attr, capsys, "root attribute reference_radius_m", "checksum")

    edited = copy_of(reference, tmp_path, "edited.h5")  # the same through h5py: a value changed in place
    with h5py.File(edited, "r+") as f:
        f["axes/mu"][1] = 0.24
    refused_at_open(edited, capsys, "dataset /axes/mu")


def _state(reference, idx):
    with open_table(reference) as t:
        return float(t.mu[idx[0]]), float(t.alpha_tpp[idx[1]]), float(t.ct[idx[2]])


def rechecksum(f, key=None, idx=None) -> None:
    """After an edit through h5py, the checksums as a build would write them (the point's of ``key`` at
    ``idx``, then the header's): only the value checks can then find the edit."""
    from tablegen.table import header_digests, point_checksum

    if key is not None:
        f[f"checksums/{key}"][idx] = point_checksum(f[key][idx])
    f.attrs["checksums_json"] = json.dumps({"algorithm": "crc32", "digests": header_digests(f)})


@pytest.mark.parametrize("damage", ["changed code", "NaN code", "NaN harmonic code", "raw bit in a chunk"])
def test_damaged_point_data_is_refused_at_its_first_read_and_by_info_verify(damage, reference, tmp_path, capsys):
    """A point's data changed after the build (through h5py: one code changed, so its checksum differs; or
    the code of NaN written at an ok point with its checksum rewritten, which only the value check finds; or
    one raw bit of its compressed chunk): opening still works (it reads no point), the first read of that
    point is refused naming the dataset and the point, and ``tablegen info --verify`` exits 2 naming them.
    Other points stay readable."""
    from tablegen.table import decode_sphere, encode_sphere

    idx = (0, 1, 0)
    path = copy_of(reference, tmp_path, "point.h5")
    key = "harmonics/total" if damage in ("NaN harmonic code", "raw bit in a chunk") else "levels/total/bvispl_db"
    with h5py.File(path, "r+") as f:
        ds = f[key]
        if damage == "raw bit in a chunk":
            info = ds.id.get_chunk_info_by_coord((*idx, 0, 0, 0))
            offset, size = info.byte_offset, info.size
        elif damage == "changed code":
            v = ds[idx]
            v[3, 2] += 1
            ds[idx] = v
        else:
            lv = decode_sphere(ds[idx], ds.attrs["step_db"])
            lv[(3, 2, 5) if lv.ndim == 3 else (3, 2)] = np.nan
            ds[idx] = encode_sphere(lv, ds.attrs["step_db"])
            rechecksum(f, key, idx)
    if damage == "raw bit in a chunk":
        flip_at(path, offset + size // 2, 4)
    mu, alpha, ct = _state(reference, idx)
    with open_table(path) as t:
        d = t.directions(np.radians([0.0, 180.0]), np.radians([-30.0, 0.0]))
        with pytest.raises(TableError) as exc:
            if key.startswith("harmonics"):
                t.harmonics(mu, alpha, ct, d)
            else:
                t.level(mu, alpha, ct, d, metric="bvispl_db")
        msg = str(exc.value)
        assert f"/{key} at point {idx}" in msg and "\n" not in msg, msg
        if damage.startswith("NaN"):
            assert "an ok point (status 1), holds NaN (code 65535)" in msg, msg
        other = _state(reference, (1, 2, 1))
        assert np.all(np.isfinite(t.harmonics(*other, d).values))
    line = one_line_error(capsys, "info", path, "--verify")
    assert f"/{key} at point {idx}" in line and "1 of 272 point spheres are bad" in line, line


def test_info_verify_passes_the_build_and_a_state_made_non_finite_is_refused(reference, tmp_path, capsys):
    assert main(["info", str(reference), "--verify", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["checksums"] is True and info["format_version"] == 3
    assert info["verify"]["spheres"] == 16 * 17 and info["verify"]["points"] == 16
    assert main(["info", str(reference), "--verify"]) == 0
    assert "verified: 272 point spheres" in capsys.readouterr().out

    # a non-finite state at an ok point is refused at open, even with checksums that match it
    path = copy_of(reference, tmp_path, "state.h5")
    with h5py.File(path, "r+") as f:
        f["state/theta0"][0, 0, 0] = np.nan
        rechecksum(f)
    with pytest.raises(TableError, match=r"/state/theta0 is nan at point \(0, 0, 0\), an ok point"):
        open_table(path)


@pytest.mark.parametrize("version", [1, 2])
def test_a_table_of_an_older_format_version_is_refused_with_the_rebuild_command(version, reference, tmp_path,
                                                                                capsys):
    """A table an older build wrote (format version 1 or 2: float32 levels and mean squares) is refused by the
    reader, ``tablegen info`` (with and without --verify) and a real ``tablegen plot`` in one line that gives
    the ``tablegen build`` command rebuilding it (exit 2)."""
    from tests.conftest import run_cli

    old = copy_of(reference, tmp_path, f"v{version}.h5")
    with h5py.File(old, "r+") as f:
        f.attrs["format_version"] = version
        if version == 1:
            del f["checksums"]
            del f.attrs["checksums_json"]
    cmd = f"tablegen build --aircraft AIRCRAFT.toml --grid GRID.toml --out {old} --force"
    with pytest.raises(TableError) as exc:
        open_table(old)
    assert f"format_version {version} is an older layout" in str(exc.value) and cmd in str(exc.value)
    assert "grid 'integrity', aircraft 'Bell 206B-3'" in str(exc.value)
    for args in (["info", old], ["info", old, "--verify"]):
        line = one_line_error(capsys, *args)
        assert cmd in line, line
    mu, alpha, ct = _state(reference, (0, 0, 0))
    p = run_cli("plot", str(old), "--mu", f"{mu}", "--alpha-tpp-deg", f"{math.degrees(alpha)}", "--ct", f"{ct}",
                "-o", str(tmp_path / "sphere.png"))  # fmt: skip
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert lines[0].startswith("tablegen plot: error: ") and cmd in lines[0], lines[0]
    assert not (tmp_path / "sphere.png").exists()


def _content(path) -> dict:
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda k, o: out.__setitem__(k, o[()]) if hasattr(o, "shape") else None)
        out["@"] = {k: f.attrs[k] for k in f.attrs}
    return out


def _same(a: dict, b: dict) -> bool:
    if a.keys() != b.keys() or a["@"].keys() != b["@"].keys():
        return False
    if not all(np.array_equal(a["@"][k], b["@"][k]) for k in a["@"]):
        return False
    return all(np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f") for k in a if k != "@")


def test_single_bit_flips_anywhere_in_a_table_are_refused_or_harmless(reference, tmp_path):
    """The class: one bit flipped at a random place of the file. Opening and ``Table.verify`` either refuse
    it with one TableError line, or accept a file whose every dataset and root attribute is unchanged (a bit
    in unused space or in bookkeeping HDF5 does not rely on). Nothing else is raised."""
    data = reference.read_bytes()
    good = _content(reference)
    rng = np.random.default_rng(2017)
    path = tmp_path / "flipped.h5"
    refused = 0
    for pos, bit in zip(rng.integers(len(data), size=60), rng.integers(8, size=60), strict=True):
        b = bytearray(data)
        b[pos] ^= 1 << bit
        path.write_bytes(bytes(b))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                with open_table(path) as t:
                    t.verify()
        except TableError as exc:
            assert "\n" not in str(exc), (pos, bit)
            refused += 1
            continue
        assert _same(_content(path), good), f"bit {bit} of byte {pos} was accepted with other data"
    assert refused >= 30, refused  # the rest fell in unused space or bookkeeping HDF5 does not rely on
