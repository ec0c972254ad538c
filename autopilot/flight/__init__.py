"""The flight core: the stages stepped once per simulator frame, and what composes them.

- :mod:`.core`: :class:`~.core.AutopilotCore`, the thin composition stepping the stages in the order its
  docstring gives (sensor adapter, estimator, pre-flight, commander with land detector and mission bridge,
  guidance, control chain, battery); its ``apply`` is the commander's.
- :mod:`.commander`: the mode machine, the one place that decides the mode: the command handlers with their
  preconditions, auto-disarm, takeoff complete, and the failsafe arbitration (one hook,
  ``Commander.failsafe_action``, issuing records with source FAILSAFE).
- :mod:`.mission_bridge`: the mission sequencer to guidance (targets planned once, item reached, DO items through
  ``apply`` with source MISSION, set current, mission state for the status).
- :mod:`.events`: what the shell broadcasts (STATUSTEXT, mode changes, items reached) and the shared event log.
- :mod:`.commands`: the one command vocabulary (typed records, :class:`~.commands.CommandSource`).
- :mod:`.preflight`: GPS freshness, origin, home and the arming checks.
- :mod:`.land_detector`: MAV_LANDED_STATE and touchdown (LNDMC_*), config pushed on parameter change.
- :mod:`.control_chain`: wind estimator, controller, mixer, saturation fed back; shared by the core and the
  follower (no second copy).
- :mod:`.modes`: flight modes in the PX4 custom_mode layout, command results and reasons, MAVLink enums.
- :mod:`.battery`: the battery model and state of charge (typed :class:`~.battery.BatteryConfig`, pushed).
- :mod:`.script`: timed commands in simulated time (repeatable flights), decoded into command records.
- :mod:`.follower`: a controller flying one trajectory (the paper's experiments).
- :mod:`.param_table`: every parameter of the flight stack, in one fixed order.

Pure. May import every other pure package of the autopilot (model, hil, estimation, control, guidance,
mission); never ``autopilot.shell``.
"""
