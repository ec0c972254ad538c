"""The mission sequencer with a fake position feed: what is current, when it is reached, what to fly next."""

from __future__ import annotations

import math

import pytest

from autopilot.mission.items import MavCmd, MavFrame, MissionItem, MissionState, deg_to_e7
from autopilot.mission.sequencer import (
    Climb,
    FlyLeg,
    HoldHere,
    Land,
    MissionItemReached,
    MissionSequencer,
    ReturnHome,
    SequencerConfig,
    SequencerEvent,
    SpeedChange,
    SpeedKind,
)
from autopilot.model.frames import DEFAULT_HOME, GeoPoint, Vec3, geodetic_from_ned

HOME = DEFAULT_HOME
ORIGIN = DEFAULT_HOME
CONFIG = SequencerConfig(acc_radius_m=1.0, alt_radius_m=0.5, takeoff_alt_m=2.5)


def wp(seq: int, north: float, east: float, alt_rel: float, hold_s: float = 0.0,
       command: int = MavCmd.NAV_WAYPOINT, radius: float = math.nan) -> MissionItem:
    lat, lon, _ = geodetic_from_ned(HOME, (north, east, 0.0))
    return MissionItem(seq=seq, frame=MavFrame.GLOBAL_RELATIVE_ALT_INT, command=command, param1=hold_s,
                       param2=radius, x=deg_to_e7(lat), y=deg_to_e7(lon), z=alt_rel)


def home_item(seq: int = 0) -> MissionItem:
    """MAVProxy's WPL line 0: home, frame 0, AMSL."""
    return MissionItem(seq=seq, frame=MavFrame.GLOBAL, command=MavCmd.NAV_WAYPOINT, param1=0.0,
                       x=deg_to_e7(HOME.lat_deg), y=deg_to_e7(HOME.lon_deg), z=HOME.alt_m)


def cmd(seq: int, command: int, p1: float = math.nan, p2: float = math.nan) -> MissionItem:
    return MissionItem(seq=seq, frame=MavFrame.MISSION, command=command, param1=p1, param2=p2)


def ned(north: float, east: float, alt_rel: float) -> Vec3:
    return (north, east, -alt_rel)


class Feed:
    """Drives a sequencer with positions at increasing times; collects events."""

    def __init__(self, items: list[MissionItem], home: GeoPoint = HOME) -> None:
        self.seq = MissionSequencer(items, CONFIG)
        self.home = home
        self.t = 0.0
        self.events: list[SequencerEvent] = []

    def at(self, pos: Vec3, on_ground: bool = False, dt: float = 0.1, flown: bool = False) -> list[SequencerEvent]:
        self.t += dt
        ev = self.seq.update(self.t, pos, on_ground, ORIGIN, self.home, flown)
        self.events += ev
        return ev

    def reached(self) -> list[int]:
        return [e.seq for e in self.events if isinstance(e, MissionItemReached)]


def test_empty_and_not_started_missions_do_nothing() -> None:
    s = MissionSequencer((), CONFIG)
    assert s.state is MissionState.NO_MISSION
    assert not s.start()
    s.set_items([wp(0, 5, 0, 3)])
    assert s.state is MissionState.NOT_STARTED
    assert s.update(1.0, ned(5, 0, 3), False, ORIGIN, HOME) == []  # not started: nothing reached
    assert s.target is None


def test_items_must_be_numbered_in_order() -> None:
    with pytest.raises(ValueError, match="seq"):
        MissionSequencer([wp(1, 0, 0, 3)], CONFIG)


def test_home_item_reached_at_once_on_the_ground_then_climb_first() -> None:
    # GIVEN MAVProxy's upload: home as item 0, then waypoints at 3 m
    f = Feed([home_item(0), wp(1, 10, 0, 3), wp(2, 10, 10, 3)])
    assert f.seq.start()
    # WHEN the mission starts with the vehicle on the ground at home
    ev = f.at(ned(0, 0, 0), on_ground=True)
    # THEN item 0 is reached at once, and the vehicle climbs vertically to item 1's altitude first
    assert MissionItemReached(0) in ev
    assert f.seq.current_seq == 1
    target = f.seq.target
    assert isinstance(target, Climb)
    assert target.down_m == pytest.approx(-3.0, abs=1e-3)
    # still climbing: the same target
    f.at(ned(0, 0, 1.5))
    assert f.seq.target is target
    # at the altitude: the leg through both waypoints, as one target
    f.at(ned(0, 0, 2.8))
    leg = f.seq.target
    assert isinstance(leg, FlyLeg)
    assert [w.seq for w in leg.waypoints] == [1, 2]
    assert leg.waypoints[1].pos_ned_m == pytest.approx((10.0, 10.0, -3.0), abs=0.02)


