"""The plant's physics: pure, plain floats, seeded randomness.

- :mod:`.dynamics`: the 6-DOF rigid body, motors, drag (at the moving hubs), ground contact, RK4.
- :mod:`.aero`: ground effect, inflow and translational lift, blade flapping (switchable, per rotor).
- :mod:`.wind`: constant wind, Dryden turbulence, 1-cosine gusts.
- :mod:`.sensors`: IMU, magnetometer, barometer, GPS.
- :mod:`.plant`: all of it stepped per frame.

May import: the standard library, numpy, :mod:`autopilot.model`.
"""
