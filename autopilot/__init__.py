"""quadpilot's flight stack: ``python -m autopilot``.

Pure core (no sockets, clocks, threads or processes; unit-tested and flown in-process), bottom to top:
  model/       conventions (NED/FRD, quaternions, geodetic), the records between stages, the airframe
               description (airframes/*.toml), parameter declarations and the store;
  hil/         the lockstep frame records and their fast MAVLink 2 codec (shared with sitl);
  estimation/  the state the vehicle flies on (ground truth for now);
  control/     the paper's feedback-linearized and adaptive controllers, the geometric controller, the
               wind estimators, the mixer;
  guidance/    trajectories (helix, cubic, the paper's waypoint generator, minimum snap) and the planner
               that turns what to fly into them;
  mission/     mission items and validation, the sequencer, the WPL reader;
  flight/      modes, battery, scripts, the trajectory follower, the parameter table, and the core that
               steps the flight stack once per simulator frame.
I/O shell (thin): shell/ (simulator link, MAVLink endpoints, the mission/parameter/command protocols,
  telemetry, signing, the one-thread loop, parameter persistence), cli_args (argument types) and __main__.

May import: the standard library, numpy, scipy, pymavlink (pymavlink only in hil.codec and shell/).
Never imports sitl or groundstation: the flight stack does not depend on its simulator.
"""

from autopilot import native as _native

_native.install()