def test_climb_first_goes_at_least_to_the_takeoff_altitude() -> None:
    f = Feed([wp(0, 10, 0, 1.0)])
    f.seq.start()
    f.at(ned(0, 0, 0), on_ground=True)
    target = f.seq.target
    assert isinstance(target, Climb) and target.down_m == pytest.approx(-CONFIG.takeoff_alt_m)


def test_fly_through_waypoints_advance_within_one_leg_and_stop_at_a_hold() -> None:
    f = Feed([wp(0, 5, 0, 3), wp(1, 5, 5, 3), wp(2, 0, 5, 3, hold_s=2.0), wp(3, 0, 0, 3)])
    f.seq.start()
    f.at(ned(0, 0, 3))
    leg = f.seq.target
    assert isinstance(leg, FlyLeg) and [w.seq for w in leg.waypoints] == [0, 1, 2]
    f.at(ned(4.5, 0.2, 3))  # within 1 m of item 0
    assert f.reached() == [0] and f.seq.current_seq == 1
    assert f.seq.target is leg  # no replanning inside a leg
    f.at(ned(5, 4.6, 3.2))
    assert f.reached() == [0, 1]
    f.at(ned(0.3, 5, 3))  # at the hold waypoint: reached on arrival, still current while holding
    assert f.reached() == [0, 1, 2]
    assert f.seq.current_seq == 2
    f.at(ned(0.1, 5, 3), dt=1.0)
    assert f.seq.current_seq == 2 and f.seq.target is leg  # 1.1 s of the 2 s hold
    f.at(ned(0.0, 5, 3), dt=1.0)  # hold over: the next leg
    assert f.seq.current_seq == 3
    leg2 = f.seq.target
    assert isinstance(leg2, FlyLeg) and [w.seq for w in leg2.waypoints] == [3]
    f.at(ned(0, 0.5, 3))
    assert f.reached() == [0, 1, 2, 3]
    assert f.seq.state is MissionState.COMPLETE
    assert f.seq.current_seq == 3


def test_acceptance_radius_from_param2_and_vertical_radius() -> None:
    f = Feed([wp(0, 10, 0, 3, radius=0.5), wp(1, 20, 0, 3)])
    f.seq.start()
    f.at(ned(0, 0, 3))
    f.at(ned(9.8, 0.6, 3))  # 0.63 m away, radius 0.5, and not past the plane: not reached
    assert f.reached() == []
    f.at(ned(9.7, 0.0, 3.6))  # horizontally close, 0.6 m too high (NAV_MC_ALT_RAD 0.5)
    assert f.reached() == []
    f.at(ned(9.7, 0.0, 3.3))
    assert f.reached() == [0]


def test_a_fly_through_waypoint_passed_beside_it_counts_as_reached() -> None:
    f = Feed([wp(0, 10, 0, 3), wp(1, 20, 0, 3)])
    f.seq.start()
    f.at(ned(0, 0, 3))
    f.at(ned(9.0, 1.5, 3))  # 1.5 m beside (radius 1), before the plane
    assert f.reached() == []
    f.at(ned(10.2, 1.5, 3))  # crossed the plane through item 0, within 3 radii
    assert f.reached() == [0]
    f.at(ned(30, 10, 3))  # far beyond the last item: a stop needs the radius
    assert f.reached() == [0]


def test_a_leg_flown_to_its_end_reaches_every_waypoint_of_it() -> None:
    # a loop that ends where it starts: being at the last waypoint proves nothing until the leg was flown
    f = Feed([wp(0, 10, 0, 3), wp(1, 10, 10, 3), wp(2, 0, 0, 3)])
    f.seq.start()
    f.at(ned(0, 0, 3))
    f.at(ned(0, 0, 3))
    assert f.reached() == []
    f.at(ned(6, 6, 3))  # far inside the loop (a large tracking error): no waypoint within reach
    assert f.reached() == []
    f.at(ned(0.2, 0, 3), flown=True)  # guidance says the leg is over, the vehicle is at its end
    assert f.reached() == [0, 1, 2]
    assert f.seq.state is MissionState.COMPLETE


