"""The paper's experiments, flown in-process on the 6-DOF plant (``python -m sitl paper --out DIR``).

- :mod:`.flight`: one experiment flight (a trajectory, a controller, a parameter set, wind) through the
  in-process runner (:mod:`sitl.runner`) with :class:`autopilot.flight.follower.TrajectoryFollower`, recorded as arrays;
- :mod:`.metrics`: tracking and estimation figures of merit (RMS and maximum position error, steady altitude
  error, wind-estimate error and settling time);
- :mod:`.figures`: the paper-style PNG figures (matplotlib, Agg backend);
- :mod:`.paper`: the experiments of sections VI and VII and the one ``metrics.json``;
- :mod:`.sweep`: Monte-Carlo and parameter sweeps of these flights and of missions (``python -m sitl sweep``);
  its ``driver`` is a shell module (Dask distributed: processes and sockets).

May import: the standard library, numpy, matplotlib, the autopilot's pure modules and the rest of ``sitl``'s
pure modules (never the lockstep server or ``sitl.__main__``). Pure apart from writing the figures and
``metrics.json`` into the output directory.
"""
