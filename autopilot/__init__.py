"""quadpilot's flight stack: ``python -m autopilot``.

Pure core (no sockets, clocks, threads or processes; unit-tested and flown in-process):
  frames (NED/FRD, quaternions, geodetic), types (records between stages), vehicle (the airframe
  description; airframes/*.toml), params and param_table (every parameter, declared once), hil (the
  lockstep frame records) and hil_codec (their fast MAVLink 2 codec), estimate (state from the frame),
  control/ (the paper's feedback-linearized and adaptive controllers, the geometric controller, wind
  estimators), mixer, trajectory/ (helix, cubic, the paper's waypoint generator, minimum snap),
  mission/ (items and validation, the sequencer, the WPL reader), guidance (what to fly -> trajectories),
  modes (PX4 custom_mode layout, MAVLink enums), battery, script (timed commands in simulated time),
  core (the whole flight stack stepped once per simulator frame), follower (a controller flying one
  trajectory, for experiments).
I/O shell (thin): shell/ (simulator link, MAVLink endpoints, the mission/parameter/command protocols,
  telemetry, signing, the one-thread loop, parameter persistence) and __main__.

May import: the standard library, numpy, scipy, pymavlink (pymavlink only in hil_codec and shell/).
Never imports sitl or groundstation: the flight stack does not depend on its simulator.
"""
