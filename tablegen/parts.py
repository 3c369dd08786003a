"""The crash-safe parts store of the table build: the work folder ``<out>.parts/`` (docs/table-format.md,
"Building a table").

HDF5 is not crash-safe, so points are never written into the table incrementally. Each finished unit
(:mod:`tablegen.work`) is written as its own ``.npz`` file into the work folder, under a temporary name that
is renamed atomically; a ``manifest.json`` there records the configuration (aircraft sha256, grid, point
settings, atmosphere, code version). Every unit file carries the sha256 of its arrays and of the manifest. A
build started again with the same command verifies every unit file whole (its checksum, the manifest it
belongs to, and that the indices, axis values, sphere and shapes it stores are those of the unit its name
says) and computes only the missing and the bad ones; a work folder of another configuration is refused
(``--force`` discards it). Everything in the work folder happens under its lock (:func:`_lock`; ``--force``
too: a build that runs keeps its work).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import shutil
import stat
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tablegen.acoustics.observers import sphere_grid
from tablegen.errors import InputRangeError, UserError
from tablegen.files import MAX_CONFIG_BYTES, file_kind, open_problem, read_input
from tablegen.grid import Grid
from tablegen.point import METRICS, N_HARMONICS
from tablegen.work import STATE_NAMES, TABLE_SOURCES, CheckUnit, Unit

PARTS_SUFFIX = ".parts"
MANIFEST = "manifest.json"
LOCK = "lock"
#: The table while it is assembled, in the work folder.
TMP_TABLE = "table.h5.tmp"
PARTS_FORMAT = "qsam-build-parts"


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _atomic_write_bytes(path: Path, write: Callable) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        write(fh)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def _unit_checksum(arrays: dict) -> str:
    """sha256 over a unit file's arrays (every one but ``checksum``: name, dtype, shape and bytes)."""
    h = hashlib.sha256()
    for k in sorted(arrays):
        if k == "checksum":
            continue
        a = np.ascontiguousarray(arrays[k])
        h.update(f"{k}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _save_unit(parts: Path, name: str, result: dict, fingerprint: str) -> None:
    arrays = {k: np.asarray(v) for k, v in result.items()}
    arrays["manifest_sha256"] = np.asarray(fingerprint)
    arrays["checksum"] = np.asarray(_unit_checksum(arrays))
    _atomic_write_bytes(parts / f"{name}.npz", lambda fh: np.savez(fh, **arrays))


_UNIT_KEYS = {"levels", "harmonics", "azimuth", "elevation", "bpf", "i_mu", "i_alpha", "mu", "alpha_tpp", "ct",
              "state", "status", "reason", "wall_s", "cpu_s", "manifest_sha256", "checksum"}  # fmt: skip
#: Damaged unit files named one by one in the log; the rest are counted.
N_DAMAGED_LOGGED = 10


@dataclass(frozen=True)
class _Expect:
    """What every unit file of this build must hold besides its own indices and axis values."""

    fingerprint: str  # sha256 of the manifest
    n_ct: int
    azimuth: np.ndarray
    elevation: np.ndarray


def _expect(want: dict, grid: Grid) -> _Expect:
    az, el = sphere_grid(math.radians(grid.settings.sphere_step_deg))
    return _Expect(_fingerprint(want), grid.ct.size, az, el)


def _is(a, kind: str, shape: tuple) -> bool:
    return a.dtype.kind in kind and a.shape == shape


def _load_verified(path: Path, keys: set, expect: _Expect) -> tuple[dict | None, str]:
    """A unit or check-point file read whole, with its arrays ``keys``, its checksum and its build's manifest
    verified: ``(arrays, "")`` or ``(None, why not)`` ("missing", not a file, unreadable, damaged, of another
    build)."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None, "missing"
    except OSError as exc:
        return None, f"cannot be read ({exc.strerror})"
    if not stat.S_ISREG(st.st_mode):
        return None, "is not a regular file"
    try:
        with np.load(path, allow_pickle=False) as z:
            lacking = keys - set(z.files)
            if lacking:
                return None, f"is incomplete (no {sorted(lacking)[0]!r} array)"
            d = {k: z[k] for k in z.files}
    except Exception as exc:  # damaged bytes make zipfile's and numpy's parsers raise almost anything
        return None, f"is unreadable ({type(exc).__name__})"
    c = d["checksum"]
    if not (_is(c, "U", ()) and c.item() == _unit_checksum(d)):
        return None, "does not match its checksum (damaged)"
    m = d["manifest_sha256"]
    if not (_is(m, "U", ()) and m.item() == expect.fingerprint):
        return None, "belongs to another build (its manifest differs)"
    return d, ""


def _bad_shape(d: dict, shapes: dict) -> str:
    """What is wrong with the arrays of a unit file against ``{name: (dtype kinds, shape)}`` ("" if nothing)."""
    for k, (kind, shape) in shapes.items():
        if not _is(d[k], kind, shape):
            return f"holds {k} of type {d[k].dtype} and shape {d[k].shape}; expected {shape}"
    return ""


def _read_unit(path: Path, unit: Unit, expect: _Expect) -> tuple[dict | None, str]:
    """A unit file verified whole: ``(arrays, "")``, or ``(None, why not)`` ("missing", damaged, of another
    build, or holding another unit than its name says); the unit is then computed again."""
    d, why = _load_verified(path, _UNIT_KEYS, expect)
    if d is None:
        return None, why
    if not all(_is(d[k], "iu", ()) for k in ("i_mu", "i_alpha")) or (int(d["i_mu"]), int(d["i_alpha"])) != (
            unit.i_mu, unit.i_alpha):  # fmt: skip
        held = (d["i_mu"].tolist(), d["i_alpha"].tolist())
        return None, f"holds unit {held}, not ({unit.i_mu}, {unit.i_alpha}) (renamed or moved?)"
    n_ct, n_az, n_el = expect.n_ct, expect.azimuth.size, expect.elevation.size
    ns, nm = len(TABLE_SOURCES), len(METRICS)
    shapes = {
        "mu": ("f", ()), "alpha_tpp": ("f", ()), "ct": ("f", (n_ct,)), "bpf": ("f", ()),
        "azimuth": ("f", (n_az,)), "elevation": ("f", (n_el,)), "levels": ("f", (ns, nm, n_ct, n_az, n_el)),
        "harmonics": ("f", (ns, n_ct, n_az, n_el, N_HARMONICS)), "state": ("f", (len(STATE_NAMES), n_ct)),
        "status": ("i", (n_ct,)), "reason": ("U", (n_ct,)),
    }  # fmt: skip
    bad = _bad_shape(d, shapes)
    if bad:
        return None, bad
    if d["mu"].item() != unit.mu or d["alpha_tpp"].item() != unit.alpha_tpp or d["ct"].tolist() != list(unit.ct):
        return None, (f"holds mu {d['mu'].item():.6g}, alpha_TPP {math.degrees(d['alpha_tpp'].item()):.6g} deg "
                      "and C_T values other than the grid's at its place")  # fmt: skip
    if unit.node_alpha_tpp and not (_is(d.get("node_alpha_tpp", np.zeros(0)), "f", (n_ct,))
                                    and d["node_alpha_tpp"].tolist() == list(unit.node_alpha_tpp)):
        return None, "holds other alpha_TPP values of its ridge-aligned column than the grid's at its place"
    if not (np.array_equal(d["azimuth"], expect.azimuth) and np.array_equal(d["elevation"], expect.elevation)):
        return None, "holds another sphere than the grid's point settings give"
    if not (np.all((d["status"] == 1) | (d["status"] == 2)) and math.isfinite(d["bpf"].item())):
        return None, "holds a status other than 1 or 2, or a non-finite BPF"
    return d, ""


_CHECK_KEYS_NPZ = {"check_index", "mu", "alpha_tpp", "ct", "azimuth", "elevation", "levels", "status", "reason",
                   "wall_s", "cpu_s", "manifest_sha256", "checksum"}  # fmt: skip


def _read_check_unit(path: Path, unit: CheckUnit, expect: _Expect) -> tuple[dict | None, str]:
    """A check-point file verified whole, as :func:`_read_unit` verifies a grid unit: its checksum, its build
    (manifest), its index, state and directions, the shapes; ``(arrays, "")`` or ``(None, why not)``."""
    d, why = _load_verified(path, _CHECK_KEYS_NPZ, expect)
    if d is None:
        return None, why
    if not _is(d["check_index"], "iu", ()) or int(d["check_index"]) != unit.index:
        return None, f"holds check point {d['check_index'].tolist()}, not {unit.index} (renamed or moved?)"
    n = len(unit.azimuth)
    shapes = {"mu": ("f", ()), "alpha_tpp": ("f", ()), "ct": ("f", ()), "azimuth": ("f", (n,)),
              "elevation": ("f", (n,)), "levels": ("f", (len(METRICS), n)), "status": ("i", ()),
              "reason": ("U", ())}  # fmt: skip
    bad = _bad_shape(d, shapes)
    if bad:
        return None, bad
    if (d["mu"].item(), d["alpha_tpp"].item(), d["ct"].item()) != (unit.mu, unit.alpha_tpp, unit.ct) or not (
            d["azimuth"].tolist() == list(unit.azimuth) and d["elevation"].tolist() == list(unit.elevation)):
        return None, "holds another state or other directions than the grid's [check] gives at its place"
    if int(d["status"]) not in (1, 2):
        return None, "holds a status other than 1 or 2"
    return d, ""


def _read_any(parts: Path, u, expect: _Expect) -> tuple[dict | None, str]:
    path = parts / f"{u.name}.npz"
    return _read_check_unit(path, u, expect) if isinstance(u, CheckUnit) else _read_unit(path, u, expect)


def _odd_entries(parts: Path, units: list) -> None:
    """Refuse (one line) a directory or another non-file where the build writes or reads a file."""
    names = [f"{u.name}.npz" for u in units] + [MANIFEST, TMP_TABLE] + sorted(p.name for p in parts.glob(".*.tmp"))
    for n in names:
        try:
            mode = os.stat(parts / n).st_mode
        except FileNotFoundError:
            continue
        except OSError as exc:
            raise InputRangeError(f"--out: work folder {str(parts)!r}: {n} cannot be read ({exc.strerror}); "
                                  "expected a file written by tablegen build") from None  # fmt: skip
        if not stat.S_ISREG(mode):
            kind = "a directory" if stat.S_ISDIR(mode) else "not a regular file"
            raise InputRangeError(f"--out: work folder {str(parts)!r}: {n} is {kind}; expected a file written by "
                                  "tablegen build (remove it, or rerun with --force to discard the work folder)")


def _clear_parts(parts: Path) -> None:
    """--force, under the lock: everything in the work folder but the lock file goes."""
    try:
        for p in parts.iterdir():
            if p.name == LOCK:
                continue
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
    except OSError as exc:
        raise InputRangeError(f"--force: cannot empty the work folder {str(parts)!r} ({exc.strerror}: "
                              f"{exc.filename}); expected a folder tablegen build can write") from None  # fmt: skip


def code_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("qsam")
    except PackageNotFoundError:  # a source tree that is not installed
        from tablegen import __version__

        return __version__


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _manifest(aircraft_text: str, grid: Grid) -> dict:
    return {
        "format": PARTS_FORMAT,
        "aircraft_sha256": _sha256(aircraft_text),
        "grid_sha256": _sha256(grid.text),
        "point_settings_json": json.dumps(grid.settings.to_dict(), sort_keys=True),
        "density_kg_m3": grid.density,
        "speed_of_sound_m_s": grid.speed_of_sound,
        "shape": list(grid.shape),
        "code_version": code_version(),
    }


def _fingerprint(want: dict) -> str:
    return _sha256(json.dumps(want, sort_keys=True))


_JSON_KINDS = {list: "an array", str: "a string", int: "a number", float: "a number", bool: "true or false",
               type(None): "null"}  # fmt: skip


def _prepare_manifest(parts: Path, want: dict) -> None:
    """Under the lock: check the work folder's manifest, or write it into a folder without one."""
    if os.path.lexists(parts / MANIFEST):
        _check_manifest(parts, want)
        return
    if any(parts.glob("u*.npz")):
        raise InputRangeError(f"--out: work folder {str(parts)!r} holds unit files but no {MANIFEST}; expected the "
                              "parts of an unfinished build with its manifest (rerun with --force to discard the "
                              "folder)")  # fmt: skip
    try:
        _atomic_write_bytes(parts / MANIFEST, lambda fh: fh.write(json.dumps(want, indent=1).encode()))
    except OSError as exc:
        raise InputRangeError(f"--out: cannot write {MANIFEST} into the work folder {str(parts)!r} "
                              f"({exc.strerror}); expected a writable directory") from None  # fmt: skip


def _check_manifest(parts: Path, want: dict) -> None:
    path = parts / MANIFEST
    try:
        have = json.loads(read_input("--out", path, expected="the manifest", max_bytes=MAX_CONFIG_BYTES))
    except (UserError, ValueError, RecursionError, MemoryError):
        raise InputRangeError(f"--out: work folder {str(parts)!r} has no readable {MANIFEST}; expected the parts "
                              "of an unfinished build (rerun with --force to discard the folder)") from None
    if not isinstance(have, dict):
        kind = _JSON_KINDS.get(type(have), type(have).__name__)
        raise InputRangeError(f"--out: work folder {str(parts)!r}: {MANIFEST} holds {kind}, not the object "
                              "tablegen build writes; expected the manifest of an unfinished build (rerun with "
                              "--force to discard the folder)")  # fmt: skip
    for key, value in want.items():
        if have.get(key) != value:
            shown = (lambda v: (str(v)[:16] + "...") if len(str(v)) > 19 else str(v))  # noqa: E731
            raise InputRangeError(
                f"--out: work folder {str(parts)!r} holds the results of another configuration ({key} "
                f"{shown(have.get(key))} there, {shown(value)} now); expected the same aircraft, grid, settings and "
                "code version to resume (rerun with --force to discard them, or choose another --out)"
            )


@contextlib.contextmanager
def _lock(parts: Path):
    """Only one build per work folder (released by the kernel when the process dies, even on SIGKILL).

    Creates the work folder if needed and takes the lock before anything in it is read, written or removed.
    A build that finished may remove the folder between our open and our lock: the lock is then on a file
    that is gone (another inode than the path's), and is taken again.
    """
    import fcntl

    path = parts / LOCK
    for _ in range(5):
        try:
            parts.mkdir(exist_ok=True)
        except OSError as exc:
            raise InputRangeError(f"--out: cannot create the work folder {str(parts)!r} ({exc.strerror}); "
                                  "expected a writable directory") from None  # fmt: skip
        fd = _open_lock(path)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise InputRangeError(f"--out: another build is running on {str(parts)!r}; expected one build per "
                                  "output (nothing was changed; wait for it, or stop it first)") from None  # fmt: skip
        try:
            same = os.path.samestat(os.stat(path), os.fstat(fd))
        except OSError:
            same = False
        if same:
            break
        os.close(fd)
    else:
        raise InputRangeError(f"--out: the work folder {str(parts)!r} was removed again and again while its lock "
                              "was taken; expected one build per output")  # fmt: skip
    try:
        yield
    finally:
        os.close(fd)


def _open_lock(path: Path) -> int:
    """The lock file, created if missing, opened without blocking (``O_NONBLOCK``: a FIFO in its place is not
    waited on) and refused with one line unless it is a regular file."""
    flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags, 0o666)
    except OSError as exc:
        why = open_problem(exc)
        if why.startswith("cannot be opened"):
            why = f"cannot be opened or created ({exc.strerror})"
    else:
        try:
            why = file_kind(os.fstat(fd).st_mode)
        except OSError as exc:
            why = f"cannot be read ({exc.strerror})"
        if why is not None:
            os.close(fd)
    if why is not None:
        raise InputRangeError(f"--out: the work folder's lock file {str(path)!r} {why}; expected a regular file "
                              "tablegen build creates there (remove what is in its place, or rerun elsewhere)")
    return fd


def _unit_for_assembly(parts: Path, u, expect: _Expect) -> dict:
    d, why = _read_any(parts, u, expect)
    if d is None:
        raise InputRangeError(f"--out: unit file {u.name}.npz in {str(parts)!r} {why}, after it was checked; "
                              "expected it to stay (rerun the same command to compute it again)")  # fmt: skip
    return d


