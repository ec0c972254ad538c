"""Wind estimators: the paper's plank model (V, eqs. 23-30) and the drag-model observer; their guards;
convergence and compensation on the rigid-body model with drag."""

from __future__ import annotations

import math

import pytest
from test_control_sim import fly, hover_sim

from autopilot.control import PARAMS, make_controller
from autopilot.control.mixer import Mixer
from autopilot.control.wind_estimator import (
    AIR_DENSITY_KG_M3,
    WIND_ESTIMATOR_NAMES,
    DragWindEstimator,
    PaperWindEstimator,
    WindEstimate,
    WindEstimator,
    make_wind_estimator,
)
from autopilot.model.frames import GRAVITY_M_S2, quat_from_euler, rotate_frd_to_ned, rotate_ned_to_frd
from autopilot.model.params import ParamStore
from autopilot.model.types import MixerOutput, TrajectoryPoint, VehicleState, Wrench
from autopilot.model.vehicle import Airframe

DT = 0.002
HOVER = TrajectoryPoint(pos_ned_m=(0.0, 0.0, -10.0))


def store(**overrides: float) -> ParamStore:
    p = ParamStore(PARAMS)
    p.update(overrides)
    return p


def drag_force_frd(airframe: Airframe, v_air_frd: tuple[float, float, float], thrust_n: float):
    """The plant's drag model (the same one the estimator inverts) at a rotor speed carrying thrust_n."""
    speed = math.sqrt(sum(v * v for v in v_air_frd))
    w_sum = 4.0 * math.sqrt(thrust_n / (4.0 * airframe.thrust_coefficient_n_per_rad2_s2))
    kd = airframe.rotor_drag_coefficient_n_s_per_rad_m
    cd = airframe.drag_area_frd_m2
    return tuple(-0.5 * AIR_DENSITY_KG_M3 * speed * cd[i] * v_air_frd[i] - (kd * w_sum * v_air_frd[i] if i < 2 else 0.0)
                 for i in range(3))


def test_names_and_protocol(airframe: Airframe) -> None:
    assert WIND_ESTIMATOR_NAMES == ("paper", "drag")
    for name in WIND_ESTIMATOR_NAMES:
        est = make_wind_estimator(name, store(), airframe)
        assert isinstance(est, WindEstimator) and est.name == name
    with pytest.raises(ValueError, match="paper, drag"):
        make_wind_estimator("ekf", store(), airframe)


@pytest.mark.parametrize(("euler", "vel", "wind"), [
    ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (3.0, 0.0, 0.0)),
    ((0.05, -0.1, 0.7), (1.0, -0.5, 0.2), (2.0, 2.0, 0.0)),
    ((-0.2, 0.15, -2.0), (-2.0, 1.0, -0.3), (-1.0, 4.0, 0.0)),
])
def test_drag_estimator_inverts_the_drag_model_exactly(airframe: Airframe, euler, vel, wind) -> None:
    # GIVEN an accelerometer reading made by the drag model at a known air velocity, held steady
    q = quat_from_euler(*euler)
    thrust = 1.9
    v_air = rotate_ned_to_frd(q, tuple(v - w for v, w in zip(vel, wind, strict=True)))  # type: ignore[arg-type]
    aero = drag_force_frd(airframe, v_air, thrust)
    m = airframe.mass_kg
    f = (aero[0] / m, aero[1] / m, (aero[2] - thrust) / m)
    st = VehicleState(0.0, (0.0, 0.0, -10.0), vel, q_ned_frd=q, specific_force_frd_m_s2=f)
    est = DragWindEstimator(store(), airframe)
    for _ in range(3000):
        e = est.update(st, Wrench(thrust, (0.0, 0.0, 0.0)), DT)
    # THEN the wind comes back, and the force is the drag rotated into NED (body z left out by default)
    assert e.valid
    assert math.dist(e.wind_ned_m_s, wind) < 1e-6
    want = rotate_frd_to_ned(q, (aero[0], aero[1], 0.0))
    assert math.dist(e.force_ned_n, want) < 1e-9


