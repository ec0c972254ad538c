"""quadpilot's plant: ``python -m sitl``.

Pure: physics/ (dynamics: 6-DOF rigid body, motors, drag, ground contact, RK4; aero: ground effect, inflow,
flapping; wind: constant, Dryden, gusts; sensors: IMU, mag, baro, GPS; plant: all of it stepped per frame),
hil_frames (plant state to lockstep frames), scenario (the bare-plant demo), demo_figure (its landing
figure), aero_args (the --aero options), runner (the in-process runner that flies the autopilot core
through the same frames, without sockets), experiments/ (the paper's experiments; sweep/: Monte-Carlo and
parameter sweeps of in-process flights), framelog (the per-frame log file).
I/O shell: lockstep (the UDP lockstep server, pacing, stall reports), __main__, and
experiments/sweep/driver (runs a sweep serially or on Dask distributed: processes and sockets).

May import: the standard library, numpy, scipy, matplotlib (figures), rich (tables), pymavlink, dask.distributed
(the sweep driver only), and the autopilot's
pure modules (never ``autopilot.shell`` or ``autopilot.__main__``). Never imports groundstation.
"""

from autopilot import native as _native

_native.install()
