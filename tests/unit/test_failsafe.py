"""The failsafe state machine with synthetic time (as PX4's failsafe_test.cpp drives update()).

Per condition: trigger, delay, action, texts, user takeover, clearing, no flapping.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import pytest

from autopilot.flight.failsafe import (
    BatteryWarning,
    Condition,
    FailsafeAction,
    FailsafeConfig,
    FailsafeInputs,
    FailsafeMachine,
    FailsafeOutput,
)
from autopilot.flight.modes import FlightMode, MavSeverity
from autopilot.flight.param_table import make_param_store
from autopilot.mission.fence import Breach

DT = 0.01  # a 100 Hz commander
FLYING = FailsafeInputs(armed=True, in_air=True, mode=FlightMode.MISSION, user_mode=FlightMode.MISSION,
                        gcs_quiet_s=0.5, battery_remaining=0.9)
CFG = FailsafeConfig(delay_s=5.0, gcs_loss_s=5.0, gcs_action=FailsafeAction.RTL)


class Flight:
    """Drives a machine at DT with inputs from a function of time; records every output."""

    def __init__(self, config: FailsafeConfig = CFG, dt_s: float = DT) -> None:
        self.fs = FailsafeMachine(config)
        self.dt_s = dt_s
        self.t = 0.0
        self.outputs: list[tuple[float, FailsafeOutput]] = []

    def run(self, until_s: float, inputs: Callable[[float], FailsafeInputs]) -> FailsafeOutput:
        out = None
        while self.t < until_s - 1e-9:
            self.t = round(self.t + self.dt_s, 6)
            out = self.fs.update(inputs(self.t), self.t)
            self.outputs.append((self.t, out))
        assert out is not None
        return out

    def commands(self) -> list[tuple[float, FailsafeAction]]:
        return [(t, o.command) for t, o in self.outputs if o.command is not None]

    def texts(self) -> list[str]:
        return [e.text for _, o in self.outputs for e in o.events]

    def heartbeats(self) -> int:
        return sum(o.heartbeat_now for _, o in self.outputs)


def gcs_quiet_after(t_stop: float, base: FailsafeInputs = FLYING) -> Callable[[float], FailsafeInputs]:
    """Heartbeats every second until t_stop, then silence."""
    return lambda t: replace(base, gcs_quiet_s=(t % 1.0) if t < t_stop else t - t_stop)


# ---- GCS link loss -----------------------------------------------------------------------------
def test_gcs_loss_holds_then_returns_after_the_delay() -> None:
    f = Flight()
    f.run(30.0, gcs_quiet_after(10.0))
    cmds = f.commands()
    assert [a for _, a in cmds] == [FailsafeAction.HOLD, FailsafeAction.RTL]
    assert cmds[0][0] == pytest.approx(15.0, abs=2 * DT)           # quiet > COM_DL_LOSS_T
    assert cmds[1][0] - cmds[0][0] == pytest.approx(5.0, abs=2 * DT)  # + COM_FAIL_ACT_T
    texts = f.texts()
    assert texts.count("Connection to ground station lost") == 1
    assert "Failsafe: GCS link lost: Hold 5 s, then RTL" in texts
    assert "Failsafe: GCS link lost: switching to RTL" in texts
    assert f.heartbeats() == 2


def test_gcs_regained_after_the_action_keeps_the_mode_and_says_so_once() -> None:
    f = Flight()
    f.run(30.0, gcs_quiet_after(10.0))
    out = f.run(60.0, lambda t: replace(FLYING, gcs_quiet_s=t % 1.0))
    assert f.texts().count("GCS connection regained") == 1
    assert out.action is FailsafeAction.RTL and not out.resume_user_mode
    assert [a for _, a in f.commands()] == [FailsafeAction.HOLD, FailsafeAction.RTL]


def test_gcs_regained_during_the_delay_drops_the_action_and_resumes() -> None:
    f = Flight()
    f.run(17.0, gcs_quiet_after(10.0))     # lost at 15 s, in the delayed Hold
    out = f.run(17.0 + DT, lambda t: replace(FLYING, gcs_quiet_s=0.0))
    assert out.resume_user_mode and out.action is FailsafeAction.NONE and out.heartbeat_now
    f.run(40.0, lambda t: replace(FLYING, gcs_quiet_s=t % 1.0))
    assert [a for _, a in f.commands()] == [FailsafeAction.HOLD]


def test_gcs_loss_while_disarmed_is_said_but_not_acted_on() -> None:
    f = Flight()
    on_ground = replace(FLYING, armed=False, in_air=False, mode=FlightMode.READY, user_mode=FlightMode.READY)
    f.run(40.0, gcs_quiet_after(10.0, on_ground))
    assert f.commands() == []
    assert f.texts() == ["Connection to ground station lost"]


def test_gcs_never_heard_is_not_a_loss() -> None:
    f = Flight()
    f.run(60.0, lambda t: replace(FLYING, gcs_quiet_s=None))
    assert f.commands() == [] and f.texts() == []


def test_gcs_action_none_only_warns() -> None:
    f = Flight(replace(CFG, gcs_action=FailsafeAction.NONE))
    f.run(40.0, gcs_quiet_after(10.0))
    assert f.commands() == []
    assert f.texts() == ["Connection to ground station lost"]


def test_gcs_loss_armed_on_the_ground_disarms() -> None:
    f = Flight()
    landed = replace(FLYING, in_air=False, mode=FlightMode.READY, user_mode=FlightMode.READY)
    f.run(20.0, gcs_quiet_after(10.0, landed))
    assert f.commands() == [(pytest.approx(15.0, abs=2 * DT), FailsafeAction.DISARM)]


def test_gcs_loss_from_params() -> None:
    store = make_param_store()
    store.update({"COM_DL_LOSS_T": 5.0, "NAV_DLL_ACT": 3.0, "COM_FAIL_ACT_T": 2.0})
    f = Flight(FailsafeConfig.from_params(store))
    f.run(30.0, gcs_quiet_after(10.0))
    cmds = f.commands()
    assert [a for _, a in cmds] == [FailsafeAction.HOLD, FailsafeAction.LAND]
    assert cmds[1][0] - cmds[0][0] == pytest.approx(2.0, abs=2 * DT)


# ---- user takeover -----------------------------------------------------------------------------
def test_user_mode_change_during_the_delay_takes_over_while_the_condition_persists() -> None:
    f = Flight()
    f.run(17.0, gcs_quiet_after(10.0))
    takeover = f.run(17.0 + DT, lambda t: replace(gcs_quiet_after(10.0)(t), user_mode=FlightMode.HOLD,
                                                      mode=FlightMode.HOLD, user_mode_change=True))
    assert takeover.action is FailsafeAction.NONE and not takeover.resume_user_mode
    assert "Failsafe: GCS link lost: user took over" in f.texts()
    f.run(120.0, lambda t: replace(gcs_quiet_after(10.0)(t), user_mode=FlightMode.HOLD, mode=FlightMode.HOLD))
    assert [a for _, a in f.commands()] == [FailsafeAction.HOLD]


def test_user_mode_change_during_rtl_takes_over() -> None:
    f = Flight()
    f.run(25.0, gcs_quiet_after(10.0))
    f.run(25.0 + DT, lambda t: replace(gcs_quiet_after(10.0)(t), user_mode=FlightMode.MISSION,
                                        user_mode_change=True))
    out = f.run(100.0, gcs_quiet_after(10.0))
    assert out.action is FailsafeAction.NONE
    assert [a for _, a in f.commands()] == [FailsafeAction.HOLD, FailsafeAction.RTL]


def test_a_new_condition_after_a_takeover_acts_again() -> None:
    f = Flight(replace(CFG, battery_emergency_action=FailsafeAction.LAND))
    f.run(17.0, gcs_quiet_after(10.0))
    f.run(17.0 + DT, lambda t: replace(gcs_quiet_after(10.0)(t), user_mode_change=True))
    f.run(30.0, gcs_quiet_after(10.0))
    f.run(40.0, lambda t: replace(gcs_quiet_after(10.0)(t), battery_remaining=0.04))
    assert [a for _, a in f.commands()][-2:] == [FailsafeAction.HOLD, FailsafeAction.LAND]


def test_disarm_is_not_cancelled_by_a_mode_change() -> None:
    f = Flight(replace(CFG, fence_action=FailsafeAction.DISARM))
    breach = replace(FLYING, fence_breach=Breach.BOUNDARY)
    f.run(1.0, lambda t: breach)
    out = f.run(1.0 + DT, lambda t: replace(breach, user_mode_change=True))
    assert out.action is FailsafeAction.DISARM
    assert f.commands() == [(pytest.approx(DT), FailsafeAction.DISARM)]


# ---- the delay: toggling cannot postpone or flap ------------------------------------------------
def test_a_toggling_condition_cannot_postpone_the_action() -> None:
    # GIVEN a geofence breach that comes for 2 s and goes for 1 s, over and over, with GF_ACTION RTL
    f = Flight(replace(CFG, fence_action=FailsafeAction.RTL))

    def toggling(t: float) -> FailsafeInputs:
        return replace(FLYING, fence_breach=Breach.BOUNDARY if t % 3.0 < 2.0 else Breach.NONE)

    f.run(60.0, toggling)
    # THEN the delay refills at a quarter of its speed: 2 s used and 0.25 s back per cycle -> RTL in cycle 3
    rtl = [t for t, a in f.commands() if a is FailsafeAction.RTL]
    assert len(rtl) == 1 and rtl[0] < 9.0
    # and once taken, the action stays (the entry stays until a mode change): no flapping
    assert f.outputs[-1][1].action is FailsafeAction.RTL
    after = [a for t, a in f.commands() if t > rtl[0]]
    assert after == []


def test_the_delay_refills_slowly_after_a_cleared_condition() -> None:
    f = Flight(replace(CFG, fence_action=FailsafeAction.RTL))
    f.run(4.0, lambda t: replace(FLYING, fence_breach=Breach.BOUNDARY))   # 4 of 5 s used
    f.run(8.0, lambda t: FLYING)                                               # 4 s clear: +1 s
    out = f.run(8.0 + DT, lambda t: replace(FLYING, fence_breach=Breach.BOUNDARY))
    assert out.delay_left_s == pytest.approx(2.0, abs=0.05)


def test_zero_delay_acts_at_once() -> None:
    f = Flight(replace(CFG, delay_s=0.0))
    f.run(20.0, gcs_quiet_after(10.0))
    assert [a for _, a in f.commands()] == [FailsafeAction.RTL]


# ---- battery -----------------------------------------------------------------------------------
def draining(t: float, per_s: float = 0.01) -> FailsafeInputs:
    """``per_s`` of charge per second from 30 %."""
    return replace(FLYING, battery_remaining=max(0.0, 0.30 - per_s * t))


def test_battery_low_warns_critical_returns_emergency_lands() -> None:
    # GIVEN COM_LOW_BAT_ACT 3 and 0.2 %/s: LOW at 75 s, CRITICAL at 115 s, EMERGENCY at 125 s
    f = Flight(FailsafeConfig.from_params(make_param_store()))
    f.run(140.0, lambda t: draining(t, 0.002))
    cmds = f.commands()
    assert [a for _, a in cmds] == [FailsafeAction.HOLD, FailsafeAction.RTL, FailsafeAction.LAND]
    assert cmds[0][0] == pytest.approx(115.0, abs=0.05)
    assert cmds[1][0] == pytest.approx(120.0, abs=0.05)    # after COM_FAIL_ACT_T
    assert cmds[2][0] == pytest.approx(125.0, abs=0.05)    # an escalation is not delayed again
    texts = f.texts()
    assert texts[0] == "Low battery level, return advised"
    assert "Critical battery level, land now" in texts
    assert "Emergency battery level, land immediately" in texts
    levels = [o.battery_warning for _, o in f.outputs]
    assert levels[0] is BatteryWarning.OK and levels[-1] is BatteryWarning.EMERGENCY
    first_low = next(t for t, o in f.outputs if o.battery_warning is BatteryWarning.LOW)
    assert first_low == pytest.approx(75.0, abs=0.05)


def test_battery_emergency_during_the_delay_continues_the_delay_then_lands() -> None:
    f = Flight(FailsafeConfig.from_params(make_param_store()))
    f.run(40.0, draining)        # critical at 23 s, emergency at 25 s
    cmds = f.commands()
    assert [a for _, a in cmds] == [FailsafeAction.HOLD, FailsafeAction.LAND]
    assert cmds[1][0] == pytest.approx(28.0, abs=0.05)
    assert "Failsafe: Battery emergency: Hold 3 s, then Land" in f.texts()


def test_battery_level_only_rises_while_armed() -> None:
    f = Flight(replace(CFG, battery_critical_action=FailsafeAction.WARN))
    f.run(24.0, draining)                               # critical (6 %)
    out = f.run(40.0, lambda t: replace(FLYING, battery_remaining=0.9))
    assert out.battery_warning is BatteryWarning.CRITICAL
    out = f.run(41.0, lambda t: replace(FLYING, armed=False, in_air=False, battery_remaining=0.9))
    assert out.battery_warning is BatteryWarning.OK
    assert f.commands() == []


def test_battery_warn_only() -> None:
    store = make_param_store()
    store.set("COM_LOW_BAT_ACT", 0.0)
    f = Flight(FailsafeConfig.from_params(store))
    f.run(35.0, draining)
    assert f.commands() == []
    assert len([t for t in f.texts() if "battery level" in t]) == 3


def test_battery_critical_land() -> None:
    store = make_param_store()
    store.set("COM_LOW_BAT_ACT", 2.0)
    f = Flight(FailsafeConfig.from_params(store))
    f.run(30.0, lambda t: draining(t, 0.01))
    assert [a for _, a in f.commands()] == [FailsafeAction.HOLD, FailsafeAction.LAND]


# ---- geofence ----------------------------------------------------------------------------------
def test_geofence_hold_at_once_with_the_breach_named_then_cleared() -> None:
    f = Flight()
    breach = replace(FLYING, fence_breach=Breach.BOUNDARY, fence_text="outside the inclusion polygon")
    f.run(1.0, lambda t: breach)
    f.run(2.0, lambda t: FLYING)
    assert f.commands() == [(pytest.approx(DT), FailsafeAction.HOLD)]
    texts = f.texts()
    assert texts[0] == "Geofence: outside the inclusion polygon"
    assert "Failsafe: Geofence breach: switching to Hold" in texts
    assert "Geofence breach: cleared" in texts
    sev = [e.severity for _, o in f.outputs for e in o.events if e.text.startswith("Geofence:")]
    assert sev == [MavSeverity.CRITICAL]


def test_geofence_action_rtl_is_delayed_and_warn_does_nothing() -> None:
    f = Flight(replace(CFG, fence_action=FailsafeAction.RTL))
    f.run(10.0, lambda t: replace(FLYING, fence_breach=Breach.MAX_ALT))
    assert [a for _, a in f.commands()] == [FailsafeAction.HOLD, FailsafeAction.RTL]
    f = Flight(replace(CFG, fence_action=FailsafeAction.WARN))
    out = f.run(10.0, lambda t: replace(FLYING, fence_breach=Breach.MAX_ALT))
    assert f.commands() == [] and out.action is FailsafeAction.WARN and out.active == (Condition.GEOFENCE,)


# ---- position loss -----------------------------------------------------------------------------
def test_position_loss_with_hysteresis_lands() -> None:
    f = Flight(replace(CFG, pos_eph_m=5.0, pos_action=FailsafeAction.LAND))
    f.run(5.0, lambda t: replace(FLYING, pos_horiz_accuracy_m=10.0))       # worse than 5 m, not 2.5x: valid
    assert f.commands() == []
    f.run(9.0, lambda t: replace(FLYING, pos_horiz_accuracy_m=13.0))       # beyond 12.5 m: lost at 5 s
    f.run(12.0, lambda t: replace(FLYING, pos_horiz_accuracy_m=8.0))       # not yet below 5 m: still lost
    f.run(15.0, lambda t: replace(FLYING, pos_horiz_accuracy_m=2.0))       # regained
    cmds = f.commands()
    # no Hold delay without a position to hold: Land at once when it is lost (at 5 s), as PX4 descends
    assert [a for _, a in cmds] == [FailsafeAction.LAND]
    assert cmds[0][0] == pytest.approx(5.0, abs=0.05)
    assert f.texts().count("Position estimate lost") == 1
    assert f.texts().count("Position estimate regained") == 1


def test_position_invalid_flag() -> None:
    f = Flight(replace(CFG, pos_action=FailsafeAction.WARN))
    out = f.run(1.0, lambda t: replace(FLYING, pos_horiz_valid=False))
    assert out.action is FailsafeAction.WARN and f.commands() == []


# ---- simulator link and offboard ---------------------------------------------------------------
def test_stalled_sim_link_holds() -> None:
    f = Flight()
    f.run(2.0, lambda t: FLYING)
    f.run(2.0 + DT, lambda t: replace(FLYING, sim_quiet_s=3.0))
    out = f.run(5.0, lambda t: FLYING)
    assert f.commands() == [(pytest.approx(2.0 + DT), FailsafeAction.HOLD)]
    assert "Simulator link stalled for 3.0 s" in f.texts() and "Simulator link resumed" in f.texts()
    assert out.action is FailsafeAction.HOLD   # taken: stays until the user changes mode


def test_offboard_loss_only_in_offboard() -> None:
    offboard = replace(FLYING, mode=FlightMode.OFFBOARD, user_mode=FlightMode.OFFBOARD)
    f = Flight(replace(CFG, offboard_action=FailsafeAction.RTL))
    f.run(2.0, lambda t: offboard)
    f.run(10.0, lambda t: replace(offboard, offboard_lost=True,
                                  mode=FlightMode.OFFBOARD if t < 2.02 else FlightMode.HOLD))
    cmds = f.commands()
    assert [a for _, a in cmds] == [FailsafeAction.HOLD, FailsafeAction.RTL]
    assert cmds[0][0] == pytest.approx(2.0, abs=2 * DT)
    f = Flight()
    f.run(10.0, lambda t: replace(FLYING, offboard_lost=True))
    assert f.commands() == []


# ---- arbitration -------------------------------------------------------------------------------
def test_the_most_severe_action_wins() -> None:
    f = Flight(replace(CFG, gcs_action=FailsafeAction.HOLD, fence_action=FailsafeAction.LAND))
    f.run(20.0, gcs_quiet_after(10.0))
    out = f.run(30.0, lambda t: replace(gcs_quiet_after(10.0)(t), fence_breach=Breach.BOUNDARY))
    assert out.cause is Condition.GEOFENCE and out.action is FailsafeAction.LAND
    assert set(out.active) == {Condition.GCS_LINK, Condition.GEOFENCE}


def test_disarming_clears_everything() -> None:
    f = Flight()
    f.run(25.0, gcs_quiet_after(10.0))
    out = f.run(26.0, lambda t: replace(gcs_quiet_after(10.0)(t), armed=False, in_air=False))
    assert out.action is FailsafeAction.NONE and out.delay_left_s == 0.0


def test_no_flapping_over_600_s_with_a_steady_link_and_battery() -> None:
    f = Flight(dt_s=0.05)
    f.run(600.0, lambda t: replace(FLYING, gcs_quiet_s=(t % 1.0), battery_remaining=0.9 - 0.001 * t))
    assert f.commands() == [] and f.heartbeats() == 0
    assert f.texts() == []


def test_the_hot_path_gives_what_the_full_update_gives() -> None:
    # GIVEN seeded random flights where conditions come and go, and a twin machine that never takes the hot path
    import numpy as np

    rng = np.random.default_rng(7)
    fast, full = FailsafeMachine(CFG), FailsafeMachine(CFG)
    t = 0.0
    hot = 0
    inp = FLYING
    for _ in range(20_000):
        t += DT
        if rng.random() < 0.01:   # piecewise-constant inputs: conditions last about a second
            inp = replace(FLYING, gcs_quiet_s=float(rng.choice([0.5, 0.5, 0.5, 6.0])),
                          battery_remaining=float(rng.choice([0.9, 0.9, 0.9, 0.1])),
                          fence_breach=Breach.BOUNDARY if rng.random() < 0.2 else Breach.NONE,
                          user_mode_change=bool(rng.random() < 0.2), armed=bool(rng.random() < 0.9))
        full._idle = None
        hot += fast._idle is not None and fast._nothing_to_do(inp)
        a, b = fast.update(inp, t), full.update(inp, t)
        assert (a.action, a.command, a.events, a.battery_warning, a.active) == \
            (b.action, b.command, b.events, b.battery_warning, b.active)
    assert hot > 1000   # the hot path was taken
