"""Guidance: what to fly, as trajectories within the vehicle's limits.

- :mod:`.trajectory`: the trajectory generators (the paper's helix, cubic and waypoint generator, minimum
  snap, corner-aware planning, holds and sequences).
- :mod:`.planner`: turns a navigation target (mission leg, climb, landing, return, hold, offboard) into a
  trajectory from the vehicle's current state.

Pure. May import: the standard library, numpy, scipy, :mod:`autopilot.model`, :mod:`autopilot.mission`
(its items and targets).
"""
