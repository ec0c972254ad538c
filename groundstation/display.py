"""What the CLI shows people: status tables, the live ``watch`` view's content, progress bars; pure rendering.

Everything here turns records (:class:`~groundstation.telemetry.VehicleSnapshot`, parameter lists, a flight
summary) into rich renderables or plain text; the loops that refresh them live in the shells
(``groundstation.watch``, ``groundstation.__main__``). Progress bars refresh only when told (no timer thread).

Imports: the standard library, rich, and groundstation's pure modules.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from rich.console import Console, Group
from rich.panel import Panel
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn
from rich.table import Table
from rich.text import Text

from groundstation.missionfile import MissionItem, command_name, frame_name
from groundstation.paramfile import PARAM_TYPE_NAMES, ParamValue, format_value
from groundstation.telemetry import AUTOPILOT_NAMES, MAV_STATE_NAMES, MAV_TYPE_NAMES, VehicleSnapshot

PROGRESS_MIN_ITEMS = 10
"""Missions with at least this many items get a progress bar while they upload (on a terminal)."""


def _fmt(value: float | None, unit: str = "", digits: int = 1) -> str:
    if value is None:
        return "-"
    return f"{value:.{digits}f}{unit}"


def status_rows(s: VehicleSnapshot) -> list[tuple[str, str]]:
    """(label, value) rows of the status view, in display order; "-" where nothing was received."""
    autopilot = AUTOPILOT_NAMES.get(s.autopilot, str(s.autopilot)) if s.autopilot is not None else "-"
    vtype = MAV_TYPE_NAMES.get(s.vehicle_type, str(s.vehicle_type)) if s.vehicle_type is not None else "-"
    rows = [
        ("vehicle", f"system {s.sysid if s.sysid is not None else '-'}, {vtype}, autopilot {autopilot}"),
        ("mode", s.mode or "-"),
        ("armed", "-" if s.armed is None else ("ARMED" if s.armed else "disarmed")),
        ("landed state", s.landed_name or "-"),
    ]
    if s.position is not None:
        p = s.position
        speed = (p.vel_ned_m_s[0] ** 2 + p.vel_ned_m_s[1] ** 2) ** 0.5
        rows.append(("position", f"{p.lat_deg:.7f}, {p.lon_deg:.7f}"))
        rows.append(("altitude", f"{p.alt_rel_m:.2f} m above home, {p.alt_amsl_m:.2f} m AMSL"))
        rows.append(("velocity", f"{speed:.2f} m/s ground, {-p.vel_ned_m_s[2] + 0.0:.2f} m/s up; heading "
                     f"{_fmt(p.heading_deg, ' deg', 0)}"))
    else:
        rows.append(("position", "-"))
    if s.battery is not None:
        b = s.battery
        level = f", {b.charge_state_name}" if b.charge_state_name is not None else ""
        rows.append(("battery", f"{_fmt(b.voltage_v, ' V', 2)}, {_fmt(b.remaining_pct, ' %', 0)}{level}"))
    else:
        rows.append(("battery", "-"))
    if s.gps is not None:
        rows.append(("GPS", f"fix {s.gps.fix_name}, {s.gps.satellites if s.gps.satellites is not None else '-'} "
                     f"satellites, eph {_fmt(s.gps.eph_m, ' m', 2)}"))
    else:
        rows.append(("GPS", "-"))
    m = s.mission
    if m.total is not None or m.seq is not None:
        seq = m.seq if m.seq is not None else "-"
        total = m.total if m.total is not None else "-"
        rows.append(("mission", f"item {seq} of {total}, {m.state_name}, {len(m.reached)} reached"))
    else:
        rows.append(("mission", "-"))
    if s.home is not None:
        rows.append(("home", f"{s.home.lat_deg:.7f}, {s.home.lon_deg:.7f}, {s.home.alt_amsl_m:.1f} m AMSL"))
    if s.prearm_ok is not None:
        rows.append(("pre-arm checks", "ok" if s.prearm_ok else "NOT ok"))
    rows.append(("fence", _fence_text(s)))
    state = MAV_STATE_NAMES.get(s.system_status, str(s.system_status)) if s.system_status is not None else "-"
    rows.append(("failsafe", f"{'ACTIVE' if s.system_status in (5, 6) else 'none'} (state {state})"
                 + (f"; last: {s.failsafe_text}" if s.failsafe_text else "")))
    return rows


def _fence_text(s: VehicleSnapshot) -> str:
    f = s.fence
    if f is None or not f.present:
        return "none"
    text = "enabled" if f.enabled else "disabled"
    if f.breach_status:
        text += f", BREACHED ({f.breach_name})"
    elif not f.healthy:
        text += ", BREACHED"
    if f.breach_count:
        text += f", {f.breach_count} breaches"
    return text


def status_table(s: VehicleSnapshot, title: str = "") -> Table:
    table = Table(show_header=False, title=title or None, box=None, pad_edge=False)
    table.add_column(style="bold cyan", no_wrap=True)
    table.add_column()
    for label, value in status_rows(s):
        style = ""
        if label == "armed" and s.armed:
            style = "bold red"
        table.add_row(label, Text(value, style=style))
    return table


def watch_view(s: VehicleSnapshot, url: str, link_lost_after_s: float = 3.0) -> Panel:
    """The live view: the status table, the last STATUSTEXTs, and a link warning when heartbeats stop."""
    parts: list[Any] = [status_table(s)]
    age = s.heartbeat_age_s
    if age is not None and age > link_lost_after_s:
        parts.append(Text(f"LINK LOST: no heartbeat for {age:.1f} s", style="bold red"))
    if s.status_texts:
        texts = Table(show_header=False, box=None, pad_edge=False)
        texts.add_column(style="yellow", no_wrap=True)
        texts.add_column()
        for t in s.status_texts[-5:]:
            texts.add_row(t.severity_name, t.text)
        parts.append(Text(""))
        parts.append(texts)
    return Panel(Group(*parts), title=f"quadpilot ground station - {url}", subtitle="Ctrl-C to quit")


def mission_table(items: Sequence[MissionItem], first_line: int | None = None) -> Table:
    table = Table(title=f"{len(items)} mission items")
    for name in ("seq", "command", "frame", "p1", "p2", "p3", "p4", "x / lat", "y / lon", "z / alt"):
        table.add_column(name, justify="right" if name not in ("command", "frame") else "left")
    for seq, item in enumerate(items):
        table.add_row(str(seq), command_name(item.command), frame_name(item.frame),
                      *(f"{v:g}" for v in item.params), f"{item.x:.7f}" if item.is_global else f"{item.x:g}",
                      f"{item.y:.7f}" if item.is_global else f"{item.y:g}", f"{item.z:g}")
    return table


def param_table(params: Iterable[ParamValue]) -> Table:
    table = Table(box=None)
    table.add_column("name", style="bold")
    table.add_column("value", justify="right")
    table.add_column("type")
    for p in sorted(params, key=lambda q: q.name):
        table.add_row(p.name, format_value(p.value, p.param_type), PARAM_TYPE_NAMES.get(p.param_type, "?"))
    return table


def summary_table(rows: Sequence[tuple[str, str]], title: str = "flight summary") -> Table:
    table = Table(show_header=False, title=title, box=None, pad_edge=False)
    table.add_column(style="bold cyan", no_wrap=True)
    table.add_column()
    for label, value in rows:
        table.add_row(label, value)
    return table


class TransferProgress:
    """A rich progress bar for a mission transfer, drawn on ``console`` (normally stderr) when ``enabled``.

    Use as a context manager; pass :meth:`update` as the client's ``progress(done, total)`` callback.
    """

    def __init__(self, console: Console, description: str, enabled: bool) -> None:
        self.enabled = enabled
        self._progress = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                                  console=console, auto_refresh=False, transient=False, disable=not enabled)
        self._task = self._progress.add_task(description, total=None)
        self._drawn_percent = -1

    def __enter__(self) -> TransferProgress:
        if self.enabled:
            self._progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self.enabled:
            self._progress.refresh()
            self._progress.stop()

    def update(self, done: int, total: int) -> None:
        """Advance the bar; it is redrawn at each whole percent (drawing costs more than sending an item)."""
        if not self.enabled:
            return
        percent = 100 * done // max(total, 1)
        self._progress.update(self._task, completed=done, total=total)
        if percent != self._drawn_percent or done == total:
            self._drawn_percent = percent
            self._progress.refresh()
