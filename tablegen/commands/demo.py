"""``tablegen demo``: the main job on the embedded defaults (shipped Bell 206B-3, no arguments needed).

Runs the pipeline end to end and writes its outputs to ``out/`` (or ``--out-dir``): a trim sweep (seed
§3.5), the seed's §5.3 longitudinal-cyclic pull-up simulated with the three flapping models (CSV + PNG),
and the seed's §4.2 BVI check: thickness + loading + BVI noise toward the centre microphone over a 60 kt
descent sweep, with the wake geometry and the pressure history of the loudest descent (PNG).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from tablegen.commands._common import KT, add_aircraft_args, aircraft_and_density, inputs_of
from tablegen.errors import InputRangeError
from tablegen.files import OutputError, output, output_dir


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the main job on the embedded defaults (writes out/)",
                       description=__doc__.splitlines()[0])
    add_aircraft_args(p)
    p.add_argument("--out-dir", default="out", help="output folder (default out/)")
    p.set_defaults(func=run)


def run(args) -> int:
    from tablegen.aircraft import CONFIG_DIR
    from tablegen.commands.simulate import plot_simulation, write_csv
    from tablegen.dynamics import FLAPPING_MODELS, fly_maneuver
    from tablegen.maneuver import load_maneuver
    from tablegen.trim import trim

    inputs = inputs_of(args, "--aircraft")
    out = output_dir("--out-dir", args.out_dir, inputs=inputs)
    files = {name: output("--out-dir", out / name, inputs=inputs)
             for name in ("trim_sweep.json", *(f"pullup_{m}.csv" for m in FLAPPING_MODELS), "pullup.png")}
    aircraft, rho, atm = aircraft_and_density(args)
    print(f"[1/3] trim sweep of the {aircraft.name} (level flight and 6 deg descent/climb)")
    rows = []
    for g in (-6.0, 0.0, 6.0):
        prev = None
        for v in range(40, 111, 10):
            prev = trim(aircraft, v * KT, math.radians(g), rho, guess=prev)
            rows.append(prev.to_json())
    files["trim_sweep.json"].write_text(json.dumps(rows, indent=1))
    print("   V [kt]  gamma [deg]   mu     alpha_TPP [deg]  collective [deg]  pitch [deg]")
    for r in rows:
        print(f"   {r['airspeed_kt']:6.0f}  {r['flight_path_deg']:+10.1f}  {r['mu']:6.3f}  {r['alpha_tpp_deg']:+14.2f}"
              f"  {r['collective_deg']:16.2f}  {r['pitch_deg']:+11.2f}")
    man = load_maneuver(CONFIG_DIR / "maneuvers" / "cyclic-climb-4425.toml")
    print(f"[2/3] {man.name}: {man.description}")
    for model in FLAPPING_MODELS:
        _, _, sim = fly_maneuver(aircraft, man, rho, flapping=model)
        with files[f"pullup_{model}.csv"].writing() as path:
            write_csv(sim, path)
        q = sim.column("q")
        print(f"   {model:13s}: peak pitch rate {math.degrees(q.max()):5.2f} deg/s, alpha_TPP up to "
              f"{math.degrees(sim.alpha_tpp.max()):5.2f} deg -> {out / f'pullup_{model}.csv'}")
        if model == "second-order":
            try:
                with files["pullup.png"].writing() as path:
                    plot_simulation(sim, man.name, path)
                print(f"   plot -> {out / 'pullup.png'}")
            except OutputError:  # a failed write ends the demo
                raise
            except InputRangeError as exc:  # matplotlib missing: the demo still runs
                print(f"   (no plot: {exc})")
    _noise_step(args, out, aircraft, rho, float(atm.speed_of_sound))
    print(f"done: outputs in {out}/")
    return 0


def _noise_step(args, out: Path, aircraft, rho: float, c_sound: float) -> None:
    """Seed §4.2: BVI noise toward the centre microphone (az 180, el -30, 300 m) over a 60 kt descent sweep."""
    from tablegen.point import Directions, point_noise
    from tablegen.trim import trim

    print("[3/3] FW-H noise at 60 kt toward the seed's centre microphone (az 180 deg, el -30 deg, 300 m),"
          " thickness + loading + BVI")
    print("   descent [deg]  alpha_TPP [deg]  miss distance [chords]  OASPL [dB]  LF [dB]  BVISPL [dB]")
    mic = Directions.of(math.pi, math.radians(-30.0), 300.0)
    loudest = None
    for g in (0.0, -3.0, -4.5, -6.0, -9.0):
        cond = trim(aircraft, 60 * KT, math.radians(g), rho).tpp_condition()
        res = point_noise(aircraft, cond, mic, speed_of_sound=c_sound)
        m = res.levels["total"]
        miss = res.state.miss_distance / aircraft.rotor.chord
        bvispl = float(m.bvispl_db[0])
        print(f"   {0.0 - g + 0.0:13.1f}  {math.degrees(cond.alpha_tpp):+15.2f}  {miss:+22.2f}"
              f"  {float(m.oaspl_db[0]):10.1f}  {float(m.lf_db[0]):7.1f}  {bvispl:11.1f}")
        if loudest is None or bvispl > loudest[1]:
            loudest = (g, bvispl)
    try:
        from tablegen.plotting import pyplot

        pyplot()
    except InputRangeError as exc:  # matplotlib missing: the demo still runs, without the plots
        print(f"   (no wake and pressure plots: {exc})")
        return
    g = f"{loudest[0]:g}"
    tag = g.replace("-", "m").replace(".", "p")
    atmosphere = ["--aircraft", args.aircraft, "--altitude-m", repr(args.altitude_m), "--isa-dt", repr(args.isa_dt)]
    for cmd in (["wake", *atmosphere, "--airspeed-kt", "60", "--flight-path-deg", g,
                 "--plot", str(out / f"wake_60kt_{tag}deg.png")],
                ["noise", *atmosphere, "--airspeed-kt", "60", "--flight-path-deg", g,
                 "--observer", "180,-30,300", "--plot", str(out / f"noise_60kt_{tag}deg.png")]):  # fmt: skip
        code = _run_command(cmd)
        if code != 0:
            raise InputRangeError(f"demo: 'tablegen {' '.join(cmd)}' failed with exit code {code}")


def _run_command(argv: list[str]) -> int:
    """Run another tablegen command (wake, noise) with its own options, as its command line would."""
    import argparse

    from tablegen.commands import noise, wake

    parser = argparse.ArgumentParser(prog="tablegen")
    sub = parser.add_subparsers(dest="command")
    wake.register(sub)
    noise.register(sub)
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)
