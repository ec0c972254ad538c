"""The plant as a whole: hover, free fall, ground contact, torque signs, wind, determinism (sitl.physics.plant)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from autopilot.model.frames import GRAVITY_M_S2, euler_from_quat
from autopilot.model.vehicle import Airframe, load_airframe
from sitl.physics.plant import Gust, Plant, PlantConfig, PlantState, SensorReadings, WindConfig


@pytest.fixture(scope="module")
def airframe() -> Airframe:
    """The paper's airframe with the rotor aero effects off: these tests hold the plant without them
    (the effects: tests/unit/test_plant_physics.py)."""
    af = load_airframe()
    return dataclasses.replace(af, rotor_aero=af.rotor_aero.with_effects(()))


FRAME_USEC = 2000  # 500 Hz lockstep frames, two 1 kHz physics steps each


def hover_plant(airframe: Airframe, down_m: float = -10.0, **config: object) -> Plant:
    """A plant in the air with the motors already at hover speed, no noise."""
    w = airframe.hover_speed_rad_s
    cfg = PlantConfig(noise=False, initial_pos_ned_m=(0.0, 0.0, down_m), initial_motor_speeds_rad_s=(w, w, w, w),
                      **config)  # type: ignore[arg-type]
    return Plant(airframe, cfg, np.random.default_rng(1))


def run(plant: Plant, commands: list[float], seconds: float, armed: bool = True) -> list[PlantState]:
    states = []
    for _ in range(round(seconds * 1e6 / FRAME_USEC)):
        plant.step(commands, armed, FRAME_USEC)
        states.append(plant.state)
    return states


def drag_free(airframe: Airframe) -> Airframe:
    return dataclasses.replace(airframe, drag_area_frd_m2=(0.0, 0.0, 0.0), rotor_drag_coefficient_n_s_per_rad_m=0.0)


# ---- hover ------------------------------------------------------------------------------------------

def test_hover_command_holds_altitude_within_1_mm_for_5_s(airframe: Airframe) -> None:
    # GIVEN the vehicle 10 m up, motors at hover speed, no noise, no wind
    plant = hover_plant(airframe)
    # WHEN the hover command is held for 5 s
    states = run(plant, [airframe.hover_command] * 4, 5.0)
    # THEN the altitude holds within 1 mm, and nothing else moves either
    assert max(abs(s.pos_ned_m[2] + 10.0) for s in states) < 1e-3
    end = states[-1]
    assert max(abs(v) for v in end.pos_ned_m[:2]) < 1e-6
    assert max(abs(v) for v in end.rate_frd_rad_s) < 1e-9
    assert not end.landed
    assert plant.time_usec == 5_000_000 and plant.time_s == pytest.approx(5.0)
    # and an ideal accelerometer reads -g along z
    assert end.specific_force_frd_m_s2 == pytest.approx((0.0, 0.0, -GRAVITY_M_S2), abs=1e-9)


# ---- free fall and resting ---------------------------------------------------------------------

def test_motors_off_free_fall_at_g_then_rest_without_drift(airframe: Airframe) -> None:
    # GIVEN a drag-free vehicle 20 m up, motors off (disarmed)
    af = drag_free(airframe)
    plant = Plant(af, PlantConfig(noise=False, initial_pos_ned_m=(3.0, -4.0, -20.0), initial_yaw_rad=0.7),
                  np.random.default_rng(2))
    # WHEN it falls for 1 s
    states = run(plant, [0.0] * 4, 1.0, armed=False)
    # THEN it fell 0.5 g t^2 at g (RK4 is exact for this), weightless to its accelerometer
    s = states[-1]
    assert s.pos_ned_m[2] == pytest.approx(-20.0 + 0.5 * GRAVITY_M_S2, abs=1e-9)
    assert s.vel_ned_m_s[2] == pytest.approx(GRAVITY_M_S2, abs=1e-9)
    assert s.accel_ned_m_s2 == pytest.approx((0.0, 0.0, GRAVITY_M_S2), abs=1e-9)
    assert s.specific_force_frd_m_s2 == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    # WHEN it keeps falling until it hits the ground (t = sqrt(2 h / g) = 2.02 s)
    states = run(plant, [0.0] * 4, 1.5, armed=False)
    t_ground = math.sqrt(2 * 20.0 / GRAVITY_M_S2)
    first_landed = next(i for i, st in enumerate(states) if st.landed)
    assert (1.0 + (first_landed + 1) * FRAME_USEC * 1e-6) == pytest.approx(t_ground, abs=2e-3)
    assert all(st.pos_ned_m[2] <= 0.0 for st in states)
    rest = states[-1]
    # THEN it rests on the ground: no drift over 10 s, level, same yaw, same north/east
    later = run(plant, [0.0] * 4, 10.0, armed=False)
    for st in later:
        assert st.landed
        assert st.pos_ned_m == rest.pos_ned_m == (3.0, -4.0, 0.0)
        assert st.vel_ned_m_s == (0.0, 0.0, 0.0) and st.rate_frd_rad_s == (0.0, 0.0, 0.0)
    roll, pitch, yaw = euler_from_quat(later[-1].q_ned_frd)
    assert roll == 0.0 and pitch == 0.0 and yaw == pytest.approx(0.7, abs=1e-12)
    assert later[-1].specific_force_frd_m_s2 == pytest.approx((0.0, 0.0, -GRAVITY_M_S2), abs=1e-12)
    assert later[-1].accel_ned_m_s2 == (0.0, 0.0, 0.0)


def test_falling_with_body_drag_approaches_terminal_velocity(airframe: Airframe) -> None:
    # GIVEN the real airframe (body drag) falling from 200 m, motors off
    plant = Plant(airframe, PlantConfig(noise=False, initial_pos_ned_m=(0.0, 0.0, -200.0)), np.random.default_rng(3))
    # WHEN it falls 1 s, and 8 s
    early = run(plant, [0.0] * 4, 0.3, armed=False)[-1]
    late = run(plant, [0.0] * 4, 7.7, armed=False)[-1]
    # THEN early it is close to drag-free (0.3 s: within 2 %), late at terminal speed sqrt(2 m g / (rho CdA))
    assert early.vel_ned_m_s[2] == pytest.approx(GRAVITY_M_S2 * 0.3, rel=0.02)
    assert early.vel_ned_m_s[2] < GRAVITY_M_S2 * 0.3
    v_t = math.sqrt(2 * airframe.mass_kg * GRAVITY_M_S2 / (1.225 * airframe.drag_area_frd_m2[2]))
    assert late.vel_ned_m_s[2] == pytest.approx(v_t, rel=0.01)
    assert not late.landed


def test_resting_on_the_ground_from_the_start(airframe: Airframe) -> None:
    # GIVEN the default start: on the ground, motors off
    plant = Plant(airframe, PlantConfig(noise=False, initial_yaw_rad=-1.2), np.random.default_rng(4))
    assert plant.state.landed
    # WHEN armed with thrust below weight and a strong differential (yaw) command for 10 s
    c = airframe.thrust_to_command(0.9 * airframe.weight_n / 4)
    states = run(plant, [c * 1.05, c * 1.05, c * 0.95, c * 0.95], 10.0)
    # THEN it stays where it is, level, with its yaw
    assert all(s.landed and s.pos_ned_m == (0.0, 0.0, 0.0) and s.vel_ned_m_s == (0.0, 0.0, 0.0) for s in states)
    assert euler_from_quat(states[-1].q_ned_frd) == pytest.approx((0.0, 0.0, -1.2), abs=1e-12)
    assert states[-1].motor_speeds_rad_s[0] > 1000.0  # the motors did spin up


def test_lifts_off_only_when_thrust_exceeds_weight(airframe: Airframe) -> None:
    plant = Plant(airframe, PlantConfig(noise=False), np.random.default_rng(5))
    per_motor_weight_n = airframe.weight_n / 4
    # GIVEN thrust 1 % below weight: stays landed
    states = run(plant, [airframe.thrust_to_command(0.99 * per_motor_weight_n)] * 4, 1.0)
    assert all(s.landed and s.pos_ned_m[2] == 0.0 for s in states)
    # WHEN thrust goes 20 % above weight
    states = run(plant, [airframe.thrust_to_command(1.2 * per_motor_weight_n)] * 4, 1.0)
    # THEN it lifts off within the motors' rise time and climbs at about 0.2 g
    liftoff = next(i for i, s in enumerate(states) if not s.landed)
    assert liftoff * FRAME_USEC * 1e-6 < 2 * airframe.motor_time_constant_s
    assert all(not s.landed for s in states[liftoff:])
    end = states[-1]
    assert end.pos_ned_m[2] < -0.5
    # net vertical force: 0.2 weight up, minus the body drag of the climb
    v_up = -end.vel_ned_m_s[2]
    drag_m_s2 = 0.5 * 1.225 * v_up**2 * airframe.drag_area_frd_m2[2] / airframe.mass_kg
    assert end.accel_ned_m_s2[2] == pytest.approx(-0.2 * GRAVITY_M_S2 + drag_m_s2, rel=1e-6)


def test_touchdown_stops_without_sinking_or_bouncing(airframe: Airframe) -> None:
    # GIVEN a hovering vehicle 2 m up that reduces thrust to 80 % of its weight
    plant = hover_plant(airframe, down_m=-2.0)
    assert plant.touchdown_speed_m_s is None
    states = run(plant, [airframe.thrust_to_command(0.8 * airframe.weight_n / 4)] * 4, 3.0)
    # THEN it comes down, touches, and stays down: never below the ground, no bounce
    assert all(s.pos_ned_m[2] <= 0.0 for s in states)
    first = next(i for i, s in enumerate(states) if s.landed)
    assert all(s.landed and s.pos_ned_m[2] == 0.0 and s.vel_ned_m_s == (0.0, 0.0, 0.0) for s in states[first:])
    # and the plant reports the speed it touched down with: about that of the frame before, still accelerating
    v_before = states[first - 1].vel_ned_m_s[2]
    assert plant.touchdown_speed_m_s is not None and v_before < plant.touchdown_speed_m_s < v_before + 0.05
    plant.reset()
    assert plant.touchdown_speed_m_s is None


def test_never_below_ground_under_random_commands(airframe: Airframe) -> None:
    # GIVEN random commands (seeded), changed every 0.1 s, for 20 s, from the ground
    rng = np.random.default_rng(11)
    plant = Plant(airframe, PlantConfig(noise=False), np.random.default_rng(6))
    landed_frames = flying_frames = 0
    for _ in range(200):
        cmd = rng.uniform(0.55, 0.9, 4).tolist()
        for s in run(plant, cmd, 0.1):
            assert s.pos_ned_m[2] <= 0.0
            if s.landed:
                landed_frames += 1
                assert s.pos_ned_m[2] == 0.0
            else:
                flying_frames += 1
    # the test did exercise both flight and contact
    assert landed_frames > 0 and flying_frames > 0


# ---- motors through the plant -------------------------------------------------------------------

def test_motor_step_63_percent_at_time_constant_through_the_plant(airframe: Airframe) -> None:
    plant = Plant(airframe, PlantConfig(noise=False, physics_rate_hz=1000.0), np.random.default_rng(7))
    tau_usec = round(airframe.motor_time_constant_s * 1e6)
    plant.step([0.5] * 4, True, tau_usec)
    assert plant.state.motor_speeds_rad_s[0] / (0.5 * airframe.motor_speed_max_rad_s) == pytest.approx(
        1.0 - math.exp(-1.0), rel=0.01)
    # disarmed: every motor spins down toward 0, whatever the commands
    plant.step([1.0] * 4, False, 10 * tau_usec)
    assert max(plant.state.motor_speeds_rad_s) < 1e-3 * airframe.motor_speed_max_rad_s


@pytest.mark.parametrize("motor,signs", [(0, (-1, 1, 1)), (1, (1, -1, 1)), (2, (1, 1, -1)), (3, (-1, -1, -1))])
def test_one_motor_faster_in_hover_turns_the_vehicle_the_right_way(airframe: Airframe, motor: int,
                                                                   signs: tuple[int, int, int]) -> None:
    # GIVEN a hover; WHEN one motor is commanded 5 % faster for 50 ms
    plant = hover_plant(airframe)
    cmd = [airframe.hover_command] * 4
    cmd[motor] *= 1.05
    run(plant, cmd, 0.05)
    # THEN roll, pitch and yaw rates have the signs its position and spin give (front right CCW, etc.)
    rates = plant.state.rate_frd_rad_s
    assert tuple(int(math.copysign(1, r)) for r in rates) == signs
    assert min(abs(r) for r in rates) > 0.01


# ---- wind ----------------------------------------------------------------------------------------------

def test_wind_pushes_a_hovering_uncontrolled_vehicle_downwind(airframe: Airframe) -> None:
    # GIVEN a hover in a 5 m/s wind from the south-west (blowing toward north-east)
    wind = (5.0 / math.sqrt(2), 5.0 / math.sqrt(2), 0.0)
    plant = hover_plant(airframe, wind=WindConfig(mean_ned_m_s=wind))
    # WHEN 3 s pass with the hover command
    states = run(plant, [airframe.hover_command] * 4, 3.0)
    # THEN the velocity grows steadily in the wind direction, bounded by the wind speed
    speeds = [s.vel_ned_m_s[0] * wind[0] / 5.0 + s.vel_ned_m_s[1] * wind[1] / 5.0 for s in states]
    assert all(b > a for a, b in zip(speeds[:-1], speeds[1:], strict=True))
    assert 0.5 < speeds[-1] < 5.0
    end = states[-1]
    assert end.vel_ned_m_s[0] == pytest.approx(end.vel_ned_m_s[1], rel=1e-6)  # straight downwind
    assert end.wind_ned_m_s == wind
    # and the drag force opposes the air-relative velocity (here it accelerates the vehicle downwind)
    rel = [end.vel_ned_m_s[i] - wind[i] for i in range(3)]
    assert end.accel_ned_m_s2[0] * rel[0] + end.accel_ned_m_s2[1] * rel[1] < 0.0


def test_gust_blows_at_its_time_only(airframe: Airframe) -> None:
    gust = Gust(start_s=1.0, duration_s=0.5, peak_ned_m_s=(0.0, 4.0, 0.0))
    plant = hover_plant(airframe, wind=WindConfig(gusts=(gust,)))
    states = run(plant, [airframe.hover_command] * 4, 2.0)
    before, during, after = states[int(0.9 / 0.002)], states[int(1.25 / 0.002) - 1], states[-1]
    assert before.wind_ned_m_s == (0.0, 0.0, 0.0) and abs(before.vel_ned_m_s[1]) < 1e-9
    assert during.wind_ned_m_s[1] == pytest.approx(4.0, abs=0.01)
    assert after.wind_ned_m_s == (0.0, 0.0, 0.0)
    assert after.vel_ned_m_s[1] > 0.05  # the gust pushed it east and it kept going


# ---- determinism, reset, validation ------------------------------------------------------------------

def _noisy_run(airframe: Airframe, seed: int) -> tuple[list[PlantState], list[SensorReadings]]:
    cfg = PlantConfig(noise=True, wind=WindConfig(mean_ned_m_s=(2.0, 1.0, 0.0), turbulence="dryden",
                                                  turbulence_intensity_m_s=1.0,
                                                  gusts=(Gust(0.5, 0.4, (1.0, 0.0, 0.5)),)))
    plant = Plant(airframe, cfg, np.random.default_rng(seed))
    cmd_rng = np.random.default_rng(99)
    states, readings = [], []
    for _ in range(1000):
        plant.step(cmd_rng.uniform(0.6, 0.8, 4).tolist(), True, FRAME_USEC)
        states.append(plant.state)
        readings.append(plant.sensors())
    return states, readings


def test_same_seed_same_commands_bit_identical(airframe: Airframe) -> None:
    a = _noisy_run(airframe, 42)
    b = _noisy_run(airframe, 42)
    c = _noisy_run(airframe, 43)
    assert a == b  # dataclass equality compares every float exactly
    assert a[0][-1].pos_ned_m != c[0][-1].pos_ned_m  # another seed: another turbulence
    assert a[1][-1] != c[1][-1]


def test_reset_returns_to_the_initial_state_and_time_zero(airframe: Airframe) -> None:
    plant = hover_plant(airframe)
    initial = plant.state
    run(plant, [0.9, 0.5, 0.5, 0.9], 0.5)
    assert plant.state != initial
    plant.reset()
    assert plant.time_usec == 0
    assert plant.state == initial


def test_invalid_inputs_are_rejected_with_the_field_named(airframe: Airframe) -> None:
    plant = Plant(airframe, PlantConfig(), np.random.default_rng(0))
    with pytest.raises(ValueError, match="multiple of the physics period"):
        plant.step([0.5] * 4, True, 1500)
    with pytest.raises(ValueError, match="duration_usec"):
        plant.step([0.5] * 4, True, 0)
    with pytest.raises(ValueError, match="4 elements"):
        plant.step([0.5] * 3, True, 2000)
    with pytest.raises(ValueError, match=r"commands\[2\]"):
        plant.step([0.5, 0.5, float("nan"), 0.5], True, 2000)
    with pytest.raises(ValueError, match="physics_rate_hz"):
        PlantConfig(physics_rate_hz=3000.0)  # 333.3 us: not whole microseconds
    with pytest.raises(ValueError, match="initial_pos_ned_m"):
        PlantConfig(initial_pos_ned_m=(0.0, 0.0, 0.5))
    with pytest.raises(ValueError, match="air_density_kg_m3"):
        PlantConfig(air_density_kg_m3=0.0)
    with pytest.raises(ValueError, match=r"initial_motor_speeds_rad_s\[1\]"):
        Plant(airframe, PlantConfig(initial_motor_speeds_rad_s=(0.0, 1e6, 0.0, 0.0)), np.random.default_rng(0))
    assert plant.time_usec == 0  # nothing was stepped


def test_commands_outside_0_1_are_clipped(airframe: Airframe) -> None:
    a = Plant(airframe, PlantConfig(noise=False), np.random.default_rng(0))
    b = Plant(airframe, PlantConfig(noise=False), np.random.default_rng(0))
    a.step([1.5, -0.5, 1.0, 0.0], True, 20_000)
    b.step([1.0, 0.0, 1.0, 0.0], True, 20_000)
    assert a.state == b.state


def test_physics_rate_sets_the_substeps(airframe: Airframe) -> None:
    # 500 Hz physics: a frame of 2 ms is one step; 1 ms is not a whole step
    plant = hover_plant(airframe, physics_rate_hz=500.0)
    plant.step([airframe.hover_command] * 4, True, 2000)
    with pytest.raises(ValueError, match="2000 us"):
        plant.step([airframe.hover_command] * 4, True, 1000)
    # and 1 kHz vs 2 kHz agree closely on a smooth manoeuvre (RK4 converges)
    finals = []
    for rate in (1000.0, 2000.0):
        p = hover_plant(airframe, physics_rate_hz=rate)
        run(p, [0.72, 0.70, 0.71, 0.71], 0.5)
        finals.append(p.state.pos_ned_m)
    assert finals[0] == pytest.approx(finals[1], abs=1e-7)
