"""Monte-Carlo and parameter sweeps of in-process flights: ``python -m sitl sweep SPEC.toml --out DIR``.

- :mod:`.spec`: the sweep spec (TOML): axes as a grid and/or random samples, trajectories, fixed parameters,
  metrics; parsing and validation with errors that name the key (pure);
- :mod:`.expand`: the spec turned into run configs (:class:`.expand.RunConfig`, one per run) and their stable
  run keys (a hash of everything the flight depends on) (pure);
- :mod:`.metrics`: a run's figures of merit from its per-frame arrays (pure numpy);
- :mod:`.run`: one run, an in-process flight that is a pure function of its config; failures and diverging
  flights become rows with their error (pure);
- :mod:`.results`: ``results.csv`` (one row per run, appended as runs finish, read back to resume);
- :mod:`.report`: the summary table (rich) and figures (matplotlib, Agg);
- :mod:`.driver`: the shell: runs the configs serially or on Dask distributed (a LocalCluster or an existing
  scheduler), streams the rows into ``results.csv`` with a progress bar.

May import: the standard library, numpy, matplotlib, rich, the autopilot's pure modules and ``sitl``'s pure
modules; only :mod:`.driver` imports Dask, clocks and processes (a shell module, as ``sitl.lockstep`` is).
"""
