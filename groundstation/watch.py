"""``python -m groundstation watch``: the live terminal view, refreshed until Ctrl-C (an I/O shell: clock, loop).

Imports: the standard library, rich, and groundstation (client, display).
"""

from __future__ import annotations

import time

from rich.console import Console
from rich.live import Live

from groundstation.client import VehicleClient
from groundstation.display import watch_view

STREAM_REQUESTS = (33, 1, 147, 24, 245, 42, 242)
"""GLOBAL_POSITION_INT, SYS_STATUS, BATTERY_STATUS, GPS_RAW_INT, EXTENDED_SYS_STATE, MISSION_CURRENT, HOME_POSITION."""


def run_watch(client: VehicleClient, console: Console, refresh_hz: float = 4.0,
              duration_s: float | None = None) -> int:
    """Show the vehicle's status, refreshed ``refresh_hz`` times a second, until Ctrl-C (or ``duration_s``)."""
    for message_id in STREAM_REQUESTS:
        client.request_message(message_id)
    period = 1.0 / refresh_hz
    end = None if duration_s is None else time.monotonic() + duration_s
    try:
        with Live(watch_view(client.snapshot, client.url), console=console, auto_refresh=False,
                  screen=False) as live:
            next_draw = time.monotonic()
            while end is None or time.monotonic() < end:
                client.recv(max(0.0, next_draw - time.monotonic()))
                if time.monotonic() >= next_draw:
                    live.update(watch_view(client.snapshot, client.url), refresh=True)
                    next_draw = time.monotonic() + period
    except KeyboardInterrupt:
        pass
    return 0
