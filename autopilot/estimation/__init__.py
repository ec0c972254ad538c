"""State estimation: the vehicle state the flight stack flies on.

- :mod:`.base`: the :class:`~.base.Estimator` interface (``update(sensors, origin) -> VehicleState``,
  ``status``), :class:`~.base.EstimatorStatus`, the parameter EST_SOURCE (decoded once into
  :class:`~.base.EstimatorSource`), and :class:`~.base.TruthEstimator` (EST_SOURCE = 0: the simulator's ground
  truth through the wire's quantisation, the paper's truth-based experiments).
- :mod:`.eskf`: the error-state EKF (Sola) the vehicle flies on; :mod:`.eskf_state` (nominal state, IMU
  propagation), :mod:`.eskf_math` (covariance prediction, fusion, reset), :mod:`.eskf_aiding` (alignment, GPS,
  baro, heading, fake position, timeouts), :mod:`.eskf_status` (validity, accuracies, flags),
  :mod:`.eskf_params` (the EKF2_* parameters), :mod:`.gps_checks` (EKF2_REQ_* checks),
  :mod:`.reporting` (MAVLink field values of the estimator's health).

Estimators read the SI :class:`autopilot.hil.sensor_adapter.SensorFrame`, never wire units.

Pure. May import: the standard library, numpy, :mod:`autopilot.model`, :mod:`autopilot.hil`. Not
:mod:`autopilot.flight` or :mod:`autopilot.shell`.
"""
