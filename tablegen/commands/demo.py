"""``tablegen demo``: the main job on the embedded defaults (shipped Bell 206B-3, no arguments needed).

Runs what exists of the pipeline end to end and writes its outputs to ``out/`` (or ``--out-dir``):
a trim sweep (seed §3.5), the seed's §5.3 longitudinal-cyclic pull-up simulated with the three flapping
models (CSV + PNG), and, when the acoustics are installed, the noise of the 60 kt level and 6 deg descent
conditions toward the seed's centre microphone direction.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from tablegen.commands._common import KT, add_aircraft_args, aircraft_and_density


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the main job on the embedded defaults (writes out/)",
                       description=__doc__.splitlines()[0])
    add_aircraft_args(p)
    p.add_argument("--out-dir", default="out", help="output folder (default out/)")
    p.set_defaults(func=run)


def run(args) -> int:
    from tablegen.commands.simulate import plot_simulation, write_csv
    from tablegen.dynamics import FLAPPING_MODELS, Controls, initial_state, simulate
    from tablegen.maneuver import load_maneuver
    from tablegen.trim import trim

    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    aircraft, rho, _ = aircraft_and_density(args)
    print(f"[1/3] trim sweep of the {aircraft.name} (level flight and 6 deg descent/climb)")
    rows = []
    for g in (-6.0, 0.0, 6.0):
        prev = None
        for v in range(40, 111, 10):
            prev = trim(aircraft, v * KT, math.radians(g), rho, guess=prev)
            rows.append(prev.to_json())
    (out / "trim_sweep.json").write_text(json.dumps(rows, indent=1))
    print("   V [kt]  gamma [deg]   mu     alpha_TPP [deg]  collective [deg]  pitch [deg]")
    for r in rows:
        print(f"   {r['airspeed_kt']:6.0f}  {r['flight_path_deg']:+10.1f}  {r['mu']:6.3f}  {r['alpha_tpp_deg']:+14.2f}"
              f"  {r['collective_deg']:16.2f}  {r['pitch_deg']:+11.2f}")
    man_path = Path(__file__).resolve().parents[2] / "configs" / "maneuvers" / "cyclic-climb-4425.toml"
    man = load_maneuver(man_path)
    a = man.apply(aircraft)
    tr = trim(a, man.airspeed, man.flight_path, rho)
    print(f"[2/3] {man.name}: {man.description}")
    for model in FLAPPING_MODELS:
        c = Controls(theta0=lambda t: tr.theta0 + man.offset("collective")(t),
                     B1=lambda t: tr.B1 + man.offset("long_cyclic")(t))
        sim = simulate(a, rho, initial_state(tr, man.altitude), c, man.duration, flapping=model)
        write_csv(sim, out / f"pullup_{model}.csv")
        q = sim.column("q")
        print(f"   {model:13s}: peak pitch rate {math.degrees(q.max()):5.2f} deg/s, alpha_TPP up to "
              f"{math.degrees(sim.alpha_tpp.max()):5.2f} deg -> {out / f'pullup_{model}.csv'}")
        if model == "second-order":
            try:
                plot_simulation(sim, man.name, out / "pullup.png")
                print(f"   plot -> {out / 'pullup.png'}")
            except Exception as exc:  # matplotlib missing: the demo still runs
                print(f"   (no plot: {exc})")
    _noise_step(args, out)
    print(f"done: outputs in {out}/")
    return 0


def _noise_step(args, out: Path) -> None:
    try:
        from tablegen.commands import noise  # noqa: F401  (the acoustics may not be installed yet)
    except ImportError:
        print("[3/3] acoustics not available in this build; skipped")
        return
    from tablegen.cli import main as cli_main

    print("[3/3] FW-H noise toward the seed's centre microphone direction (az 180, el -30), 60 kt")
    for g in ("0", "-6"):
        cli_main(["noise", "--aircraft", args.aircraft, "--airspeed-kt", "60", "--flight-path-deg", g,
                  "--observer", "180,-30", "--plot", str(out / f"noise_60kt_{g.replace('-', 'm')}deg.png")])
