"""``tablegen info FILE [--json]``: what a Q-SAM table holds (docs/table-format.md, "Reading a table").

Axes (count, range, unit), status counts (ok / failed, with the first few failure reasons), provenance
(aircraft, grid, point settings, reference radius, atmosphere, code version, creation time) and the file
size. Human text by default; ``--json`` prints one object with stable keys (``file``, ``file_size_bytes``,
``format``, ``format_version``, ``complete``, ``axes``, ``sources``, ``metrics``, ``n_harmonics``,
``status``, ``provenance``, ``checksums``, ``harmonic_sources``, ``storage``, ``check``, ``alpha_axis``,
``ridge``; a ridge-aligned table lists its second axis as ``axes.alpha_offset``). A file that is not a
complete table is refused with one line (exit 2), a table of an older format version with the command that
rebuilds it. ``--verify`` also reads every grid point of every dataset and checks it against its checksum
and, at an ok point, its values (no NaN code); it exits 2 with one line naming the bad datasets and points.
With ``--json`` the result is the key ``verify``.

The table's own error (docs/table-format.md, "The table's own error"): for a table built with check points
the text lists the grid cells whose measured interpolation error is above the limits (BVISPL 1.5 dB, OASPL
1 dB over loud directions), the largest first (the first :data:`N_CELLS`; ``--json``: all, key ``check``).
"""

from __future__ import annotations

import json
import math
import sys
import warnings

from tablegen.table import AXES, TableWarning, open_table

#: Failed points listed with their reason.
N_REASONS = 5
#: Cells above the check limits listed in the text (--json lists all).
N_CELLS = 20
_ANGLES = ("alpha_tpp", "alpha_offset", "azimuth", "elevation")
#: mu values whose alpha_TPP range the text lists for a ridge-aligned table (--json lists every mu).
N_RIDGE_MU = 6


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
        if name == "alpha_tpp" and t.ridge_cap is not None:
            name = "alpha_offset"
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
        "harmonic_sources": list(t.harmonic_sources),
        "storage": t.storage(),
        "check": t.check_report(),
        "alpha_axis": t.alpha_axis,
        "ridge": _ridge(t),
    }


def _ridge(t) -> dict | None:
    """A ridge-aligned table's cap and the alpha_TPP range its nodes cover at each mu (None for a plain one)."""
    if t.ridge_cap is None:
        return None
    a = t.node_alpha_tpp
    return {"cap_deg": math.degrees(t.ridge_cap),
            "alpha_tpp_deg_by_mu": [{"mu": float(m), "min_deg": math.degrees(float(a[i].min())),
                                     "max_deg": math.degrees(float(a[i].max()))} for i, m in enumerate(t.mu)]}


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
    r = info.get("ridge")
    if r:
        by = r["alpha_tpp_deg_by_mu"]
        pick = sorted({round(i * (len(by) - 1) / max(N_RIDGE_MU - 1, 1)) for i in range(N_RIDGE_MU)})
        lines.append(f"  ridge-aligned: alpha_TPP = s(mu, C_T) + alpha_offset, s = min(atan(C_T / (2 mu^2)), "
                     f"{r['cap_deg']:g} deg); alpha_TPP covered: " + ", ".join(
                         f"mu {by[i]['mu']:.4g} {by[i]['min_deg']:.3g}..{by[i]['max_deg']:.3g} deg" for i in pick))
    lines.append(f"sources: {', '.join(info['sources'])}; metrics: {', '.join(info['metrics'])}; "
                 f"harmonics: BPF 1..{info['n_harmonics']}")
    s = info["status"]
    lines.append(f"status: {s['points']} points, {s['ok']} ok, {s['failed']} failed")
    for f in s["failed_first"]:
        off = f" (offset {math.degrees(f['alpha_offset']):.4g} deg)" if "alpha_offset" in f else ""
        lines.append(f"  failed at mu {f['mu']:.4g}, alpha_TPP {math.degrees(f['alpha_tpp']):.4g} deg{off}, "
                     f"C_T {f['ct']:.4g}: {f['reason']}")
    if s["failed"] > len(s["failed_first"]):
        lines.append(f"  ... and {s['failed'] - len(s['failed_first'])} more")
    st = info["storage"]
    per = st["step_db"]["per_source"]
    per = "" if per is None or math.isnan(per) else f", per source {per:g} dB"
    lines.append(f"storage: levels and harmonics in dB as uint16 codes, {st['bytes_per_point']:.0f} bytes a point "
                 f"in the file; steps: total {st['step_db']['total']:g} dB{per}; harmonics of "
                 f"{', '.join(info['harmonic_sources'])}")
    lines += _check_lines(info["check"])
    v = info.get("verify")
    if v:
        lines.append(f"verified: {v['spheres']} point spheres ({v['points']} points x {v['datasets']} datasets) "
                     f"match their checksums and hold valid values ({v['seconds']:.2f} s)")
    return "\n".join(lines)


def _check_lines(c) -> list[str]:
    if c is None:
        return ["check: none (the grid had no [check] table): the table does not know its own interpolation error"]
    lim = c["limits_db"]
    mx, p99 = c["max_error_db"], c["p99_error_db"]

    def db(v):
        return "-" if v is None else f"{v:.2f} dB"

    s = c["settings"]
    lines = [f"check: {c['points']} check points ({c['points_ok']} ok) at {s.get('directions')} random directions "
             f"each, in {c['cells_checked']} of {c['cells']} cells; interpolation error over loud directions "
             f"(BVISPL >= {c['loud_db']['bvispl_db']:g} dB, OASPL >= {c['loud_db']['oaspl_db']:g} dB at r_ref): "
             f"BVISPL max {db(mx['bvispl_db'])}, p99 {db(p99.get('bvispl_db'))}; OASPL max {db(mx['oaspl_db'])}, "
             f"p99 {db(p99.get('oaspl_db'))}"]
    above = c["above_limits"]
    lines.append(f"cells above the limits (BVISPL {lim['bvispl_db']:g} dB, OASPL {lim['oaspl_db']:g} dB): "
                 f"{len(above)}" + (":" if above else ""))
    for cell in above[:N_CELLS]:
        a0, a1 = cell["alpha_tpp_deg"]
        k0, k1 = cell["ct_over_nominal"]
        off = ""
        if "alpha_offset_deg" in cell:
            off = f" (offset {cell['alpha_offset_deg'][0]:.4g}..{cell['alpha_offset_deg'][1]:.4g} deg)"
        lines.append(f"  cell {tuple(cell['cell'])}: mu {cell['mu'][0]:.4g}..{cell['mu'][1]:.4g}, alpha_TPP "
                     f"{a0:.4g}..{a1:.4g} deg{off}, C_T {k0:.4g}..{k1:.4g} x nominal: BVISPL {db(cell['bvispl_db'])}, "
                     f"OASPL {db(cell['oaspl_db'])} ({cell['count']} check points)")
    if len(above) > N_CELLS:
        lines.append(f"  ... and {len(above) - N_CELLS} more (tablegen info --json lists all)")
    return lines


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
