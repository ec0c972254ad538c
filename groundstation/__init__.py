"""quadpilot's ground-station CLI: ``python -m groundstation``.

A black-box MAVLink client: it imports neither ``autopilot`` nor ``sitl``, so what works against
our vehicle works against any MAVLink vehicle.

client (pymavlink connection, command/mission/parameter protocols), missionfile (QGC WPL 110 and
.plan, pure), display (terminal views with rich), launcher (starts sitl and autopilot processes),
__main__ (argument parsing only).
"""