def test_drag_estimator_is_invalid_on_the_ground_and_before_settling(airframe: Airframe) -> None:
    est = DragWindEstimator(store(), airframe)
    ground = VehicleState(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), specific_force_frd_m_s2=(0.0, 0.0, -GRAVITY_M_S2))
    for _ in range(1000):
        e = est.update(ground, Wrench(0.0, (0.0, 0.0, 0.0)), DT)
    assert not e.valid
    est.reset()
    flying = Wrench(airframe.weight_n, (0.0, 0.0, 0.0))
    assert not est.update(ground, flying, DT).valid          # the filter has not settled yet
    with pytest.raises(ValueError, match="dt_s"):
        est.update(ground, flying, 0.0)


def _closed_loop(airframe: Airframe, wind, estimator: str, compensate: bool, seconds: float,
                 setpoint=lambda t: HOVER, **sim_kw):
    params = store()
    ctrl = make_controller("fl", params, airframe)
    est = make_wind_estimator(estimator, params, airframe)
    estimates: list[WindEstimate] = []
    previous: list[MixerOutput] = []

    def on_step(state: VehicleState, out: MixerOutput) -> None:
        if previous:
            e = est.update(state, previous[0].achieved, DT)
            estimates.append(e)
            if compensate and e.valid:
                ctrl.set_disturbance_force_ned(e.force_ned_n)
        previous[:] = [out]

    log = fly(hover_sim(airframe, wind=wind, **sim_kw), ctrl, setpoint, seconds, mixer=Mixer(airframe),
              on_step=on_step)
    return log, estimates


def test_drag_estimator_converges_in_steady_wind_and_compensation_removes_the_offset(airframe: Airframe) -> None:
    wind = (3.0, 0.0, 0.0)
    log, est = _closed_loop(airframe, wind, "drag", compensate=False, seconds=5.0)
    # within 2 s the estimate is within 2 % of the wind and stays there
    i2 = int(2.0 / DT)
    assert all(e.valid and math.dist(e.wind_ned_m_s, wind) / 3.0 < 0.02 for e in est[i2:])
    offset_without = math.dist(log.pos[-1], HOVER.pos_ned_m)
    assert offset_without > 0.05                                        # drag pushes the FL law off station
    log_c, _ = _closed_loop(airframe, wind, "drag", compensate=True, seconds=5.0)
    assert math.dist(log_c.pos[-1], HOVER.pos_ned_m) < 0.1 * offset_without


def test_drag_estimator_tracks_a_diagonal_wind_while_flying_a_circle(airframe: Airframe) -> None:
    wind = (2.0, -2.0, 0.0)
    r, w = 1.0, 0.6

    def circle(t: float) -> TrajectoryPoint:
        c, s = math.cos(w * t), math.sin(w * t)
        return TrajectoryPoint(pos_ned_m=(r * c, r * s, -10.0), vel_ned_m_s=(-r * w * s, r * w * c, 0.0),
                               acc_ned_m_s2=(-r * w * w * c, -r * w * w * s, 0.0), yaw_rad=0.5 * t,
                               yaw_rate_rad_s=0.5)

    _, est = _closed_loop(airframe, wind, "drag", compensate=True, seconds=8.0, setpoint=circle,
                          pos=(r, 0.0, -10.0), vel=(0.0, r * w, 0.0))
    tail = est[int(3.0 / DT):]
    assert max(math.dist(e.wind_ned_m_s, wind) for e in tail) / math.hypot(*wind) < 0.05


