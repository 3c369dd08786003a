"""A simulated flight as a MAVLink 2 telemetry log (``tablegen simulate --out FILE.tlog``).

The log is what an ArduPilot helicopter would send over its telemetry link, so the online service can
replay a simulated manoeuvre exactly as a recorded one (docs/architecture.md §6). Records are tlog
records: an 8-byte big-endian receive time [us since the Unix epoch] and one MAVLink 2 packet (common and
ardupilotmega dialect, system id 1, component id 1), packed by pymavlink (extra ``service``).

Messages and rates (:data:`RATES_HZ`): ATTITUDE and HIGHRES_IMU 50 Hz; LOCAL_POSITION_NED, VFR_HUD, RPM and
the blade controls 10 Hz; SCALED_PRESSURE 5 Hz; HEARTBEAT 1 Hz (MAV_TYPE_HELICOPTER, MAV_AUTOPILOT_ARDUPILOTMEGA).
The flight is longitudinal, heading north over a local NED origin on the ground below the start, wings level:

- attitude: roll 0, pitch theta_B, yaw 0; body rates (0, q, 0);
- HIGHRES_IMU: the specific force (the non-gravitational acceleration) in body axes, x nose, z down,
  ``f = (X_aero, Z_aero) / m`` = ``(udot + q w + g sin theta_B, wdot - q u - g cos theta_B)`` from the
  simulator's equations (3.24)-(3.25), so that a vehicle at rest or in trim reads (g sin theta, 0,
  -g cos theta); gyro (0, q, 0); static pressure and temperature;
- LOCAL_POSITION_NED: x north = the distance flown, z = -altitude above the ground; velocities;
- VFR_HUD: airspeed (true), ground speed, heading 0, altitude above mean sea level, climb rate;
- SCALED_PRESSURE: ISA static pressure and temperature at the pressure altitude (ground + altitude);
- RPM: the rotor speed (``rpm1``);
- NAMED_VALUE_FLOAT ``QSAM_TH0``, ``QSAM_B1``, ``QSAM_A1``: collective and cyclic pitch [rad] (ArduPilot has
  no message for the swashplate angles; the names are read back by ``service.telemetry.tlog``).

A steady trimmed lead of ``lead_s`` seconds comes before the manoeuvre (the trim state flown on), and the
manoeuvre's t = 0 is the vehicle's boot time :data:`BOOT_TIME_AT_START_S`.
"""

from __future__ import annotations

import math
import os

import numpy as np

from qsam_contract import CONTROL_NAMES
from tablegen.atmosphere import G0, isa

RATES_HZ = {"ATTITUDE": 50, "HIGHRES_IMU": 50, "LOCAL_POSITION_NED": 10, "VFR_HUD": 10, "RPM": 10,
            "CONTROLS": 10, "SCALED_PRESSURE": 5, "HEARTBEAT": 1}
#: Vehicle boot time [s] at the manoeuvre's t = 0 (the tlog's time_boot_ms / time_usec clock).
BOOT_TIME_AT_START_S = 60.0
#: Receive time [s since the Unix epoch] of boot time 0 (fixed, so that a simulation's tlog is reproducible).
EPOCH_AT_BOOT_S = 1_704_067_200.0  # 2024-01-01T00:00:00Z
MAV_TYPE_HELICOPTER = 4
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
# custom mode enabled | stabilize | armed; MAV_STATE_ACTIVE
BASE_MODE, SYSTEM_STATUS = 1 | 16 | 128, 4
HIGHRES_FIELDS = 0b1_1010_0011_1111  # acc xyz, gyro xyz, abs pressure, pressure altitude, temperature


def mavlink_dialect():
    """pymavlink's MAVLink 2 ardupilotmega module (extra ``service``)."""
    os.environ["MAVLINK20"] = "1"
    try:
        from pymavlink.dialects.v20 import ardupilotmega
    except ImportError:
        from tablegen.errors import InputRangeError

        raise InputRangeError("--out FILE.tlog needs pymavlink: pip install 'qsam[service]'") from None
    return ardupilotmega


class TlogWriter:
    """Write tlog records: ``send(time_s, encoded message)`` packs the message as MAVLink 2 with this writer's
    system and component ids and appends it with the receive time ``time_s`` [s since the Unix epoch]."""

    def __init__(self, fh, system_id: int = 1, component_id: int = 1):
        self.mav_module = mavlink_dialect()
        self.fh = fh
        self.mav = self.mav_module.MAVLink(None, srcSystem=system_id, srcComponent=component_id)

    def send(self, time_s: float, msg) -> None:
        pkt = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self.fh.write(round(time_s * 1e6).to_bytes(8, "big") + pkt)


