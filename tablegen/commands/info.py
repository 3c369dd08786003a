"""``tablegen info FILE [--json]``: what a Q-SAM table holds (docs/table-format.md, "Reading a table").

Axes (count, range, unit), status counts (ok / failed, with the first few failure reasons), provenance
(aircraft, grid, point settings, reference radius, atmosphere, code version, creation time) and the file
size. Human text by default; ``--json`` prints one object with stable keys (``file``, ``file_size_bytes``,
``format``, ``format_version``, ``complete``, ``axes``, ``sources``, ``metrics``, ``n_harmonics``,
``status``, ``provenance``, ``checksums``). A file that is not a complete table is refused with one line
(exit 2). ``--verify`` also reads every grid point of every dataset and checks it against its checksum and,
at an ok point, its values (finite, mean squares >= 0); it exits 2 with one line naming the bad datasets and
points, and refuses a version-1 table (no checksums to verify against). With ``--json`` the result is the
key ``verify``.
"""

from __future__ import annotations

import json
import math
import sys
import warnings

from tablegen.table import AXES, TableWarning, open_table

#: Failed points listed with their reason.
N_REASONS = 5
_ANGLES = ("alpha_tpp", "azimuth", "elevation")


def register(sub) -> None:
    p = sub.add_parser(
        "info",
        help="axes, status counts and provenance of a Q-SAM table",
        description="Axes (ranges, counts, units), status counts (ok / failed with the first reasons), "
        "provenance (aircraft, grid, point settings, code version) and file size of a Q-SAM HDF5 table.",
    )
    p.add_argument("file", metavar="FILE", help="the table (.h5), written by tablegen build")
    p.add_argument("--json", action="store_true", help="print one JSON object with stable keys")
    p.add_argument("--verify", action="store_true",
                   help="also read every grid point and check it against its checksum and its values; exit 2 "
                   "naming what is bad")  # fmt: skip
    p.set_defaults(func=run)


def table_info(t) -> dict:
    """The ``--json`` record of an open :class:`tablegen.table.Table`."""
    axes = {}
    for name in AXES:
        v = getattr(t, name)
        rec = {"count": int(v.size), "min": float(v[0]), "max": float(v[-1]),
               "unit": "rad" if name in _ANGLES else "1", "values": [float(x) for x in v]}  # fmt: skip
        if name in _ANGLES:
            rec["min_deg"] = math.degrees(rec["min"])
            rec["max_deg"] = math.degrees(rec["max"])
        axes[name] = rec
    prov = t.provenance
    prov.pop("aircraft_toml")
    prov.pop("grid_toml")
    return {
        "file": str(t.path),
        "file_size_bytes": t.path.stat().st_size,
        "format": t.attrs["format"],
        "format_version": t.attrs["format_version"],
        "complete": True,
        "axes": axes,
        "sources": list(t.sources),
        "metrics": list(t.metrics),
        "n_harmonics": t.n_harmonics,
        "status": t.status_counts(N_REASONS),
        "provenance": prov,
        "checksums": t.checksums,
    }


def _size(n: int) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000.0
    return ""  # pragma: no cover


def _text(info: dict) -> str:
    p = info["provenance"]
    lines = [
        f"table: {info['file']} ({_size(info['file_size_bytes'])}), {info['format']} version "
        f"{info['format_version']}, complete",
        f"aircraft: {p['aircraft_name']} (sha256 {str(p['aircraft_sha256'])[:16]}..., "
        f"{'matches' if p['aircraft_sha256_matches'] else 'does NOT match'} the stored aircraft text)",
        f"grid: {p['grid_name']}; built {p['created_utc']} by qsam {p['code_version']}",
        f"sphere radius r_ref {p['reference_radius_m']:.4g} m; atmosphere {p['density_kg_m3']:.4g} kg/m^3, "
        f"c = {p['speed_of_sound_m_s']:.4g} m/s; {p['n_blades']} blades, BPF {p['bpf_hz']:.4g} Hz, "
        f"R = {p['rotor_radius_m']:.4g} m, tip speed {p['tip_speed_m_s']:.4g} m/s, nominal C_T {p['nominal_ct']:.4g}",
        "axes:",
    ]
    for name, a in info["axes"].items():
        if "min_deg" in a:
            step = ""
            if a["count"] > 1:
                d = [math.degrees(y - x) for x, y in zip(a["values"][:-1], a["values"][1:], strict=True)]
                step = f", step {d[0]:.4g} deg" if max(d) - min(d) < 1e-6 else ", steps vary"
            lines.append(f"  {name:10s} {a['count']:4d}  {a['min_deg']:9.4g} .. {a['max_deg']:.4g} deg{step} "
                         "(stored in rad)")
        else:
            lines.append(f"  {name:10s} {a['count']:4d}  {a['min']:9.4g} .. {a['max']:.4g} [{a['unit']}]")
    lines.append(f"sources: {', '.join(info['sources'])}; metrics: {', '.join(info['metrics'])}; "
                 f"harmonics: BPF 1..{info['n_harmonics']}")
    s = info["status"]
    lines.append(f"status: {s['points']} points, {s['ok']} ok, {s['failed']} failed")
    for f in s["failed_first"]:
        lines.append(f"  failed at mu {f['mu']:.4g}, alpha_TPP {math.degrees(f['alpha_tpp']):.4g} deg, "
                     f"C_T {f['ct']:.4g}: {f['reason']}")
    if s["failed"] > len(s["failed_first"]):
        lines.append(f"  ... and {s['failed'] - len(s['failed_first'])} more")
    if not info["checksums"]:
        lines.append("checksums: none (format version 1): damage to the data cannot be detected; rebuild the table")
    v = info.get("verify")
    if v:
        lines.append(f"verified: {v['spheres']} point spheres ({v['points']} points x {v['datasets']} datasets) "
                     f"match their checksums and hold valid values ({v['seconds']:.2f} s)")
    return "\n".join(lines)


def run(args) -> int:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", TableWarning)
        t = open_table(args.file, require_checksums=args.verify)
    for w in caught:
        if issubclass(w.category, TableWarning):
            print(f"tablegen info: warning: {w.message}", file=sys.stderr)
    with t:
        info = table_info(t)
        if args.verify:
            info["verify"] = t.verify()
    print(json.dumps(info, indent=2) if args.json else _text(info))
    return 0
