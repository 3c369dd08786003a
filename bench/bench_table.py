"""Benchmark: the table reader (tablegen.table) on a synthetic table of the default grid's size.

Writes a table of the current format version (levels and harmonics as uint16 codes in dB, checksums included;
docs/table-format.md), of 9 mu x 25 alpha_TPP x 5 C_T points x 72 x 37 directions into a temporary folder
(levels of every metric, harmonics of the total), then measures in one process:

- the time to open (and validate) it;
- one look-up of 1,000 directions at one state with a cold cache (the 8 corner spheres read and
  decompressed) and warm (corners cached; the state moved inside the cell each call);
- the per-call time for a handful of directions (5, as raw angles and as a precomputed ``SphereIndex``);
- the 40 harmonics at 1,000 directions (warm);
- resident memory (RSS) after opening and after the look-ups;

against a straightforward ``scipy.interpolate.RegularGridInterpolator`` (linear, 5-D, azimuth made periodic
by repeating the first column at 360 deg) over the same dataset read whole into memory: its load time, the
same look-ups, the speed-up and the largest difference between the two. No assertions: the machine is shared
and noisy; read the numbers. The last line printed is a JSON object.

    python bench/bench_table.py [--keep DIR] [--repeat 200]
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np
from scipy.interpolate import RegularGridInterpolator

from tablegen.table import (
    CHECKSUM_ALGORITHM,
    CHECKSUM_GROUP,
    CHECKSUMS_ATTR,
    ENCODING,
    FORMAT_VERSION,
    GZIP_LEVEL,
    STATE_NAMES,
    TOTAL_STEP_DB,
    decode_sphere,
    encode_sphere,
    header_digests,
    open_table,
    point_checksum,
)

N_MU, N_ALPHA, N_CT = 9, 25, 5
METRICS = ["oaspl_db", "lf_db", "bvispl_db", "oaspl_dba"]


def rss_mb() -> float:
    """Resident set size of this process [MB] (Linux /proc; NaN elsewhere)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return math.nan


def write_table(path: Path, with_harmonics: bool = True, attrs: dict | None = None) -> None:
    """A synthetic table: smooth levels (a dipole-like pattern that moves with the state) plus 0.3 dB noise.
    ``attrs`` overrides root attributes (e.g. ``aircraft_name``, ``aircraft_toml``) before the checksums."""
    mu = np.linspace(0.0, 0.4, N_MU)
    alpha = np.radians(np.linspace(-12.0, 12.0, N_ALPHA))
    ct = np.linspace(0.0020, 0.0050, N_CT)
    az = np.radians(np.arange(0.0, 360.0, 5.0))
    el = np.radians(np.linspace(-90.0, 90.0, 37))
    rng = np.random.default_rng(0)
    A, E = np.meshgrid(az, el, indexing="ij")
    with h5py.File(path, "w") as f:
        a = f.attrs
        for k, v in {"format": "qsam-table", "format_version": FORMAT_VERSION, "complete": True, "created_utc": "bench",
                     "code_version": "bench", "aircraft_name": "synthetic", "aircraft_toml": "", "aircraft_sha256": "",
                     "grid_name": "bench-default-size", "grid_toml": "", "point_settings_json": "{}",
                     "reference_radius_m": 101.6, "density_kg_m3": 1.225, "speed_of_sound_m_s": 340.294,
                     "n_blades": 2, "bpf_hz": 13.0, "rotor_radius_m": 5.08, "tip_speed_m_s": 207.8,
                     "nominal_ct": 0.0033, "sources": ["total"], "metrics": METRICS, "n_harmonics": 40,
                     "bands_json": "{}", "harmonic_sources": ["total"], **(attrs or {})}.items():  # fmt: skip
            a[k] = v
        for name, v, unit in (("mu", mu, "1"), ("alpha_tpp", alpha, "rad"), ("ct", ct, "1"), ("azimuth", az, "rad"),
                              ("elevation", el, "rad")):  # fmt: skip
            f.create_dataset(f"axes/{name}", data=v).attrs["unit"] = unit
        shape = (N_MU, N_ALPHA, N_CT, az.size, el.size)
        chunks = (1, 1, 1, az.size, el.size)
        kw = {"compression": "gzip", "compression_opts": GZIP_LEVEL, "shuffle": True}
        enc = {"encoding": ENCODING, "step_db": TOTAL_STEP_DB, "offset_db": 0.0}
        oaspl = np.zeros(shape)
        for mi, m in enumerate(METRICS):
            ds = f.create_dataset(f"levels/total/{m}", shape=shape, dtype=np.uint16, chunks=chunks, **kw)
            ds.attrs.update({"unit": "dB", **enc})
            crc = np.zeros(shape[:3], np.uint32)
            for i in range(N_MU):
                for j in range(N_ALPHA):
                    for k in range(N_CT):
                        lv = (80.0 + 20.0 * mu[i] + 30.0 * alpha[j] + 2000.0 * ct[k] - 3.0 * mi
                              + 8.0 * np.cos(A - alpha[j]) * np.cos(E) - 5.0 * np.sin(E + 2.0 * alpha[j])
                              + rng.normal(0.0, 0.3, A.shape))  # fmt: skip
                        lv[:, 0] = lv[0, 0]
                        lv[:, -1] = lv[0, -1]  # a pole is one point
                        if mi == 0:
                            oaspl[i, j, k] = lv
                        ds[i, j, k] = z = encode_sphere(lv, TOTAL_STEP_DB)
                        crc[i, j, k] = point_checksum(z)
            f.create_dataset(f"{CHECKSUM_GROUP}/levels/total/{m}", data=crc)
        ds = f.create_dataset("harmonics/total", shape=(*shape, 40), dtype=np.uint16, chunks=(*chunks, 40),
                              **(kw if with_harmonics else {}))  # fmt: skip
        ds.attrs.update({"unit": "dB", **enc})
        h = np.arange(40)
        crc = np.zeros(shape[:3], np.uint32)
        for i in range(N_MU):
            for j in range(N_ALPHA):
                for k in range(N_CT):
                    z = encode_sphere(oaspl[i, j, k][..., None] - 10.0 - 0.8 * h if with_harmonics else
                                      np.zeros((*A.shape, 40)), TOTAL_STEP_DB)  # fmt: skip
                    ds[i, j, k] = z
                    crc[i, j, k] = point_checksum(z)
        f.create_dataset(f"{CHECKSUM_GROUP}/harmonics/total", data=crc)
        s3 = (N_MU, N_ALPHA, N_CT)
        for name in STATE_NAMES:
            f.create_dataset(f"state/{name}", data=rng.normal(size=s3))
        f.create_dataset("state/status", data=np.ones(s3, np.int8))
        f.create_dataset("state/reason", data=np.full(s3, "", dtype=object), dtype=h5py.string_dtype("utf-8"))
        f.attrs[CHECKSUMS_ATTR] = json.dumps({"algorithm": CHECKSUM_ALGORITHM, "digests": header_digests(f)})


