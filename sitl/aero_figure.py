"""``python -m sitl effects --figure FILE``: open-loop responses of the bare plant, each effect on and off.

Three panels, each a held command from a set initial state (no controller: the plant's own response):

1. yaw: a 1 % differential yaw command at hover speed held from rest. The rotor drag at the moving hubs damps
   the rate to ``tau_z / (k_d sum w_i |r_i|^2)`` with the time constant ``I_zz / (k_d sum w_i |r_i|^2)``; the
   dotted line is the undamped ``tau_z t / I_zz`` (the plant before issue 14).
2. inflow: hover speed held, starting with a 2 m/s climb: with inflow the climb loses ``k_z w v`` of thrust per
   rotor and slows; without it only body drag and gravity's imbalance act.
3. translational lift: hover speed held, level, starting at 5 m/s north: with inflow on the ``k_h v^2`` lift
   makes it climb while it is fast; without it the altitude stays (thrust equals weight, the drag is
   horizontal), so the altitude gained is the lift's.

Ground effect is the demo's landing (``python -m sitl demo --figure``); flapping, whose in-plane force is
the tilted thrust's share of the identified rotor drag, differs from "off" only where the thrust differs
from ``k_f w^2`` (near the ground, climbing) and by the stiff-hub moment (``k_flap``, 0 in the paper's
airframe): its formulas are held by ``tests/unit/test_plant_physics.py``.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from autopilot.model.vehicle import Airframe  # noqa: E402
from sitl.physics.plant import Plant, PlantConfig  # noqa: E402

FRAME_USEC = 2000


def _fly(airframe: Airframe, effects: tuple[str, ...], speeds: tuple[float, ...], seconds: float,
         initial_vel_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """(time (N,), rows of [yaw rate, climb rate, altitude gain] (N, 3)) for a held command from 100 m up."""
    cfg = PlantConfig(noise=False, initial_pos_ned_m=(0.0, 0.0, -100.0), aero_effects=effects,
                      initial_vel_ned_m_s=initial_vel_ned_m_s,
                      initial_motor_speeds_rad_s=(speeds[0], speeds[1], speeds[2], speeds[3]))
    plant = Plant(airframe, cfg, np.random.default_rng(0))
    commands = [airframe.speed_to_command(w) for w in speeds]
    t, rows = [], []
    for _ in range(round(seconds / (FRAME_USEC * 1e-6))):
        plant.step(commands, True, FRAME_USEC)
        s = plant.state
        t.append(plant.time_s)
        rows.append((s.rate_frd_rad_s[2], -s.vel_ned_m_s[2], -100.0 - s.pos_ned_m[2]))
    return np.array(t), np.array(rows)


def write_effects_figure(airframe: Airframe, path: Path) -> Path:
    """The three panels into one PNG at ``path``; returns it."""
    if not airframe.rotor_aero.available:
        raise ValueError("the airframe file has no [aero_effects] table: no effects to show")
    w_h = airframe.hover_speed_rad_s
    fig, (ax_yaw, ax_climb, ax_lift) = plt.subplots(3, 1, figsize=(8.0, 9.5))
    yaw_speeds = tuple(w_h * (1.0 + 0.01 * m.yaw_sign) for m in airframe.motors)
    t, rows = _fly(airframe, (), yaw_speeds, 8.0)
    tau_z = airframe.torque_coefficient_nm_per_rad2_s2 * sum(m.yaw_sign * w * w
                                                              for w, m in zip(yaw_speeds, airframe.motors, strict=True))
    damping = airframe.rotor_drag_coefficient_n_s_per_rad_m * sum(
        w * (m.position_frd_m[0] ** 2 + m.position_frd_m[1] ** 2) for w, m in zip(yaw_speeds, airframe.motors,
                                                                                   strict=True))
    t_c = airframe.inertia_kg_m2[2] / damping
    ax_yaw.plot(t, np.degrees(rows[:, 0]), label="plant (rotor drag at the moving hubs)")
    ax_yaw.plot(t, np.degrees(tau_z / damping * (1.0 - np.exp(-t / t_c))), "--",
                label=f"closed form: {math.degrees(tau_z / damping):.0f} deg/s, time constant {t_c:.2f} s")
    ax_yaw.plot(t, np.degrees(tau_z * t / airframe.inertia_kg_m2[2]), ":", color="grey",
                label="hub velocity neglected (before issue 14)")
    ax_yaw.set_ylim(0.0, 1.6 * math.degrees(tau_z / damping))
    ax_yaw.set_ylabel("yaw rate [deg/s]")
    ax_yaw.set_title("held 1 % differential yaw command at hover speed, from rest", fontsize=9)
    for effects, style in ((("inflow",), "-"), ((), "--")):
        label = "inflow on" if effects else "inflow off"
        t, rows = _fly(airframe, effects, (w_h,) * 4, 3.0, (0.0, 0.0, -2.0))
        ax_climb.plot(t, rows[:, 1], style, label=label)
        t, rows = _fly(airframe, effects, (w_h,) * 4, 3.0, (5.0, 0.0, 0.0))
        ax_lift.plot(t, rows[:, 2] * 100.0, style, label=label)
    ax_climb.set_ylabel("climb rate [m/s]")
    ax_climb.set_title("hover speed held, starting with a 2 m/s climb (induced inflow: k_z w v less thrust)",
                       fontsize=9)
    ax_lift.set_ylabel("altitude gained [cm]")
    ax_lift.set_title("hover speed held, level, starting at 5 m/s north (translational lift: + k_h v^2)", fontsize=9)
    for ax in (ax_yaw, ax_climb, ax_lift):
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"python -m sitl effects: open-loop responses of {airframe.name} (no controller)", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
