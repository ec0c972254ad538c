"""The autopilot's I/O shell: everything that touches sockets, serial ports and clocks.

What lives here (one thread, no hidden state outside the objects the loop owns):
  - sim_link: the lockstep link to ``python -m sitl`` (HIL frames in, one HIL_ACTUATOR_CONTROLS out per
    frame, through the fast codec :mod:`autopilot.hil.codec`); stall detection on the wall clock.
  - endpoints: the transports to ground stations (UDP out, a UDP server that learns its peers, serial).
  - gcs: the MAVLink links (one parser, sequence counter and stream schedule per peer) and the
    dispatch of what ground stations send; commands: COMMAND_LONG/COMMAND_INT -> the flight core.
  - telemetry: the MAVLink messages the vehicle sends and their wall-clock stream rates.
  - personality: the MAVLink identity (``--personality px4|generic``): autopilot type, versions,
    capability bits, the standard-modes messages.
  - mission_protocol, param_protocol: the mission and parameter micro-services (plugged into gcs).
  - param_file: parameter persistence (atomic writes); storage: the vehicle's mission lists kept across
    restarts (``--storage``; one file per list type, atomic writes, damaged files reported).
  - rtt: the round-trip estimate and retransmission timeout of the mission upload's retries.
  - loop: the one-thread poll loop that serves the simulator and the ground stations.

Time (ARCHITECTURE.md, Time): every time field sent is simulated time (the last frame's); stream rates,
protocol retries and link-loss detection run on the wall clock (``time.monotonic``).

May import: the standard library (socket, select, time, os, ...), pymavlink, pyserial, and the pure
modules of :mod:`autopilot`. Never sitl or groundstation.
"""