def timed(fn, repeat: int) -> float:
    """Median wall time of ``fn()`` [s]."""
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keep", metavar="DIR", help="write the table into DIR and keep it (default: a temp folder)")
    ap.add_argument("--repeat", type=int, default=200)
    ap.add_argument("--no-harmonics", action="store_true", help="leave the harmonics unwritten (faster setup)")
    args = ap.parse_args()
    tmp = None
    if args.keep:
        folder = Path(args.keep)
        folder.mkdir(parents=True, exist_ok=True)
    else:
        tmp = tempfile.TemporaryDirectory()
        folder = Path(tmp.name)
    path = folder / "bench-table.h5"
    t0 = time.perf_counter()
    write_table(path, not args.no_harmonics)
    t_write = time.perf_counter() - t0
    rss0 = rss_mb()

    rng = np.random.default_rng(1)
    n = 1000
    az = rng.uniform(0.0, 2.0 * math.pi, n)
    el = rng.uniform(-0.5 * math.pi, 0.5 * math.pi, n)
    state = (0.173, math.radians(3.3), 0.00337)
    metric = "bvispl_db"

    # --- the reader
    t0 = time.perf_counter()
    t = open_table(path)
    t_open = time.perf_counter() - t0
    rss_open = rss_mb()
    t0 = time.perf_counter()
    r = t.level(*state, az, el, metric=metric)
    t_cold = time.perf_counter() - t0
    d = t.directions(az, el)
    k = [0]

    def moving():  # the state moves inside the cell: the corners stay cached, the weights change
        k[0] += 1
        t.level(state[0] + 1e-5 * (k[0] % 7), state[1], state[2], d, metric=metric)

    t_warm = timed(moving, args.repeat)
    t_warm_raw = timed(lambda: t.level(*state, az, el, metric=metric), args.repeat)
    az5, el5 = az[:5], el[:5]
    d5 = t.directions(az5, el5)
    t_5_raw = timed(lambda: t.level(*state, az5, el5, metric=metric), args.repeat * 5)
    t_5_idx = timed(lambda: t.level(*state, d5, metric=metric), args.repeat * 5)
    t0 = time.perf_counter()
    t.harmonics(*state, d)
    t_harm_cold = time.perf_counter() - t0
    t_harm = timed(lambda: t.harmonics(*state, d), max(10, args.repeat // 10))
    rss_reader = rss_mb()
    cache = t.cache_info

    # --- baseline: RegularGridInterpolator over the whole dataset in memory
    t0 = time.perf_counter()
    with h5py.File(path, "r") as f:
        z = f[f"levels/total/{metric}"][()]
        data = np.zeros(z.shape)
        for ijk in np.ndindex(z.shape[:3]):
            data[ijk] = decode_sphere(z[ijk], TOTAL_STEP_DB)
    data = np.concatenate([data, data[:, :, :, :1]], axis=3)  # periodic azimuth: 360 deg = 0 deg
    axes = (t.mu, t.alpha_tpp, t.ct, np.append(t.azimuth, 2.0 * math.pi), t.elevation)
    rgi = RegularGridInterpolator(axes, data, method="linear")
    t_rgi_load = time.perf_counter() - t0
    rss_rgi = rss_mb()

    def rgi_at(a, e):
        pts = np.column_stack([np.full(a.size, state[0]), np.full(a.size, state[1]), np.full(a.size, state[2]),
                               np.mod(a, 2.0 * math.pi), e])  # fmt: skip
        return rgi(pts)

    t_rgi = timed(lambda: rgi_at(az, el), max(10, args.repeat // 4))
    t_rgi_5 = timed(lambda: rgi_at(az5, el5), args.repeat)
    diff = float(np.max(np.abs(rgi_at(az, el) - r.values)))
    t.close()

    out = {
        "grid": [N_MU, N_ALPHA, N_CT, 72, 37],
        "file_mb": path.stat().st_size / 1e6,
        "bytes_per_point": path.stat().st_size / (N_MU * N_ALPHA * N_CT),
        "write_s": t_write,
        "open_ms": t_open * 1e3,
        "level_1000_cold_ms": t_cold * 1e3,
        "level_1000_warm_ms": t_warm * 1e3,
        "level_1000_warm_raw_angles_ms": t_warm_raw * 1e3,
        "level_5_raw_angles_us": t_5_raw * 1e6,
        "level_5_sphere_index_us": t_5_idx * 1e6,
        "harmonics_1000_cold_ms": t_harm_cold * 1e3,
        "harmonics_1000_warm_ms": t_harm * 1e3,
        "rgi_load_ms": t_rgi_load * 1e3,
        "rgi_1000_ms": t_rgi * 1e3,
        "rgi_5_us": t_rgi_5 * 1e6,
        "speedup_1000_warm": t_rgi / t_warm,
        "speedup_5": t_rgi_5 / t_5_idx,
        "max_abs_diff_db": diff,
        "rss_mb_before_open": rss0,
        "rss_mb_after_open": rss_open,
        "rss_mb_after_lookups": rss_reader,
        "rss_mb_after_rgi": rss_rgi,
        "cache_entries": cache["entries"],
        "cache_mb": cache["bytes"] / 1e6,
    }
    print(f"synthetic table {N_MU} x {N_ALPHA} x {N_CT} points x 72 x 37 directions, {out['file_mb']:.0f} MB "
          f"(written in {t_write:.1f} s)")
    print(f"  open + validate             : {out['open_ms']:8.2f} ms   (RSS {rss0:.0f} -> {rss_open:.0f} MB)")
    print(f"  1000 directions, cold cache : {out['level_1000_cold_ms']:8.2f} ms   (8 corner spheres read)")
    print(f"  1000 directions, warm       : {out['level_1000_warm_ms']:8.3f} ms   (SphereIndex; raw angles "
          f"{out['level_1000_warm_raw_angles_ms']:.3f} ms)")
    print(f"  5 directions, warm          : {out['level_5_sphere_index_us']:8.1f} us   (raw angles "
          f"{out['level_5_raw_angles_us']:.1f} us)")
    print(f"  40 harmonics x 1000 dirs    : {out['harmonics_1000_warm_ms']:8.2f} ms warm, "
          f"{out['harmonics_1000_cold_ms']:.1f} ms cold")
    print(f"  RegularGridInterpolator     : load {out['rgi_load_ms']:.0f} ms (RSS -> {rss_rgi:.0f} MB), 1000 dirs "
          f"{out['rgi_1000_ms']:.3f} ms, 5 dirs {out['rgi_5_us']:.1f} us")
    print(f"  speed-up vs RGI             : {out['speedup_1000_warm']:.1f} x (1000 dirs), {out['speedup_5']:.1f} x "
          f"(5 dirs); largest difference {diff:.2e} dB")
    print(f"  RSS after look-ups          : {rss_reader:.0f} MB; cache {cache['entries']} spheres, "
          f"{out['cache_mb']:.1f} MB")
    if tmp is not None:
        tmp.cleanup()
    print(json.dumps({k: (float(f"{v:.6g}") if isinstance(v, float) else v) for k, v in out.items()}))


if __name__ == "__main__":
    main()
