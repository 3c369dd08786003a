"""``tablegen build``: the Q-SAM noise table of an aircraft over a grid of table points (docs/table-format.md).

Every (mu, alpha_TPP, C_T) of the grid file is computed with the one table-point pipeline
(:func:`tablegen.point.table_point`) on the full table sphere; the result is one HDF5 file. A build that is
killed resumes from its work folder (``<out>.parts/``) when started again with the same command; the logic
is in :mod:`tablegen.build`.
"""

from __future__ import annotations

import errno
import json
import sys
from pathlib import Path

from tablegen.aircraft import DEFAULT_AIRCRAFT


def register(sub) -> None:
    p = sub.add_parser(
        "build",
        help="build the HDF5 noise table of an aircraft over a grid of (mu, alpha_TPP, C_T)",
        description="Compute every table point of a grid file (levels, per-harmonic mean squares per source, "
        "rotor state; docs/table-format.md) and write one HDF5 table. Finished work is kept in <out>.parts/ "
        "so that a killed build resumes when the same command is run again.",
    )
    p.add_argument("--aircraft", default=str(DEFAULT_AIRCRAFT), metavar="FILE.toml",
                   help="aircraft description (default: the shipped Bell 206B-3, configs/bell206b3.toml)")  # fmt: skip
    p.add_argument("--grid", required=True, metavar="GRID",
                   help="grid file (TOML, docs/table-format.md) or a shipped grid's name: quick, default")
    p.add_argument("--out", required=True, metavar="FILE.h5", help="output table (HDF5)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local worker processes (default: the number of cores; 1 = this process, with a "
                   "multi-threaded FW-H kernel)")  # fmt: skip
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the points on this Dask distributed scheduler instead (extra 'cluster')")  # fmt: skip
    p.add_argument("--force", action="store_true",
                   help="overwrite an existing output and discard an unfinished build's work folder (refused "
                   "while another build runs on it)")  # fmt: skip
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


def _size(n: int) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000.0
    return f"{n} B"  # pragma: no cover


#: The errors of a write that fails for want of room (not a bug): one line, the finished work kept.
_WRITE_ERRNOS = frozenset(getattr(errno, n) for n in ("ENOSPC", "EDQUOT", "EFBIG", "EROFS")
                          if hasattr(errno, n))


def run(args) -> int:
    from tablegen.build import build_table
    from tablegen.commands.maneuver_noise import max_worker_processes
    from tablegen.errors import InputRangeError
    from tablegen.files import output

    # the output checked before any work like every other output (not an input, a directory that takes a new
    # file); the assembled table is still renamed into place by build_table, whose own checks (the suffix, a
    # missing folder made one level deep, as tables/ in a fresh checkout) come first
    out = Path(args.out)
    if out.suffix.lower() in (".h5", ".hdf5") and out.parent.is_dir():
        output("--out", args.out, inputs=[("--aircraft", args.aircraft), ("--grid", args.grid)], example="table.h5")
    if args.workers is not None and args.scheduler is None:
        cpus = max_worker_processes()
        if not 1 <= args.workers <= cpus:
            raise InputRangeError(f"--workers: {args.workers}; expected 1 to {cpus} (the number of CPUs this process "
                                  "may run on: each worker is one interpreter with its own memory)")
    try:
        s = build_table(args.aircraft, args.grid, args.out, workers=args.workers, scheduler=args.scheduler,
                        force=args.force, progress=not args.quiet)  # fmt: skip
    except KeyboardInterrupt:
        print(f"tablegen build: interrupted; the finished work is kept in {args.out}.parts/: run the same command "
              "again to resume", file=sys.stderr)  # fmt: skip
        return 130
    except OSError as exc:
        if exc.errno not in _WRITE_ERRNOS:
            raise
        # a unit file, the manifest or the table that cannot be written (a full disk, a quota, a file-size limit):
        # one line; the units already written stay in the work folder and the same command resumes from them
        from tablegen.files import OutputError

        where = exc.filename or f"{args.out}.parts/"
        raise OutputError(f"--out: cannot write {str(where)!r}: {exc.strerror or exc}; the finished units are kept in "
                          f"{args.out}.parts/: make room and run the same command again to resume") from None
    if args.json:
        print(json.dumps(s.to_dict()))
        return 0
    n_mu, n_al, n_ct = s.shape
    cpu = f", CPU {s.cpu_s:.1f} s" if s.cpu_s is not None else ""
    print(f"tablegen build: wrote {s.out} ({_size(s.file_bytes)}): grid {s.grid_name}, {n_mu} x {n_al} x {n_ct} "
          f"points (mu, alpha_TPP, C_T) on {s.n_directions[0]} x {s.n_directions[1]} directions")
    again = f" ({s.units_damaged} of them again: damaged or misplaced files)" if s.units_damaged else ""
    print(f"  points: {s.points_ok} ok, {s.points_failed} failed; units: {s.units_computed} computed{again}, "
          f"{s.units_reused} reused, on {s.executor}; wall {s.wall_s:.1f} s{cpu}, HDF5 assembly "
          f"{s.assemble_s:.1f} s")
    for f in s.failures[:5]:
        print(f"  failed: mu {f['mu']:g}, alpha_TPP {f['alpha_tpp_deg']:g} deg, C_T {f['ct']:.5f}: {f['reason']}")
    if s.points_failed > 5:
        print(f"  ... {s.points_failed - 5} more failed points (state/status = 2, state/reason in the table)")
    return 0