def test_paper_estimator_applies_eqs_25_26_per_axis(airframe: Airframe) -> None:
    # GIVEN a residual acceleration C V|V| sin^2(theta) forward (eq. 23) with V = 3 m/s, pitch -0.1, yaw 0.4
    c = 0.12
    params = store(WE_P_C=c, WE_P_N=20)
    est = PaperWindEstimator(params, airframe)
    q = quat_from_euler(0.0, -0.1, 0.4)
    m = airframe.mass_kg
    thrust = 1.8
    resid_fwd = c * 9.0 * math.sin(0.1) ** 2
    resid_ned = (resid_fwd * math.cos(0.4), resid_fwd * math.sin(0.4), 0.0)
    aero_frd = rotate_ned_to_frd(q, tuple(m * a for a in resid_ned))  # type: ignore[arg-type]
    f = (aero_frd[0] / m, aero_frd[1] / m, (aero_frd[2] - thrust) / m)
    st = VehicleState(0.0, (0.0, 0.0, -10.0), (0.0, 0.0, 0.0), q_ned_frd=q, specific_force_frd_m_s2=f)
    for _ in range(2000):
        e = est.update(st, Wrench(thrust, (0.0, 0.0, 0.0)), DT)
    # THEN the window average is V along the heading; no roll: the right axis keeps its (zero) estimate
    assert e.valid
    assert e.wind_ned_m_s[0] == pytest.approx(3.0 * math.cos(0.4), abs=1e-6)
    assert e.wind_ned_m_s[1] == pytest.approx(3.0 * math.sin(0.4), abs=1e-6)
    assert math.dist(e.force_ned_n, tuple(m * a for a in resid_ned)) < 1e-9     # eq. 23 times m, back


def test_paper_estimator_guards_level_flight_and_calm_air(airframe: Airframe) -> None:
    # level hover without wind: sin(theta) = 0 (eq. 26 undefined) and V_est = 0 (eq. 30's division)
    est = PaperWindEstimator(store(WE_P_N=10, WE_P_K=5.0), airframe)
    st = VehicleState(0.0, (0.0, 0.0, -10.0), (0.0, 0.0, 0.0), specific_force_frd_m_s2=(0.0, 0.0, -GRAVITY_M_S2))
    seen = [est.update(st, Wrench(airframe.weight_n, (0.0, 0.0, 0.0)), DT) for _ in range(50)]
    assert not seen[5].valid and seen[-1].valid
    assert all(e.wind_ned_m_s == (0.0, 0.0, 0.0) and e.force_ned_n == (0.0, 0.0, 0.0) for e in seen)


def test_paper_averaging_rejects_an_outlier(airframe: Airframe) -> None:
    # eqs. 29-30: with K > 0 one wild sample moves the estimate less than the plain N-average (K = 0) does
    def final_estimate(k: float) -> float:
        c = 0.12
        est = PaperWindEstimator(store(WE_P_C=c, WE_P_N=10, WE_P_K=k), airframe)
        m, thrust = airframe.mass_kg, 1.8
        q = quat_from_euler(0.0, -0.1, 0.0)

        def state(v: float) -> VehicleState:
            a = rotate_ned_to_frd(q, (m * c * v * abs(v) * math.sin(0.1) ** 2, 0.0, 0.0))
            return VehicleState(0.0, (0.0, 0.0, -10.0), (0.0, 0.0, 0.0), q_ned_frd=q,
                                specific_force_frd_m_s2=(a[0] / m, a[1] / m, (a[2] - thrust) / m))

        applied = Wrench(thrust, (0.0, 0.0, 0.0))
        for _ in range(2000):
            est.update(state(3.0), applied, DT)
        return est.update(state(30.0), applied, DT).wind_ned_m_s[0]

    plain, weighted = final_estimate(0.0), final_estimate(1.0)
    assert plain == pytest.approx((9 * 3.0 + 30.0) / 10.0, rel=1e-6)            # eq. 28 with K_k = 0
    assert 3.0 < weighted < 3.0 + 0.2 * (plain - 3.0)


def test_paper_estimator_in_closed_loop_points_the_right_way(airframe: Airframe) -> None:
    # on the rigid body (whose drag is not a plank) the direction is right; the size follows eq. 26 from the
    # measured residual and tilt, i.e. it is the plank model's answer, not the wind (the model mismatch)
    wind = (2.0, 2.0, 0.0)
    _, est = _closed_loop(airframe, wind, "paper", compensate=False, seconds=4.0)
    e = est[-1]
    assert e.valid
    heading = math.atan2(e.wind_ned_m_s[1], e.wind_ned_m_s[0])
    assert heading == pytest.approx(math.pi / 4, abs=math.radians(3.0))
    assert math.hypot(*e.wind_ned_m_s[:2]) > 2.0 * math.hypot(*wind[:2])