def specific_force(aircraft, rho, sim):
    """Specific force in body axes ``(fx, fz)`` [m/s^2] along a simulation (seed eqs. 3.24-3.25).

    From the airframe's equations of motion: ``udot = X/m - q w`` and ``wdot = Z/m + q u``, where X and Z
    include the weight (``-W sin theta``, ``+W cos theta``, eqs. 3.8-3.9). An accelerometer measures the
    other forces, ``(X + W sin theta) / m`` and ``(Z - W cos theta) / m``.
    """
    from tablegen.dynamics import Controls, derivatives

    controls = Controls(theta0=lambda t: np.interp(t, sim.t, sim.theta0), B1=lambda t: np.interp(t, sim.t, sim.B1),
                        A1=lambda t: np.interp(t, sim.t, sim.A1))
    fx = np.empty(len(sim.t))
    fz = np.empty(len(sim.t))
    cache: dict = {}
    for i, (t, y) in enumerate(zip(sim.t, sim.y, strict=True)):
        ydot, _ = derivatives(aircraft, rho, t, y, controls, sim.flapping, cache)
        u, w, q, th = y[0], y[1], y[2], y[3]
        fx[i] = ydot[0] + q * w + G0 * math.sin(th)
        fz[i] = ydot[1] - q * u - G0 * math.cos(th)
    return fx, fz


def write_simulation_tlog(path, aircraft, rho, sim, *, ground_altitude_m=0.0, isa_dt=0.0, lead_s=2.0,
                          system_id=1, component_id=1) -> dict:
    """Write a :class:`tablegen.dynamics.Simulation` as a tlog (module docstring); returns messages per type.

    Parameters
    ----------
    path : str or Path
    aircraft : tablegen.aircraft.Aircraft
        The aircraft flown (with the manoeuvre's changes), for the specific force and the rotor speed.
    rho : float
        Air density of the simulation [kg/m^3].
    sim : tablegen.dynamics.Simulation
    ground_altitude_m, isa_dt : float
        Pressure altitude of the ground [m] and ISA temperature offset [K] (static pressure, temperature).
    lead_s : float
        Steady trimmed flight written before the manoeuvre [s].
    """
    fx, fz = specific_force(aircraft, rho, sim)
    u, w, q, th, xe, h = (sim.y[:, k] for k in (0, 1, 2, 3, 8, 9))
    xdot = u * np.cos(th) + w * np.sin(th)
    hdot = u * np.sin(th) - w * np.cos(th)
    rpm = aircraft.rotor.omega * 60.0 / (2 * math.pi)
    t_end = float(sim.t[-1])

    def at(t, a):
        return np.interp(t, sim.t, a)

    def xpos(t):  # flown on at the trim speed before t = 0
        return np.where(t < 0, xe[0] + xdot[0] * t, at(t, xe))

    def hpos(t):
        return np.where(t < 0, h[0] + hdot[0] * t, at(t, h))

    events = []  # (time from start [s], order, message factory)
    for order, (name, rate) in enumerate(RATES_HZ.items()):
        n0 = math.ceil(lead_s * rate - 1e-9)
        times = np.arange(-n0, math.floor(t_end * rate + 1e-9) + 1) / rate
        events.extend((float(t), order, name) for t in times)
    events.sort()
    counts: dict[str, int] = {}
    with open(path, "wb") as fh:
        out = TlogWriter(fh, system_id, component_id)
        m = out.mav
        for t, _, name in events:
            boot = BOOT_TIME_AT_START_S + t
            ms = round(boot * 1000)
            tc = max(t, 0.0)
            theta, qq, uu, ww = at(tc, th), at(tc, q), at(tc, u), at(tc, w)
            hh = float(hpos(t))
            atm = isa(ground_altitude_m + hh, isa_dt)
            if name == "ATTITUDE":
                msg = m.attitude_encode(ms, 0.0, theta, 0.0, 0.0, qq, 0.0)
            elif name == "HIGHRES_IMU":
                msg = m.highres_imu_encode(round(boot * 1e6), at(tc, fx), 0.0, at(tc, fz), 0.0, qq, 0.0,
                                           0.0, 0.0, 0.0, float(atm.pressure) / 100.0, 0.0, ground_altitude_m + hh,
                                           float(atm.temperature) - 273.15, HIGHRES_FIELDS)
            elif name == "LOCAL_POSITION_NED":
                msg = m.local_position_ned_encode(ms, float(xpos(t)), 0.0, -hh, at(tc, xdot), 0.0, -at(tc, hdot))
            elif name == "VFR_HUD":
                msg = m.vfr_hud_encode(math.hypot(uu, ww), abs(at(tc, xdot)), 0, 0, ground_altitude_m + hh,
                                       at(tc, hdot))
            elif name == "RPM":
                msg = m.rpm_encode(rpm, 0.0)
            elif name == "SCALED_PRESSURE":
                msg = m.scaled_pressure_encode(ms, float(atm.pressure) / 100.0, 0.0,
                                               round((float(atm.temperature) - 273.15) * 100))
            elif name == "HEARTBEAT":
                msg = m.heartbeat_encode(MAV_TYPE_HELICOPTER, MAV_AUTOPILOT_ARDUPILOTMEGA, BASE_MODE, 0,
                                         SYSTEM_STATUS)
            else:  # the blade controls
                for label, key in CONTROL_NAMES.items():  # the contract's names (qsam_contract)
                    val = float(at(tc, getattr(sim, key)))
                    out.send(EPOCH_AT_BOOT_S + boot, m.named_value_float_encode(ms, label.encode(), val))
                counts["NAMED_VALUE_FLOAT"] = counts.get("NAMED_VALUE_FLOAT", 0) + len(CONTROL_NAMES)
                continue
            out.send(EPOCH_AT_BOOT_S + boot, msg)
            counts[name] = counts.get(name, 0) + 1
    return counts
