"""The vehicle's parameter table: every module's PARAMS, in one fixed order (stable MAVLink indices).

Each module declares its parameters next to the code that uses them; this module only collects them:

- :mod:`autopilot.control` (nominal model NOM_*, controller gains FL_*, AD_*, GEO_*, wind estimators WE_*),
- :mod:`autopilot.control.mixer` (MOT_IDLE),
- :mod:`autopilot.guidance.planner` (speeds and accelerations MPC_*, trajectory type MIS_TRAJ_TYPE, RTL_RETURN_ALT),
- :mod:`autopilot.mission.sequencer` (NAV_ACC_RAD, NAV_MC_ALT_RAD, MIS_TAKEOFF_ALT),
- :mod:`autopilot.flight.core` (auto-disarm COM_DISARM_*, link-loss timeouts and actions COM_DL_LOSS_T, NAV_DLL_ACT,
  COM_OF_LOSS_T, COM_OBL_ACT, land detector LNDMC_*, WE_TYPE),
- :mod:`autopilot.flight.battery` (BAT_*),
- :mod:`autopilot.estimation.base` (EST_SOURCE), :mod:`autopilot.estimation.eskf_params` (EKF2_*),
- :mod:`autopilot.hil.failure_injection` (SYS_FAILURE_EN),
- :mod:`autopilot.model.vehicle_setup` (PX4's setup facts: SYS_AUTOSTART, CAL_ACC0_ID, CAL_GYRO0_ID, CAL_MAG0_ID,
  COM_RC_IN_MODE; fixed).
- :mod:`autopilot.flight.failsafe` (COM_FAIL_ACT_T, COM_LOW_BAT_ACT, BAT_*_THR, GF_*, COM_POS_FS_*, COM_SIMLNK_*),
- :mod:`autopilot.mission.fence` (RTL_TYPE),
- :mod:`autopilot.flight.battery` again (its testing parameters SIM_BAT_*).

New modules with parameters are added here, at the end (indices of existing parameters stay stable).
A name declared twice raises at import (:class:`autopilot.model.params.ParamStore` checks).
"""

from __future__ import annotations

from autopilot import control
from autopilot.control import mixer
from autopilot.estimation import base as estimation
from autopilot.estimation import eskf_params
from autopilot.flight import battery, core, failsafe
from autopilot.guidance import planner as guidance
from autopilot.hil import failure_injection
from autopilot.mission import fence, sequencer
from autopilot.model import vehicle_setup
from autopilot.model.params import ParamSpec, ParamStore

ALL_PARAMS: tuple[ParamSpec, ...] = (
    control.PARAMS + mixer.PARAMS + guidance.PARAMS + sequencer.PARAMS + core.PARAMS + battery.PARAMS
    + estimation.PARAMS + vehicle_setup.PARAMS + eskf_params.PARAMS + failure_injection.PARAMS
    + failsafe.PARAMS + fence.PARAMS + battery.SIM_PARAMS
)


def make_param_store() -> ParamStore:
    """A fresh store with every parameter at its default."""
    return ParamStore(ALL_PARAMS)


# Fail at import, not at first use, if two modules declare the same name.
make_param_store()