def test_loiter_time_holds_at_the_position() -> None:
    f = Feed([wp(0, 5, 0, 3, hold_s=3.0, command=MavCmd.NAV_LOITER_TIME), wp(1, 0, 0, 3)])
    f.seq.start()
    f.at(ned(0, 0, 3))
    leg = f.seq.target
    assert isinstance(leg, FlyLeg) and [w.seq for w in leg.waypoints] == [0]
    f.at(ned(5, 0, 3))
    assert f.reached() == [0]
    f.at(ned(5, 0, 3), dt=2.9)
    assert f.seq.current_seq == 0
    f.at(ned(5, 0, 3), dt=0.2)
    assert f.seq.current_seq == 1


def test_delay_holds_here_and_is_reached_when_over() -> None:
    f = Feed([wp(0, 5, 0, 3), cmd(1, MavCmd.NAV_DELAY, p1=2.0), wp(2, 0, 0, 3)])
    f.seq.start()
    f.at(ned(0, 0, 3))
    leg = f.seq.target
    assert isinstance(leg, FlyLeg) and [w.seq for w in leg.waypoints] == [0]  # the leg stops before the delay
    f.at(ned(5, 0, 3))
    assert f.reached() == [0] and f.seq.current_seq == 1
    hold = f.seq.target
    assert isinstance(hold, HoldHere) and hold.seq == 1
    f.at(ned(5, 0, 3), dt=1.5)
    assert f.reached() == [0]
    f.at(ned(5, 0, 3), dt=0.6)
    assert f.reached() == [0, 1] and f.seq.current_seq == 2


def test_delay_at_the_start_holds_here() -> None:
    f = Feed([cmd(0, MavCmd.NAV_DELAY, p1=1.0), wp(1, 5, 0, 3)])
    f.seq.start()
    f.at(ned(0, 0, 3))
    assert isinstance(f.seq.target, HoldHere)


def test_change_speed_replans_the_rest_of_the_leg() -> None:
    f = Feed([wp(0, 5, 0, 3), cmd(1, MavCmd.DO_CHANGE_SPEED, p1=1.0, p2=4.5), wp(2, 10, 0, 3), wp(3, 15, 0, 3),
              cmd(4, MavCmd.DO_CHANGE_SPEED, p1=2.0, p2=-1.0), wp(5, 20, 0, 3)])
    f.seq.start()
    f.at(ned(0, 0, 3))
    leg = f.seq.target
    assert isinstance(leg, FlyLeg) and [w.seq for w in leg.waypoints] == [0, 2, 3, 5]  # speed items fly through
    ev = f.at(ned(5, 0, 3))
    assert SpeedChange(1, SpeedKind.HORIZONTAL, 4.5) in ev
    assert f.reached() == [0, 1]
    leg2 = f.seq.target
    assert isinstance(leg2, FlyLeg) and leg2.target_id != leg.target_id
    assert [w.seq for w in leg2.waypoints] == [2, 3, 5]
    f.at(ned(10, 0, 3))
    ev = f.at(ned(15, 0, 3))  # -1: unchanged, no replanning
    assert not any(isinstance(e, SpeedChange) for e in ev)
    assert f.reached() == [0, 1, 2, 3, 4]
    assert f.seq.target is leg2


def test_rtl_item_ends_the_flight_on_touchdown() -> None:
    f = Feed([wp(0, 5, 0, 3), cmd(1, MavCmd.NAV_RETURN_TO_LAUNCH), wp(2, 9, 9, 3)])
    f.seq.start()
    f.at(ned(0, 0, 3))
    f.at(ned(5, 0, 3))
    assert isinstance(f.seq.target, ReturnHome)
    f.at(ned(2, 0, 5))
    f.at(ned(0, 0, 1))
    assert f.reached() == [0]
    f.at(ned(0, 0, 0), on_ground=True)
    assert f.reached() == [0, 1]
    assert f.seq.state is MissionState.COMPLETE  # item 2 is never flown
    assert f.seq.current_seq == 1


