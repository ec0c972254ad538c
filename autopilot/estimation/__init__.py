"""State estimation: the vehicle state the flight stack flies on.

- :mod:`.truth`: the state from the simulator's ground truth (``HIL_STATE_QUATERNION``), for the paper's
  truth-based experiments.

Pure. May import: the standard library, numpy, :mod:`autopilot.model`, :mod:`autopilot.hil`.
"""
