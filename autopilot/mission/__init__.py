"""Missions, pure: the mission item record and its validation (items), and the sequencer (sequencer).

What lives here: :class:`autopilot.mission.items.MissionItem` (one MAVLink mission item, as uploaded),
its validation against what the vehicle flies (with the MAV_MISSION_RESULT code a ground station is
sent), the few MAVLink mission constants as IntEnums (the one place they are defined in the pure
core), and the sequencer that says which item to fly next.

May import: the standard library and the autopilot's other pure modules. Never pymavlink (only
autopilot.hil.codec and autopilot.shell may), never sockets, clocks, threads or processes.
"""