def test_land_here_and_land_at_a_position_after_a_leg() -> None:
    f = Feed([wp(0, 5, 0, 3), wp(1, 5, 5, 3), wp(2, 8, 8, 0, command=MavCmd.NAV_LAND)])
    f.seq.start()
    f.at(ned(0, 0, 3))
    leg = f.seq.target
    assert isinstance(leg, FlyLeg) and [w.seq for w in leg.waypoints] == [0, 1, 2]
    f.at(ned(5, 0, 3))
    f.at(ned(5, 5, 3))
    assert f.seq.current_seq == 2 and f.seq.target is leg
    f.at(ned(8, 8, 0.4))  # over the land position: now descend
    land = f.seq.target
    assert isinstance(land, Land) and land.pos_ned_m == pytest.approx((8, 8, 0), abs=0.02)
    f.at(ned(8, 8, 0), on_ground=True)
    assert f.reached() == [0, 1, 2] and f.seq.state is MissionState.COMPLETE

    here = MissionItem(seq=0, frame=MavFrame.GLOBAL_RELATIVE_ALT_INT, command=MavCmd.NAV_LAND, x=0, y=0, z=0.0)
    g = Feed([here])
    g.seq.start()
    g.at(ned(3, 3, 4))
    land_here = g.seq.target
    assert isinstance(land_here, Land) and land_here.pos_ned_m is None


def test_takeoff_item_climbs_here_and_is_reached_at_altitude() -> None:
    takeoff = MissionItem(seq=0, frame=MavFrame.GLOBAL_RELATIVE_ALT_INT, command=MavCmd.NAV_TAKEOFF, x=0, y=0,
                          z=4.0)
    f = Feed([takeoff, wp(1, 5, 0, 4)])
    f.seq.start()
    f.at(ned(0, 0, 0), on_ground=True)
    climb = f.seq.target
    assert isinstance(climb, Climb) and climb.seq == 0 and climb.down_m == pytest.approx(-4.0)
    f.at(ned(0, 0, 3.0))
    assert f.reached() == []
    f.at(ned(0, 0, 3.6))
    assert f.reached() == [0]
    assert isinstance(f.seq.target, FlyLeg)


def test_amsl_and_relative_frames_use_home_altitude() -> None:
    high_home = GeoPoint(HOME.lat_deg, HOME.lon_deg, HOME.alt_m + 10.0)  # home 10 m above the origin
    amsl = MissionItem(seq=0, frame=MavFrame.GLOBAL_INT, command=MavCmd.NAV_WAYPOINT, param1=0.0,
                       x=deg_to_e7(HOME.lat_deg), y=deg_to_e7(HOME.lon_deg), z=HOME.alt_m + 13.0)
    rel = wp(1, 0, 0, 3.0)
    f = Feed([amsl, rel], home=high_home)
    f.seq.start()
    f.at(ned(0, 0, 0))
    assert f.seq.item_pos_ned(0) == pytest.approx((0, 0, -13.0), abs=1e-6)
    assert f.seq.item_pos_ned(1) == pytest.approx((0, 0, -13.0), abs=1e-3)


def test_pause_resume_set_current_and_restart_after_complete() -> None:
    f = Feed([wp(0, 5, 0, 3), wp(1, 10, 0, 3), wp(2, 15, 0, 3)])
    f.seq.start()
    f.at(ned(0, 0, 3))
    f.seq.pause()
    assert f.seq.state is MissionState.PAUSED
    assert f.at(ned(5, 0, 3)) == []  # nothing reached while paused
    f.seq.start()
    assert f.seq.state is MissionState.ACTIVE
    f.at(ned(5, 0, 3))
    assert f.reached() == [0]
    assert not f.seq.set_current(7)
    assert f.seq.set_current(2)
    assert f.seq.current_seq == 2 and f.seq.state is MissionState.ACTIVE
    f.at(ned(6, 0, 3))
    leg = f.seq.target
    assert isinstance(leg, FlyLeg) and [w.seq for w in leg.waypoints] == [2]
    f.at(ned(15, 0, 3))
    assert f.seq.state is MissionState.COMPLETE
    assert not f.seq.start(first_seq=5)
    assert f.seq.start()  # after COMPLETE: from item 0 again
    assert f.seq.current_seq == 0 and f.seq.state is MissionState.ACTIVE
