"""The safety stage: link times from the shell, the fence and the battery into the failsafe machine."""

from __future__ import annotations

from dataclasses import replace

from autopilot.flight.failsafe import BatteryWarning, Condition, FailsafeAction
from autopilot.flight.modes import CommandReason, FlightMode
from autopilot.flight.param_table import make_param_store
from autopilot.flight.safety import LinkTimes, SafetyInputs, SafetyStage
from autopilot.mission.fence import FencePolygon, GeoFence
from autopilot.model.frames import DEFAULT_HOME, geodetic_from_ned

HOME = DEFAULT_HOME
FLYING = SafetyInputs(armed=True, in_air=True, mode=FlightMode.HOLD, home=HOME, pos_rel_home_ned_m=(0.0, 0.0, -5.0),
                      vel_ned_m_s=(0.0, 0.0, 0.0), battery_remaining=0.9)


def ll(n: float, e: float) -> tuple[float, float]:
    lat, lon, _ = geodetic_from_ned(HOME, (n, e, 0.0))
    return lat, lon


def stage(**params: float) -> SafetyStage:
    store = make_param_store()
    store.update(params)
    return SafetyStage(store)


def test_gcs_quiet_time_from_the_shell_triggers_the_configured_action() -> None:
    s = stage(COM_DL_LOSS_T=5.0, NAV_DLL_ACT=2.0, COM_FAIL_ACT_T=1.0)
    s.set_links(LinkTimes(gcs_quiet_s=1.0))
    assert s.step(0.0, FLYING).command is None
    s.set_links(LinkTimes(gcs_quiet_s=6.0))
    cmds = [s.step(0.01 * k, FLYING).command for k in range(1, 200)]
    assert [c for c in cmds if c is not None] == [FailsafeAction.HOLD, FailsafeAction.RTL]
    assert s.status().gcs_link_lost and s.status().cause is Condition.GCS_LINK


def test_fence_breach_holds_and_shows_in_the_status() -> None:
    s = stage(GF_PREDICT=0.0)
    s.geofence.set_fence(GeoFence((FencePolygon(True, (ll(50, -50), ll(50, 50), ll(-50, 50), ll(-50, -50))),)))
    assert s.step(0.0, FLYING).command is None
    out = s.step(0.004, replace(FLYING, pos_rel_home_ned_m=(50.5, 0.0, -5.0), vel_ned_m_s=(2.0, 0.0, 0.0)))
    assert out.command is FailsafeAction.HOLD
    st = s.status()
    assert st.fence.breach_status == 1 and st.fence.breach_count == 1 and st.fence.breach_time_ms == 4
    assert s.arming_refusal(HOME, (60.0, 0.0, 0.0)) is CommandReason.OUTSIDE_GEOFENCE
    assert s.arming_refusal(HOME, (0.0, 0.0, 0.0)) is CommandReason.NONE


def test_user_mode_change_takes_over() -> None:
    s = stage(GF_PREDICT=0.0, GF_ACTION=3.0)
    s.geofence.set_fence(GeoFence((FencePolygon(True, (ll(50, -50), ll(50, 50), ll(-50, 50), ll(-50, -50))),)))
    out = s.step(0.0, replace(FLYING, pos_rel_home_ned_m=(60.0, 0.0, -5.0)))
    assert out.command is FailsafeAction.HOLD and out.delayed_action is FailsafeAction.RTL
    s.user_mode(FlightMode.MISSION)
    out = s.step(0.01, replace(FLYING, pos_rel_home_ned_m=(60.0, 0.0, -5.0)))
    assert out.action is FailsafeAction.NONE
    assert all(s.step(0.01 * k, replace(FLYING, pos_rel_home_ned_m=(60.0, 0.0, -5.0))).command is None
               for k in range(2, 2000))


def test_battery_critical_refuses_arming() -> None:
    s = stage()
    s.step(0.0, replace(FLYING, armed=False, in_air=False, battery_remaining=0.06))
    assert s.status().battery_warning is BatteryWarning.CRITICAL
    assert s.arming_refusal(HOME, (0.0, 0.0, 0.0)) is CommandReason.BATTERY_CRITICAL
