"""The flight core: the stages stepped once per simulator frame, and what composes them.

- :mod:`.core`: the whole flight stack stepped once per frame (:class:`~.core.AutopilotCore`).
- :mod:`.modes`: flight modes in the PX4 custom_mode layout, command results, MAVLink enums.
- :mod:`.battery`: the battery model and state of charge.
- :mod:`.script`: timed commands in simulated time (repeatable flights).
- :mod:`.follower`: a controller flying one trajectory (the paper's experiments).
- :mod:`.param_table`: every parameter of the flight stack, in one fixed order.

Pure. May import every other pure package of the autopilot; never ``autopilot.shell``.
"""
