"""The vehicle's setup, stated under PX4's parameter names: the airframe, the sensor calibrations, the stick input.

PX4 keeps what a person configures before the first flight in parameters, and QGroundControl's PX4 plugin
reads them as soon as the parameters are loaded, to decide whether the vehicle is set up
(``AutoPilotPlugins/PX4``: ``AirframeComponent::setupComplete`` reads ``SYS_AUTOSTART``,
``SensorsComponent`` ``CAL_GYRO0_ID``, ``CAL_ACC0_ID`` and ``CAL_MAG0_ID``, ``PX4RadioComponent``
``COM_RC_IN_MODE``). A missing one raises QGC's "Parameters are missing from firmware" popup
(``ParameterManager::getParameter`` -> ``QGCApplication::reportMissingParameter``), and a vehicle that is not
set up is sent to the setup pages ("One or more vehicle components require setup prior to flight").

In this simulated vehicle none of these is a choice: the airframe is the one of ``--airframe`` (a quadrotor
X), the simulated IMU and magnetometer need no calibration, and there is no RC receiver. So each parameter
here is fixed (min = max = its value: a PARAM_SET to another value is refused and the stored value echoed)
and says, with PX4's meaning, what is true:

- ``SYS_AUTOSTART`` 4001: PX4's airframe id of the generic quadrotor X (PX4 ``ROMFS/px4fmu_common/
  init.d/airframes/4001_quad_x``; PX4 SITL's ``gz_x500`` is 4001 too), non-zero: an airframe is selected;
- ``CAL_ACC0_ID``, ``CAL_GYRO0_ID`` 1310988, ``CAL_MAG0_ID`` 197388: the device ids of the accelerometer,
  gyro and magnetometer whose calibration is in use; PX4 SITL reports these ids for its simulated sensors
  (bus type SIMULATION), non-zero: calibrated;
- ``COM_RC_IN_MODE`` 1: PX4 "MAVLink joystick only" (no RC receiver). This vehicle has no manual mode, so
  MANUAL_CONTROL is accepted and ignored; the value also tells QGC not to ask for RC calibration.

Nothing reads these values; they set no behaviour. :mod:`autopilot.flight.param_table` lists them last.
"""

from __future__ import annotations

from autopilot.model.params import ParamSpec

AIRFRAME_ID_QUAD_X = 4001.0
SIM_IMU_DEVICE_ID = 1310988.0
SIM_MAG_DEVICE_ID = 197388.0
RC_IN_MODE_MAVLINK_ONLY = 1.0


def _fixed(name: str, value: float, unit: str, description: str) -> ParamSpec:
    return ParamSpec(name, value, value, value, unit, description + " (fixed)")


PARAMS: tuple[ParamSpec, ...] = (
    _fixed("SYS_AUTOSTART", AIRFRAME_ID_QUAD_X, "", "PX4 airframe id: 4001 generic quadrotor X"),
    _fixed("CAL_ACC0_ID", SIM_IMU_DEVICE_ID, "", "Device id of the calibrated accelerometer (simulated)"),
    _fixed("CAL_GYRO0_ID", SIM_IMU_DEVICE_ID, "", "Device id of the calibrated gyro (simulated)"),
    _fixed("CAL_MAG0_ID", SIM_MAG_DEVICE_ID, "", "Device id of the calibrated magnetometer (simulated)"),
    _fixed("COM_RC_IN_MODE", RC_IN_MODE_MAVLINK_ONLY, "",
           "Stick input source: 1 MAVLink only (no RC receiver; no manual mode uses it)"),
)
