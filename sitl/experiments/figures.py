"""The paper-style figures of the experiments (matplotlib, Agg backend: files only, no display).

Like the paper's Figs. 2-8: position and velocity against time, desired (dashed) against actual (solid), per
axis; alpha_hat against time; and a 3-D path. Axes are the paper's x (north), y (east) and z (up: altitude),
so the plots read like the paper's; units SI. Every function writes one PNG and returns its path.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from sitl.experiments.flight import Flight  # noqa: E402

DPI = 110
_AXES = ("x (north)", "y (east)", "z (up)")
_ALPHA_NAMES = ("m [kg]", "I_roll [kg m^2]", "I_pitch [kg m^2]", "I_yaw [kg m^2]", "m r [kg m]")


MAX_POINTS = 2500
"""Lines are drawn from at most this many samples (every k-th frame): the same picture, far faster to draw."""


def _stride(n: int) -> int:
    return max(1, -(-n // MAX_POINTS))


def _up(ned: np.ndarray) -> np.ndarray:
    """NED rows -> the paper's (x north, y east, z up)."""
    out = np.array(ned, dtype=float, copy=True)
    out[:, 2] = -out[:, 2]
    return out


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_vs_time(flight: Flight, title: str, path: Path, what: str) -> Path:
    """Position (``what="position"``) or velocity (``"velocity"``) per axis: desired dashed, actual solid."""
    if what == "position":
        actual, desired, unit = _up(flight.pos_ned_m), _up(flight.setpoint_pos_ned_m), "m"
    elif what == "velocity":
        actual, desired, unit = _up(flight.vel_ned_m_s), _up(flight.setpoint_vel_ned_m_s), "m/s"
    else:
        raise ValueError(f"what must be 'position' or 'velocity', got {what!r}")
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    k_ = _stride(len(flight.time_s))
    t = flight.time_s[::k_]
    for k, ax in enumerate(axes):
        ax.plot(t, desired[::k_, k], "--", color="tab:orange", label="desired")
        ax.plot(t, actual[::k_, k], "-", color="tab:blue", linewidth=1.0, label="actual")
        ax.set_ylabel(f"{_AXES[k]} [{unit}]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{title}: {what} vs time", fontsize=10)
    return _save(fig, path)


def plot_path_3d(flights: Sequence[tuple[str, Flight]], title: str, path: Path) -> Path:
    """The 3-D path(s) against the desired one (of the first flight)."""
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    k_ = _stride(len(flights[0][1].time_s))
    des = _up(flights[0][1].setpoint_pos_ned_m)[::k_]
    ax.plot(des[:, 0], des[:, 1], des[:, 2], "--", color="tab:orange", label="desired")
    for label, fl in flights:
        p = _up(fl.pos_ned_m)[::_stride(len(fl.time_s))]
        ax.plot(p[:, 0], p[:, 1], p[:, 2], "-", linewidth=1.0, label=label)
    ax.set_xlabel("x (north) [m]")
    ax.set_ylabel("y (east) [m]")
    ax.set_zlabel("z (up) [m]")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def plot_alpha(flight: Flight, true_alpha: Sequence[float], title: str, path: Path) -> Path:
    """alpha_hat components against time (Fig. 8), each with the true value dashed."""
    if flight.alpha_hat is None:
        raise ValueError(f"flight {flight.spec.name!r} has no alpha_hat (not the adaptive controller)")
    fig, axes = plt.subplots(5, 1, figsize=(8, 9), sharex=True)
    k_ = _stride(len(flight.time_s))
    for k, ax in enumerate(axes):
        ax.plot(flight.time_s[::k_], flight.alpha_hat[::k_, k], "-", color="tab:blue", label="alpha_hat")
        ax.axhline(true_alpha[k], linestyle="--", color="tab:green", label="true")
        ax.set_ylabel(_ALPHA_NAMES[k], fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{title}: alpha_hat vs time", fontsize=10)
    return _save(fig, path)


def plot_wind_estimates(time_s: np.ndarray, true_ned: np.ndarray,
                        groups: Sequence[tuple[str, Sequence[tuple[str, np.ndarray]]]], title: str,
                        path: Path) -> Path:
    """Estimated wind north and east (columns) against the true wind, one row per estimator (own scales)."""
    fig, axes = plt.subplots(len(groups), 2, figsize=(11, 3.2 * len(groups)), sharex=True, squeeze=False)
    k_ = _stride(len(time_s))
    for row, (group, estimates) in enumerate(groups):
        for k in range(2):
            ax = axes[row][k]
            ax.plot(time_s[::k_], true_ned[::k_, k], "--", color="black", label="true")
            for label, est in estimates:
                ax.plot(time_s[::k_], est[::k_, k], "-", linewidth=1.0, label=label)
            ax.set_ylabel(f"wind {'north' if k == 0 else 'east'} [m/s]")
            ax.set_title(group, fontsize=9)
            ax.grid(True, alpha=0.3)
        axes[row][0].legend(loc="best", fontsize=7)
    for k in range(2):
        axes[-1][k].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def plot_errors(flights: Sequence[tuple[str, Flight]], title: str, path: Path, log_scale: bool = False) -> Path:
    """|position error| against time for several flights."""
    fig, ax = plt.subplots(1, 1, figsize=(8, 4))
    for label, fl in flights:
        k_ = _stride(len(fl.time_s))
        ax.plot(fl.time_s[::k_], fl.pos_errors_m[::k_], "-", linewidth=1.0, label=label)
    if log_scale:
        ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|position error| [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title, fontsize=10)
    return _save(fig, path)
