"""Benchmark: Glauert inflow + quasi-steady flapping on arrays (foundation issue target: >= 1e6 conditions/s).

Prints the vectorized rate and its ratio against a baseline run in the same process: the same model
evaluated one condition at a time with scipy's scalar Newton solver (how a straightforward port would do it).
No assertions: the machine is shared and noisy; read the numbers.

    python bench/bench_rotor.py [--n 1000000]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.optimize import newton

from tablegen.aircraft import load_aircraft
from tablegen.rotor.flapping import flapping_quasi_steady
from tablegen.rotor.inflow import glauert_inflow


def vectorized(mu, alpha, ct, th0, b1c, r, gamma):
    lam = glauert_inflow(mu, alpha, ct)
    return flapping_quasi_steady(mu, lam, th0, 0.0, b1c, r.twist, r.precone, 0.0, gamma, r.omega)


def scalar_baseline(mu, alpha, ct, th0, b1c, r, gamma):
    out = []
    for m, a, c, t, b in zip(mu, alpha, ct, th0, b1c, strict=True):
        mt = m * math.tan(a)
        lam = newton(lambda x, m=m, mt=mt, c=c: x + mt - c / (2 * math.sqrt(m * m + x * x)), math.sqrt(c / 2),
                     tol=1e-13)
        out.append(flapping_quasi_steady(m, lam, t, 0.0, b, r.twist, r.precone, 0.0, gamma, r.omega))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--n-baseline", type=int, default=20_000)
    args = ap.parse_args()
    r = load_aircraft().rotor
    gamma = r.lock_number(1.225)
    rng = np.random.default_rng(0)
    n = args.n
    mu = rng.uniform(0.0, 0.4, n)
    alpha = np.radians(rng.uniform(-15, 15, n))
    ct = 0.00332 * rng.uniform(0.5, 2.0, n)
    th0 = np.radians(rng.uniform(8, 20, n))
    b1c = np.radians(rng.uniform(-5, 8, n))
    vectorized(mu[:1000], alpha[:1000], ct[:1000], th0[:1000], b1c[:1000], r, gamma)  # warm up
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        vectorized(mu, alpha, ct, th0, b1c, r, gamma)
        best = min(best, time.perf_counter() - t0)
    nb = args.n_baseline
    t0 = time.perf_counter()
    scalar_baseline(mu[:nb], alpha[:nb], ct[:nb], th0[:nb], b1c[:nb], r, gamma)
    tb = time.perf_counter() - t0
    rate, rate_b = n / best, nb / tb
    print(f"inflow (D.14) + quasi-steady flapping (3.40-3.41), {n:,} conditions, one core")
    print(f"  vectorized : {rate:12,.0f} conditions/s  ({best * 1e3:.1f} ms)   target >= 1,000,000/s: "
          f"{'met' if rate >= 1e6 else 'NOT met'}")
    print(f"  scalar loop: {rate_b:12,.0f} conditions/s  (baseline, {nb:,} conditions)")
    print(f"  ratio      : {rate / rate_b:12.1f} x")


if __name__ == "__main__":
    main()
