"""``python -m sitl demo --figure FILE``: the demo's landing with and without ground effect (matplotlib, Agg).

Three panels against time around the first ground contact: altitude, climb rate, and the motor command of
the scripted altitude law, plus the Cheeseman-Bennett thrust ratio against the height on a second axis of the
altitude panel. The law does not know about ground effect (it asks for ``m g`` plus its PD terms), so with
ground effect the last centimetres are cushioned (a slower contact) and, with the rotors near hover thrust,
the vehicle lifts off again after the contact and floats just above the ground until the law has lowered
the command (the plant's contact is inelastic: it stops, then lifts off when thrust exceeds weight).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from autopilot.model.vehicle import Airframe  # noqa: E402
from sitl.physics.aero import ground_effect_ratio  # noqa: E402
from sitl.scenario import DemoReport  # noqa: E402

WINDOW_BEFORE_S = 0.3
WINDOW_AFTER_S = 0.15
CONTACT_HEIGHT_M = 0.001
"""The first frame at or below this altitude counts as the first contact."""
RATE_HEIGHT_M = 0.005


def _first_at_or_below(report: DemoReport, height_m: float) -> int:
    """Index of the first frame of the descent at or below ``height_m`` (after the highest point)."""
    alt = np.array(report.trace.alt_m)
    top = int(np.argmax(alt))
    return top + int(np.argmax(alt[top:] <= height_m))


def _rate_at(report: DemoReport, height_m: float) -> float:
    """Climb rate (m/s) when the descent first passes ``height_m``, interpolated between frames."""
    k = _first_at_or_below(report, height_m)
    alt, vs = report.trace.alt_m, report.trace.climb_rate_m_s
    f = (alt[k - 1] - height_m) / (alt[k - 1] - alt[k]) if alt[k - 1] != alt[k] else 1.0
    return vs[k - 1] + f * (vs[k] - vs[k - 1])


def write_ground_effect_figure(runs: Sequence[tuple[bool, DemoReport]], airframe: Airframe,
                               other_effects: tuple[str, ...], path: Path) -> Path:
    """One PNG of the landings in ``runs`` ((ground effect on?, report) pairs); returns ``path``."""
    aero = airframe.rotor_aero
    if not aero.available:
        raise ValueError("the airframe file has no [aero_effects] table: no ground effect to show")
    fig, (ax_alt, ax_vs, ax_u) = plt.subplots(3, 1, figsize=(8.0, 8.5), sharex=True)
    contacts = [r.trace.time_s[_first_at_or_below(r, CONTACT_HEIGHT_M)] for _, r in runs]
    start, end = min(contacts) - WINDOW_BEFORE_S, max(contacts) + WINDOW_AFTER_S
    for on, report in runs:
        tr = report.trace
        t = np.array(tr.time_s)
        keep = (t >= start) & (t <= end)
        label = (f"{'with' if on else 'without'} ground effect: {-_rate_at(report, RATE_HEIGHT_M):.3f} m/s down "
                 f"{RATE_HEIGHT_M * 1000:g} mm above the ground")
        style = "-" if on else "--"
        ax_alt.plot(t[keep], np.array(tr.alt_m)[keep] * 1000.0, style, label=label)
        ax_vs.plot(t[keep], np.array(tr.climb_rate_m_s)[keep], style, label=label)
        ax_u.plot(t[keep], np.array(tr.command)[keep], style, label=label)
    heights = np.linspace(0.0, 0.16, 300)
    ratio_ax = ax_alt.twiny()
    ratio_ax.plot([ground_effect_ratio(aero.rotor_height_landed_m + h, aero.rotor_radius_m,
                                       aero.ground_effect_ratio_max) for h in heights], heights * 1000.0,
                  ":", color="grey")
    ratio_ax.set_xlabel("T / T_inf against the altitude (dotted; Cheeseman-Bennett at the hub height)", color="grey")
    ax_alt.set_ylim(-2.0, 160.0)
    ax_alt.set_ylabel("altitude of the body [mm]")
    ax_vs.set_ylabel("climb rate [m/s]")
    ax_u.set_ylabel("motor command [0..1]")
    ax_u.set_xlabel("time [s]")
    for ax in (ax_alt, ax_vs, ax_u):
        ax.grid(True, alpha=0.3)
    ax_alt.legend(loc="upper right", fontsize=8)
    others = ", ".join(other_effects) or "none"
    fig.suptitle(f"python -m sitl demo: landing of {airframe.name} with and without ground effect\n"
                 f"rotor R = {aero.rotor_radius_m * 1000:.1f} mm, hubs {aero.rotor_height_landed_m * 100:.1f} cm "
                 f"above the ground when landed; other aero effects: {others}", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
