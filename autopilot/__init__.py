"""quadpilot's flight stack: ``python -m autopilot``.

Pure core (no sockets, clocks, threads or processes; unit-tested and flown in-process):
  frames, types, vehicle (airframe description), hil (lockstep frame records) and hil_codec,
  params, mixer, control/ (the paper's controllers, geometric controller, wind estimator),
  trajectory/ (helix, cubic, the paper's waypoint generator, minimum snap), mission/ (items,
  sequencer), modes and core (the whole flight stack stepped once per simulator frame).
I/O shell (thin): shell/ (simulator link, MAVLink endpoints and protocols, the fixed-rate loop) and
  __main__.

May import: the standard library, numpy, scipy, pymavlink (pymavlink only in hil_codec and shell/).
Never imports sitl or groundstation: the flight stack does not depend on its simulator.
"""
