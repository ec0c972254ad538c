"""The lockstep link's records, codec and protocol: what the simulator and the flight stack share on the wire.

- :mod:`.records`: the HIL messages as typed records (``HIL_SENSOR``, ``HIL_STATE_QUATERNION``, ``HIL_GPS``,
  ``HIL_ACTUATOR_CONTROLS``), a simulator frame, the lockstep and armed flags.
- :mod:`.codec`: a fast MAVLink 2 codec for these few hot messages, byte-identical to pymavlink.
- :mod:`.lockstep`: the lockstep protocol without I/O, both ends (``SimSide``: frame encoding, the reset
  flag, the reply to the current frame; ``AutopilotSide``: repeated frames, resets, replies stamped with the
  frame's time and the lockstep flag). The UDP server, the in-process runner and the sim link all use it.
- :mod:`.sensor_adapter`: a simulator frame -> an SI :class:`~.sensor_adapter.SensorFrame` (IMU, baro, mag,
  GPS, and the ground truth kept apart, labelled as truth): the only place on the autopilot side that knows
  the HIL wire units.

Pure. May import: the standard library, :mod:`autopilot.model`, pymavlink (the codec checks itself against
it). ``sitl`` imports it to build, encode and serve its frames.
"""
