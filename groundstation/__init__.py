"""quadpilot's ground-station CLI: ``python -m groundstation``.

A black-box MAVLink client: it imports neither ``autopilot`` nor ``sitl``, so what works against
our vehicle works against any MAVLink vehicle (the launcher and the demo start those packages as
``python -m`` processes, never by import).

Pure modules (no sockets, clocks, threads or processes; they may import pymavlink's generated
dialect and rich, never ``pymavlink.mavutil``): missionfile (QGC WPL 110 and .plan files), paramfile
(parameter files and value encodings), modes (custom_mode layouts), telemetry (the vehicle's state
from its messages), summary (planned path, tracking error, flight summary), display (what people see),
rtt (the round-trip estimate and retransmission timeout of a link).

I/O shells: client (the pymavlink connection and the command, mission and parameter protocols),
transfer (mission and parameter transfers with RTT-adapted retries, for lossy links), watch (the live
view loop), launcher (starts sitl and autopilot processes), demo (the ``make demo`` flight), __main__
(argument parsing only).
"""
