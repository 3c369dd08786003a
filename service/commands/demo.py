"""``qsam demo``: the main job on the shipped defaults (the README's first command).

``tablegen build --grid quick`` (or the ``--table`` given) -> ``tablegen simulate --out FILE.tlog`` (real
MAVLink) -> :func:`service.commands.replay.replay`, the job of ``qsam replay``, with its CSV and plot, through
the shipped configs/service.toml. The two ``tablegen`` steps run as programs: the service's layer never imports
the builder (docs/architecture.md §7).
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path


def register(sub) -> None:
    d = sub.add_parser("demo", help="the main job: build the quick table, simulate a manoeuvre, replay it",
                       description="The main job on the shipped defaults: build (or reuse) the quick table with "
                       "`tablegen build --grid quick`, fly one of the seed's §5.3 manoeuvres with `tablegen simulate "
                       "--out FILE.tlog` (real MAVLink), and replay it with `qsam replay` (CSV and plot) through the "
                       "shipped configs/service.toml.")  # fmt: skip
    d.add_argument("--out-dir", default="out", help="output folder (default out/)")
    d.add_argument("--maneuver", default="cyclic-climb-4425", metavar="NAME",
                   help="manoeuvre file in configs/maneuvers/ (default cyclic-climb-4425, the seed's cyclic "
                   "pull-up with a 4425 N m pitching moment)")  # fmt: skip
    d.add_argument("--table", default=None, metavar="FILE.h5",
                   help="use this table instead of building OUT_DIR/quick.h5")
    d.set_defaults(func=run)


def run(args) -> int:
    """``qsam demo``: tablegen build (quick grid) -> tablegen simulate (.tlog) -> qsam replay (CSV + plot)."""
    from service.commands.replay import replay
    from tablegen.aircraft import CONFIG_DIR
    from tablegen.errors import InputRangeError
    from tablegen.files import distinct, output, output_dir

    man = Path(CONFIG_DIR) / "maneuvers" / f"{args.maneuver}.toml"
    if not man.is_file():
        names = ", ".join(sorted(p.stem for p in (Path(CONFIG_DIR) / "maneuvers").glob("*.toml")))
        raise InputRangeError(f"--maneuver: {args.maneuver!r} is not a shipped manoeuvre; expected one of {names}")
    inputs = [("--table", args.table)]
    out = output_dir("--out-dir", args.out_dir, inputs=inputs)
    csv_path, png_path = out / f"{args.maneuver}-replay.csv", out / f"{args.maneuver}-replay.png"
    # every file the demo writes, checked before the build: none may be the --table it reads
    planned = [output("--out-dir", p, inputs=inputs) for p in (out / f"{args.maneuver}.tlog", csv_path, png_path)]
    if args.table is None:
        planned.append(output("--out-dir", out / "quick.h5"))
    distinct(*planned)
    table = Path(args.table) if args.table else out / "quick.h5"
    if args.table is None and not table.exists():
        from tablegen.files import read_toml

        axes = read_toml("grid", Path(CONFIG_DIR) / "grids" / "quick.toml")[0].get("axes", {})
        n = math.prod(len(v) for v in axes.values())  # the service's layer does not import the builder
        print(f"[1/3] building the quick table {table} ({n} points; resumable: run the demo again if stopped)",
              flush=True)  # fmt: skip
        _tablegen("build", "--grid", "quick", "--out", str(table))
    else:
        print(f"[1/3] table: {table}", flush=True)
    tlog = out / f"{args.maneuver}.tlog"
    print(f"[2/3] simulating {args.maneuver} as a MAVLink telemetry log {tlog}", flush=True)
    _tablegen("simulate", "--maneuver", str(man), "--out", str(tlog))
    print(f"[3/3] qsam replay {tlog} through {table}", flush=True)
    return replay(str(tlog), table=str(table), out=str(csv_path), plot=str(png_path), quiet=True)


def _tablegen(*cmd) -> None:
    """Run ``tablegen CMD...`` as a program (its output is the user's); a failure is one line."""
    from tablegen.errors import InputRangeError

    p = subprocess.run([sys.executable, "-m", "tablegen.cli", *cmd])
    if p.returncode != 0:
        raise InputRangeError(f"demo: 'tablegen {' '.join(cmd)}' failed with exit code {p.returncode}")
