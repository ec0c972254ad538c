"""quadpilot's plant: ``python -m sitl``.

Pure: dynamics (6-DOF rigid body, motors, drag, ground contact, RK4), wind, sensors, plant (all of
it stepped per frame), hil_frames (plant state to lockstep frames), runner (the in-process runner
that flies the autopilot core without sockets), experiments/ (the paper's experiments).
I/O shell: lockstep (the UDP lockstep server), framelog (the per-frame log file), __main__.

May import: the standard library, numpy, scipy, pymavlink, and the autopilot's pure modules (never
``autopilot.shell`` or ``autopilot.__main__``). Never imports groundstation.
"""
