"""Benchmark: FW-H thickness + loading noise of one rotor condition on the full 5° table sphere.

Issue 3 target: one condition (2664 observers = 72 azimuths x 37 elevations at r_ref = 20 R moving with
the hub, thickness + loading, one revolution, enough samples for the 40th BPF harmonic) in at most 20 s on
one core. Prints source-observer-time evaluations per second of the compiled kernel and of the plain numpy
path (same algorithm, same numbers) run in this process, and their ratio. The numpy path is timed on one
elevation ring (72 observers) and its rate extrapolated to the sphere.

    .venv/bin/python bench/bench_acoustics.py [--airspeed-kt 60] [--samples 256]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from tablegen.units import KT


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--airspeed-kt", type=float, default=60.0)
    ap.add_argument("--samples", type=int, default=None, help="samples per revolution (default: table)")
    ap.add_argument("--threads", type=int, default=1, help="numba threads for the main timing (default 1)")
    args = ap.parse_args()

    from tablegen.acoustics import hub_observers, sphere_grid
    from tablegen.acoustics.condition import DEFAULTS, condition_noise, rotor_from_condition
    from tablegen.acoustics.fwh import HAVE_NUMBA
    from tablegen.aircraft import load_aircraft
    from tablegen.trim import trim

    ac = load_aircraft()
    rr = ac.rotor.radius
    cond = trim(ac, args.airspeed_kt * KT, 0.0, 1.225).tpp_condition()
    n_tau = DEFAULTS["n_tau"] if args.samples is None else args.samples
    az, el = sphere_grid()
    azg, elg = np.meshgrid(az, el, indexing="ij")
    n_obs = azg.size

    def observers(idx):
        return lambda r: hub_observers(azg.ravel()[idx], elg.ravel()[idx], 20 * rr, r.hub_velocity, rr)

    # source points actually radiated (blade-symmetry shortcut: one blade of the two)
    rotor = rotor_from_condition(ac, cond, DEFAULTS["n_span"])
    n_panels = 2 * rotor.blade.n_span * DEFAULTS["n_chord"] + 2 * DEFAULTS["n_chord"]
    n_points = n_panels + rotor.blade.n_span
    evals_per_obs = n_points * n_tau
    print(f"Bell 206B-3 at {args.airspeed_kt:g} kt (mu = {float(cond.mu):.3f}): {n_obs} observers, "
          f"{n_panels} panels + {rotor.blade.n_span} loading points per blade, {n_tau} samples/rev "
          f"(BPF harmonic {n_tau // 4} at Nyquist)")  # fmt: skip

    all_obs = np.arange(n_obs)
    ring = np.nonzero(np.isclose(elg.ravel(), np.radians(-30.0)))[0]
    kw = {"n_tau": n_tau}
    if HAVE_NUMBA:
        import numba

        condition_noise(ac, cond, observers(ring[:2]), backend="numba", **kw)  # compile / load the cache
        rates = {}
        for threads in sorted({args.threads, numba.config.NUMBA_NUM_THREADS}):
            numba.set_num_threads(threads)
            t0 = time.perf_counter()
            res = condition_noise(ac, cond, observers(all_obs), backend="numba", **kw)
            dt = time.perf_counter() - t0
            rates[threads] = n_obs * evals_per_obs / dt
            print(f"numba, {threads} thread(s): {dt:6.2f} s per condition "
                  f"({rates[threads] / 1e6:6.1f} M evaluations/s)  target <= 20 s on one core")  # fmt: skip
        numba.set_num_threads(args.threads)
        m = res.metrics("thickness")
        print(f"  thickness OASPL range on the sphere {m.oaspl_db.min():.1f}..{m.oaspl_db.max():.1f} dB")
    else:
        print("numba not installed: compiled kernel skipped (extra 'fast')")
    t0 = time.perf_counter()
    ref = condition_noise(ac, cond, observers(ring), backend="numpy", **kw)
    dt_np = time.perf_counter() - t0
    rate_np = ring.size * evals_per_obs / dt_np
    print(f"numpy baseline: {dt_np:6.2f} s for {ring.size} observers ({rate_np / 1e6:6.2f} M evaluations/s), "
          f"extrapolated {n_obs / ring.size * dt_np:6.1f} s per condition")  # fmt: skip
    if HAVE_NUMBA:
        one = rates[args.threads]
        print(f"ratio compiled / numpy (one core): {one / rate_np:5.1f} x")
        fast = condition_noise(ac, cond, observers(ring), backend="numba", **kw)
        diff = max(np.abs(fast.sources[s].pressure - ref.sources[s].pressure).max() for s in ref.sources)
        print(f"max |p_numba - p_numpy| on the ring: {diff:.2e} Pa")


if __name__ == "__main__":
    main()
