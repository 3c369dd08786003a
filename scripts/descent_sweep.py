"""Descent-angle sweep of BVISPL at the seed's three microphone directions (seed §4.2, Fig. 4.6, 4.8, 4.10).

For each steady descent at the given airspeed: trim (seed §3.5) -> rotor-alone table point -> the
table-point pipeline (tablegen.point: thickness + low-frequency loading + "bvi", the wake model's
high-frequency increment, docs/wake.md) for observers moving with the hub at the microphone directions of
seed Table 4.2 (targets: advancing side
140/-30 deg at 280 m, centre 180/-30 deg at 300 m, retreating side 230/-35 deg at 235 m, relative to the
TPP) -> BVISPL (BPF harmonics 6-40). Free field (no ground reflection), compact loads.

Usage::

    python scripts/descent_sweep.py [--airspeed-kt 60] [--descent-deg 0:10.5:1.5] [--plot sweep.png] [--json]

The flight-test trend (seed §4.2.1): BVISPL peaks for descents of about 4.5-6 deg at 60 kt.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from tablegen.units import KT

#: Seed Table 4.2 target microphone positions relative to the TPP: (name, azimuth deg, elevation deg, m).
MICROPHONES = (
    ("advancing", 140.0, -30.0, 280.0),
    ("center", 180.0, -30.0, 300.0),
    ("retreating", 230.0, -35.0, 235.0),
)
def descent_sweep(aircraft, airspeed, descents, settings=None, rho=1.225):
    """Levels per descent angle and microphone: dict of arrays (n_descent, n_mic) and the conditions.

    Keys: "total", "bvi", "loading", "thickness" (BVISPL of the total and per source [dB]), "oaspl", "lf"
    (total [dB]), "harmonic_db" (total, (n_descent, n_mic, 40) [dB]), "harmonic_db_no_bvi" (thickness +
    loading only), "alpha_tpp" [rad], "mu", "ct", "lambda_tpp" [-], "miss" [m].

    Parameters
    ----------
    aircraft : tablegen.aircraft.Aircraft
    airspeed : float
        True airspeed [m/s].
    descents : array_like
        Descent angles [rad], positive = descending (flight path = -descent).
    settings : tablegen.point.PointSettings, optional
        Table-point resolution and options (default: the table's).
    rho : float
        Density [kg/m^3].
    """
    from dataclasses import replace

    from tablegen.point import Directions, PointSettings, point_noise, thickness_field
    from tablegen.trim import trim

    settings = PointSettings() if settings is None else settings
    no_bvi = replace(settings, sources=("thickness", "loading"))
    mics = Directions.of(np.radians([m[1] for m in MICROPHONES]), np.radians([m[2] for m in MICROPHONES]),
                         [m[3] for m in MICROPHONES])  # fmt: skip
    keys = ("total", "bvi", "loading", "thickness", "oaspl", "lf", "harmonic_db", "harmonic_db_no_bvi", "alpha_tpp",
            "mu", "ct", "lambda_tpp", "miss")  # fmt: skip
    out = {k: [] for k in keys}
    guess = None
    for d in np.asarray(descents, dtype=float):
        tr = trim(aircraft, airspeed, -float(d), rho, guess=guess)
        cond = tr.tpp_condition()
        thick = thickness_field(aircraft, cond, mics, settings)  # the same for both runs
        res = point_noise(aircraft, cond, mics, settings, thickness=thick)
        ref = point_noise(aircraft, cond, mics, no_bvi, thickness=thick, miss_distance=False)
        total = res.levels["total"]
        out["total"].append(total.bvispl_db)
        out["oaspl"].append(total.oaspl_db)
        out["lf"].append(total.lf_db)
        out["harmonic_db"].append(total.harmonic_db)
        out["harmonic_db_no_bvi"].append(ref.levels["total"].harmonic_db)
        for s in ("bvi", "loading", "thickness"):
            out[s].append(res.levels[s].bvispl_db)
        out["alpha_tpp"].append(float(cond.alpha_tpp))
        out["mu"].append(float(cond.mu))
        out["ct"].append(float(cond.ct))
        out["lambda_tpp"].append(float(cond.lambda_tpp))
        out["miss"].append(res.state.miss_distance)
    return {k: np.array(v) for k, v in out.items()}


def plot_sweep(descents_deg, result, path, airspeed_kt):
    """Plot BVISPL vs descent angle for the three microphones (like seed Fig. 4.6, 4.8, 4.10) to ``path``."""
    from tablegen.plotting import pyplot

    plt = pyplot()

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.6), sharey=True)
    for j, (name, az, el, r) in enumerate(MICROPHONES):
        ax = axes[j]
        ax.plot(descents_deg, result["total"][:, j], "o-", label="model: total BVISPL")
        ax.plot(descents_deg, result["bvi"][:, j], "--", lw=1, label='"bvi" source only')
        ax.plot(descents_deg, result["thickness"][:, j], ":", lw=1, label="thickness only")
        ax.axvspan(4.5, 6.0, color="0.85", zorder=0, label="flight-test peak (seed §5.3: 4.5-6 deg)")
        ax.set_title(f"{name} microphone: az {az:.0f} deg, el {el:.0f} deg, {r:.0f} m", fontsize=10)
        ax.set_xlabel("descent angle [deg]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("BVISPL, BPF harmonics 6-40 [dB]")
    axes[0].legend(fontsize=8, loc="lower center")
    fig.suptitle(f"Descent-angle sweep at {airspeed_kt:g} kt (cf. seed Fig. 4.6, 4.8, 4.10); free field, "
                 "quasi-steady prescribed wake", fontsize=11)
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)


#: The most descent angles of one sweep: each is two table points computed directly (as ``tablegen plot
#: --sweep``'s directly computed points, at most 50).
MAX_DESCENTS = 50
PROG = "descent_sweep.py"


def _parser() -> argparse.ArgumentParser:
    from tablegen.aircraft import DEFAULT_AIRCRAFT

    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("--aircraft", default=str(DEFAULT_AIRCRAFT))
    p.add_argument("--airspeed-kt", type=float, default=60.0)
    p.add_argument("--descent-deg", default="0:10.5:1.5",
                   help=f"descent angles [deg] (positive = descending), at most {MAX_DESCENTS}")
    p.add_argument("--inflow", default="uniform", choices=["uniform", "beddoes"],
                   help="inflow of the low-frequency loads (also the baseline of the bvi source)")
    p.add_argument("--plot", metavar="FILE.png")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_run)
    return p


def main(argv=None) -> int:
    """The command line, as ``tablegen``'s (:func:`tablegen.files.run_command`): every input and output checked
    before the work (the plot as every output, tablegen.files), and a problem the user can cause one line on
    stderr with exit code 2."""
    from tablegen.files import run_command

    return run_command(_parser(), argv, PROG)


def _run(args) -> int:
    from tablegen.aircraft import load_aircraft
    from tablegen.commands._common import check_plot_target, inputs_of, parse_values
    from tablegen.point import PointSettings
    from tablegen.trim import trim

    plot = check_plot_target(args.plot, inputs=inputs_of(args, "--aircraft"))
    aircraft = load_aircraft(args.aircraft)
    descents = parse_values(args.descent_deg, "--descent-deg", max_count=MAX_DESCENTS)
    trim(aircraft, args.airspeed_kt * KT, 0.0, 1.225)  # the airspeed refused before the sweep (one line)
    res = descent_sweep(aircraft, args.airspeed_kt * KT, np.radians(descents), PointSettings(inflow=args.inflow))
    if args.json:
        print(json.dumps({"descent_deg": descents.tolist(), "microphones": [m[0] for m in MICROPHONES],
                          **{k: np.round(v, 4).tolist() for k, v in res.items()}}, indent=2))
    else:
        print(f"{aircraft.name}, {args.airspeed_kt:g} kt: BVISPL [dB] (total; BPF harmonics 6-40)")
        print("descent [deg]  a_TPP [deg]  miss [c]  " + "  ".join(f"{m[0]:>10}" for m in MICROPHONES))
        for i, d in enumerate(descents):
            print(f"{d:13.1f}  {math.degrees(res['alpha_tpp'][i]):11.2f}  "
                  f"{res['miss'][i] / aircraft.rotor.chord:+8.2f}  "
                  + "  ".join(f"{v:10.1f}" for v in res["total"][i]))
        for j, m in enumerate(MICROPHONES):
            k = int(np.argmax(res["total"][:, j]))
            print(f"{m[0]}: peak {res['total'][k, j]:.1f} dB at {descents[k]:.1f} deg descent")
    if plot is not None:
        with plot.writing() as path:
            plot_sweep(descents, res, path, args.airspeed_kt)
        if not args.json:
            print(f"plot: {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
