"""The per-frame log of ``python -m sitl --log FILE``: ground truth, commands and sensor data, one row a frame.

Format: CSV, one header line (:data:`COLUMNS`) then one row per stepped frame, ``\\n`` line ends. Floats
are written with ``repr`` (the shortest string that reads back to the same double), integers and flags
as integers, missing values (the GPS columns on frames without a new fix) as ``nan``. Read it with
``numpy.genfromtxt(path, delimiter=",", names=True)`` (or :func:`read_framelog`) or
``pandas.read_csv(path)``.

A row holds the state and sensor readings *at* ``time_usec`` (what the frame sent) and the commands the
autopilot answered with, which the plant then held for the frame period. Resent frames are not rows: a
row is written once, when its reply arrives, so the log depends only on the flight, never on timing:
the same seed and inputs give the same bytes. After a plant reset ``time_usec`` starts again at 0 and
``reset`` is 1 on that first row.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

import numpy as np

if TYPE_CHECKING:
    from sitl.physics.plant import PlantState
    from sitl.physics.sensors import SensorReadings

COLUMNS: tuple[str, ...] = (
    "time_usec", "time_s", "reset",
    # ground truth
    "pos_n_m", "pos_e_m", "pos_d_m",
    "vel_n_m_s", "vel_e_m_s", "vel_d_m_s",
    "q_w", "q_x", "q_y", "q_z",
    "rate_x_rad_s", "rate_y_rad_s", "rate_z_rad_s",
    "motor0_rad_s", "motor1_rad_s", "motor2_rad_s", "motor3_rad_s",
    "landed",
    "wind_n_m_s", "wind_e_m_s", "wind_d_m_s",
    # the autopilot's answer (HIL_ACTUATOR_CONTROLS), held over the frame
    "cmd0", "cmd1", "cmd2", "cmd3", "armed",
    # sensors
    "accel_x_m_s2", "accel_y_m_s2", "accel_z_m_s2",
    "gyro_x_rad_s", "gyro_y_rad_s", "gyro_z_rad_s",
    "mag_x_gauss", "mag_y_gauss", "mag_z_gauss",
    "pressure_hpa", "pressure_alt_m", "temperature_c",
    "gps", "gps_time_usec", "gps_lat_deg", "gps_lon_deg", "gps_alt_m",
    "gps_vel_n_m_s", "gps_vel_e_m_s", "gps_vel_d_m_s",
    "gps_eph_m", "gps_epv_m", "gps_satellites", "gps_fix_type",
)
HEADER = ",".join(COLUMNS) + "\n"
_NO_GPS = ",0,nan,nan,nan,nan,nan,nan,nan,nan,nan,nan,nan"


def format_row(state: PlantState, readings: SensorReadings, commands: Sequence[float], armed: bool,
               reset: bool) -> str:
    """One CSV line (with its ``\\n``) for a frame; see :data:`COLUMNS`."""
    t = readings.time_usec
    w = state.motor_speeds_rad_s
    values = (
        t, t / 1e6, int(reset),
        *state.pos_ned_m, *state.vel_ned_m_s, *state.q_ned_frd, *state.rate_frd_rad_s,
        w[0], w[1], w[2], w[3], int(state.landed), *state.wind_ned_m_s,
        commands[0], commands[1], commands[2], commands[3], int(armed),
        *readings.accel_frd_m_s2, *readings.gyro_frd_rad_s, *readings.mag_frd_gauss,
        readings.pressure_hpa, readings.pressure_alt_m, readings.temperature_c,
    )
    line = ",".join(map(repr, values))
    gps = readings.gps
    if gps is None:
        return line + _NO_GPS + "\n"
    vn, ve, vd = gps.vel_ned_m_s
    return (f"{line},1,{gps.time_usec},{gps.lat_deg!r},{gps.lon_deg!r},{gps.alt_m!r},{vn!r},{ve!r},{vd!r},"
            f"{gps.eph_m!r},{gps.epv_m!r},{gps.satellites},{gps.fix_type}\n")


class FrameLog:
    """Writes :func:`format_row` lines to a file; the header goes first. Close it (or use ``with``) to flush."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file: TextIO = open(self.path, "w", encoding="ascii", newline="\n")  # noqa: SIM115 (closed in close())
        self._file.write(HEADER)
        self.rows = 0

    def write(self, state: PlantState, readings: SensorReadings, commands: Sequence[float], armed: bool,
              reset: bool) -> None:
        self._file.write(format_row(state, readings, commands, armed, reset))
        self.rows += 1

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> FrameLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_framelog(path: str | Path) -> np.ndarray:
    """The log as a numpy structured array (one field per column, floats)."""
    data = np.genfromtxt(path, delimiter=",", names=True, dtype=float)
    return np.atleast_1d(data)
