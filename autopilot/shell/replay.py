"""``python -m autopilot replay LOG``: the estimator re-run on a simulator frame log's sensor stream.

Reads a ``python -m sitl --log`` frame log (CSV, :mod:`sitl.framelog`'s columns, read by name), turns each row's
sensor readings (SI, as the simulator produced them, before the MAVLink wire's float32 rounding) into a
:class:`~autopilot.hil.sensor_adapter.SensorFrame`, runs :class:`~autopilot.estimation.eskf.Eskf` over them with
the parameters' defaults (or ``--params FILE``), and writes one CSV row per frame: the estimate (NED around
home, like the log's truth), its 1-sigma per axis, the status (flags, validity, test ratios). Floats are written
with ``repr`` and the filter is deterministic, so the same log gives the same bytes on every run (PX4's
replay "change indicator" idea). ``--plot FILE`` draws estimate against truth with 3-sigma bands (matplotlib).

The EKF origin is the log's first true position (what the flight core takes as origin), so a log that starts in
the air replays as it flew. The truth columns are read only for the plot.

Exit codes: 0 done, 2 a bad option or log (the message names the file, line and column).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from autopilot.estimation.eskf import Eskf
from autopilot.estimation.eskf_params import PARAMS, EskfConfig
from autopilot.estimation.eskf_state import euler_of
from autopilot.hil.sensor_adapter import BaroSample, GpsSample, ImuSample, MagSample, SensorFrame, TruthState
from autopilot.model.frames import DEFAULT_HOME, GeoPoint, geodetic_from_ned
from autopilot.model.params import ParamError, ParamStore

OUT_COLUMNS = (
    "time_usec", "est_pos_n_m", "est_pos_e_m", "est_pos_d_m", "est_vel_n_m_s", "est_vel_e_m_s", "est_vel_d_m_s",
    "est_q_w", "est_q_x", "est_q_y", "est_q_z", "sd_pos_n_m", "sd_pos_e_m", "sd_pos_d_m", "sd_vel_n_m_s",
    "sd_vel_e_m_s", "sd_vel_d_m_s", "sd_att_x_rad", "sd_att_y_rad", "sd_att_z_rad", "flags", "attitude_valid",
    "pos_horiz_valid", "gps_fused", "test_ratio_pos", "test_ratio_vel", "test_ratio_hgt", "test_ratio_mag",
)
_NEEDED = ("time_usec", "reset", "pos_n_m", "pos_e_m", "pos_d_m", "accel_x_m_s2", "gyro_x_rad_s", "mag_x_gauss",
           "pressure_hpa", "pressure_alt_m", "temperature_c", "gps", "gps_time_usec", "gps_lat_deg", "gps_eph_m")


class ReplayError(ValueError):
    """A log that cannot be replayed; the message names the file, line and column."""


@dataclass(frozen=True)
class LogRow:
    frame: SensorFrame
    true_pos_ned_m: tuple[float, float, float]
    true_vel_ned_m_s: tuple[float, float, float]
    true_q: tuple[float, float, float, float]


def _f(row: dict[str, str], key: str, where: str) -> float:
    try:
        return float(row[key])
    except (KeyError, ValueError, TypeError):
        raise ReplayError(f"{where}: column {key!r} is {row.get(key)!r}, not a number") from None


def read_log(path: Path) -> Iterator[LogRow]:
    """The rows of a frame log as sensor frames and truth (see the module docstring)."""
    with path.open(newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in _NEEDED if c not in (reader.fieldnames or ())]
        if missing:
            raise ReplayError(f"{path}: not a sitl frame log with GPS accuracy columns (missing {', '.join(missing)})")
        for line, row in enumerate(reader, start=2):
            yield _row(row, f"{path}:{line}")


def _vec(row: dict[str, str], keys: Sequence[str], where: str) -> tuple[float, float, float]:
    return (_f(row, keys[0], where), _f(row, keys[1], where), _f(row, keys[2], where))


def _row(row: dict[str, str], where: str) -> LogRow:
    t = int(_f(row, "time_usec", where))
    gps = None
    if _f(row, "gps", where) == 1.0:
        gps = GpsSample(int(_f(row, "gps_time_usec", where)), int(_f(row, "gps_fix_type", where)),
                        _f(row, "gps_lat_deg", where), _f(row, "gps_lon_deg", where), _f(row, "gps_alt_m", where),
                        _vec(row, ("gps_vel_n_m_s", "gps_vel_e_m_s", "gps_vel_d_m_s"), where),
                        _f(row, "gps_eph_m", where), _f(row, "gps_epv_m", where),
                        int(_f(row, "gps_satellites", where)))
    vel = _vec(row, ("vel_n_m_s", "vel_e_m_s", "vel_d_m_s"), where)
    q = (_f(row, "q_w", where), _f(row, "q_x", where), _f(row, "q_y", where), _f(row, "q_z", where))
    frame = SensorFrame(
        t, _f(row, "reset", where) == 1.0,
        ImuSample(t, _vec(row, ("accel_x_m_s2", "accel_y_m_s2", "accel_z_m_s2"), where),
                  _vec(row, ("gyro_x_rad_s", "gyro_y_rad_s", "gyro_z_rad_s"), where)),
        BaroSample(t, _f(row, "pressure_hpa", where) * 100.0, _f(row, "pressure_alt_m", where),
                   _f(row, "temperature_c", where)),
        MagSample(t, _vec(row, ("mag_x_gauss", "mag_y_gauss", "mag_z_gauss"), where)),
        gps, TruthState(t, math.nan, math.nan, math.nan, vel, q, (math.nan, math.nan, math.nan)))
    return LogRow(frame, _vec(row, ("pos_n_m", "pos_e_m", "pos_d_m"), where), vel, q)


def replay(log_path: Path, out: TextIO, config: EskfConfig, home: GeoPoint) -> list[tuple[LogRow, tuple[float, ...]]]:
    """Run the filter over the log, write the CSV to ``out``; returns (row, output values) pairs for the plot."""
    eskf = Eskf(config)
    out.write(",".join(OUT_COLUMNS) + "\n")
    kept: list[tuple[LogRow, tuple[float, ...]]] = []
    origin: GeoPoint | None = None
    offset = (0.0, 0.0, 0.0)
    for row in read_log(log_path):
        if origin is None or row.frame.reset:
            offset = row.true_pos_ned_m
            origin = GeoPoint(*geodetic_from_ned(home, offset))
        est = eskf.update(row.frame, origin)
        st = eskf.status
        var = eskf.variances()
        p = est.pos_ned_m
        values: tuple[float, ...] = (
            row.frame.time_usec, p[0] + offset[0], p[1] + offset[1], p[2] + offset[2], *est.vel_ned_m_s,
            *est.q_ned_frd, *(math.sqrt(v) for v in var.pos_ned_m2), *(math.sqrt(v) for v in var.vel_ned_m2_s2),
            *(math.sqrt(v) for v in var.att_frd_rad2), st.flags, int(st.attitude_valid), int(st.pos_horiz_valid),
            int(st.gps_fused), st.test_ratio_pos, st.test_ratio_vel, st.test_ratio_hgt, st.test_ratio_mag)
        out.write(",".join(map(repr, values)) + "\n")
        kept.append((row, values))
    return kept


def plot(kept: list[tuple[LogRow, tuple[float, ...]]], path: Path) -> None:
    """Estimate against truth with 3-sigma bands: position, velocity (NED) and Euler angles."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    t = np.array([v[0] for _, v in kept]) * 1e-6
    est = np.array([v[1:7] for _, v in kept])
    sd = np.array([v[11:17] for _, v in kept])
    truth = np.array([(*r.true_pos_ned_m, *r.true_vel_ned_m_s) for r, _ in kept])
    eul_est = np.degrees(np.array([euler_of((v[7], v[8], v[9], v[10])) for _, v in kept]))
    eul_true = np.degrees(np.array([euler_of(r.true_q) for r, _ in kept]))
    att_sd = np.degrees(np.array([v[17:20] for _, v in kept]))
    fig, axes = plt.subplots(3, 3, figsize=(15, 10), sharex=True)
    names = ("north (m)", "east (m)", "down (m)", "v north (m/s)", "v east (m/s)", "v down (m/s)")
    for i in range(6):
        ax = axes[i % 3][i // 3]
        ax.fill_between(t, est[:, i] - 3 * sd[:, i], est[:, i] + 3 * sd[:, i], color="C0", alpha=0.2,
                        label="estimate +-3 sigma")
        ax.plot(t, truth[:, i], "k", lw=1, label="truth")
        ax.plot(t, est[:, i], "C0", lw=1, label="estimate")
        ax.set_ylabel(names[i])
    for i, name in enumerate(("roll (deg)", "pitch (deg)", "yaw (deg)")):
        ax = axes[i][2]
        ax.fill_between(t, eul_est[:, i] - 3 * att_sd[:, i], eul_est[:, i] + 3 * att_sd[:, i], color="C1",
                        alpha=0.2, label="estimate +-3 sigma (body axis)")
        ax.plot(t, eul_true[:, i], "k", lw=1, label="truth")
        ax.plot(t, eul_est[:, i], "C1", lw=1, label="estimate")
        ax.set_ylabel(name)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    axes[0][0].legend(loc="best", fontsize=8)
    axes[0][2].legend(loc="best", fontsize=8)
    fig.suptitle("ESKF replay: estimate vs truth")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _home(text: str) -> GeoPoint:
    try:
        lat, lon, alt = (float(x) for x in text.split(","))
        return GeoPoint(lat, lon, alt)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected LAT,LON,ALT, got {text!r} ({exc})") from None


def _config(param_files: Sequence[Path], sets: Sequence[str]) -> EskfConfig:
    store = ParamStore(PARAMS)
    pairs: list[tuple[str, str, str]] = []
    for f in param_files:
        for n, line in enumerate(f.read_text(encoding="utf-8").splitlines(), start=1):
            fields = line.replace(",", " ").split()
            if fields and not line.lstrip().startswith("#") and fields[0] in store:
                pairs.append((fields[0], fields[1] if len(fields) > 1 else "", f"{f}:{n}"))
    for s in sets:
        name, _, value = s.partition("=")
        pairs.append((name, value, f"--set {s}"))
    for name, value, where in pairs:
        try:
            store.set(name, float(value))
        except (ParamError, ValueError) as exc:
            raise ReplayError(f"{where}: {exc}") from None
    return EskfConfig.from_params(store)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m autopilot replay", description=__doc__.splitlines()[0])
    p.add_argument("log", type=Path, help="a python -m sitl --log frame log")
    p.add_argument("--out", type=Path, default=None, help="estimates CSV (default: LOG with .eskf.csv)")
    p.add_argument("--plot", type=Path, default=None, metavar="PNG", help="estimate vs truth with 3-sigma bands")
    p.add_argument("--home", type=_home, default=DEFAULT_HOME, metavar="LAT,LON,ALT",
                   help="the simulator's --home (default PX4 SITL's)")
    p.add_argument("--params", type=Path, action="append", default=[], metavar="FILE",
                   help="parameter file (NAME VALUE lines; only EKF2_* are read)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="one EKF2_* parameter")
    args = p.parse_args(argv)
    out_path = args.out if args.out is not None else args.log.with_suffix(".eskf.csv")
    try:
        config = _config(args.params, args.set)
        with out_path.open("w", encoding="utf-8", newline="") as out:
            kept = replay(args.log, out, config, args.home)
    except (ReplayError, OSError) as exc:
        print(f"autopilot replay: error: {exc}", file=sys.stderr)
        return 2
    if args.plot is not None:
        plot(kept, args.plot)
    print(f"{len(kept)} frames -> {out_path}" + (f", {args.plot}" if args.plot else ""))
    return 0
