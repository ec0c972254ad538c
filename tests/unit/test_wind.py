"""Wind: mean, MIL-F-8785C Dryden turbulence statistics, 1-cosine gusts, determinism (sitl.physics.wind)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl.physics.wind import FT_M, Gust, WindConfig, WindModel, dryden_scales


def test_constant_wind_is_the_mean_and_draws_nothing() -> None:
    rng = np.random.default_rng(1)
    before = rng.bit_generator.state
    model = WindModel(WindConfig(mean_ned_m_s=(3.0, -1.0, 0.2)), rng)
    for k in range(100):
        assert model.update(k * 0.001, 0.001, 10.0, (0.0, 0.0, 0.0)) == (3.0, -1.0, 0.2)
    assert rng.bit_generator.state == before


def test_gust_is_a_full_1_cosine() -> None:
    g = Gust(start_s=2.0, duration_s=1.0, peak_ned_m_s=(4.0, 0.0, -2.0))
    assert g.velocity_ned_m_s(1.99) == (0.0, 0.0, 0.0)
    assert g.velocity_ned_m_s(2.0) == (0.0, 0.0, 0.0)
    assert g.velocity_ned_m_s(2.5) == pytest.approx((4.0, 0.0, -2.0))
    assert g.velocity_ned_m_s(2.25) == pytest.approx((2.0, 0.0, -1.0))  # half way up: (1 - cos(pi/2)) / 2
    assert g.velocity_ned_m_s(2.75) == pytest.approx(g.velocity_ned_m_s(2.25))
    assert g.velocity_ned_m_s(3.0) == (0.0, 0.0, 0.0)
    # gusts add to the mean
    model = WindModel(WindConfig(mean_ned_m_s=(1.0, 1.0, 0.0), gusts=(g, Gust(2.4, 0.2, (0.0, 1.0, 0.0)))),
                      np.random.default_rng(0))
    assert model.update(2.5, 0.001, 5.0, (0.0, 0.0, 0.0)) == pytest.approx((5.0, 2.0, -2.0))


def test_dryden_scales_follow_mil_f_8785c_low_altitude() -> None:
    # h = 100 ft: L_u = h / (0.177 + 0.000823 h)^1.2, L_w = h, sigma_w = sigma_u (0.177 + 0.000823 h)^0.4
    h_ft = 100.0
    l_u, l_w, s_u, s_w = dryden_scales(h_ft * FT_M, 2.0)
    assert l_u == pytest.approx(h_ft / (0.177 + 0.000823 * h_ft) ** 1.2 * FT_M, rel=1e-12)
    assert l_w == pytest.approx(h_ft * FT_M)
    assert s_u == 2.0
    assert s_w == pytest.approx(2.0 * (0.177 + 0.0823) ** 0.4, rel=1e-12)
    # clamped to the model's 10..1000 ft
    assert dryden_scales(0.0, 1.0) == dryden_scales(10 * FT_M, 1.0)
    assert dryden_scales(5000.0, 1.0) == dryden_scales(1000 * FT_M, 1.0)


def _turbulence(seed: int, steps: int, dt_s: float, height_m: float, mean: tuple[float, float, float],
                sigma: float) -> np.ndarray:
    model = WindModel(WindConfig(mean_ned_m_s=mean, turbulence="dryden", turbulence_intensity_m_s=sigma),
                      np.random.default_rng(seed))
    out = np.empty((steps, 3))
    for k in range(steps):
        model.update(k * dt_s, dt_s, height_m, (0.0, 0.0, 0.0))
        out[k] = model.turbulence_ned_m_s
    return out


def test_dryden_turbulence_has_the_configured_intensities_and_correlation_time() -> None:
    # GIVEN a 20 m/s north wind at 10 ft (short scales: L_u = 23 m, L_w = 3 m), sigma_u = 1.5 m/s,
    # stepped at 5 ms for 1000 s (870 correlation times of u)
    sigma, dt, height, speed = 1.5, 0.005, 10 * FT_M, 20.0
    x = _turbulence(seed=3, steps=200_000, dt_s=dt, height_m=height, mean=(speed, 0.0, 0.0), sigma=sigma)
    l_u, l_w, s_u, s_w = dryden_scales(height, sigma)
    # THEN (turbulence axes along the mean wind: u north, v east, w down) the standard deviations match
    assert np.std(x[:, 0]) == pytest.approx(s_u, rel=0.06)
    assert np.std(x[:, 1]) == pytest.approx(s_u, rel=0.06)
    assert np.std(x[:, 2]) == pytest.approx(s_w, rel=0.06)
    assert abs(np.mean(x[:, 0])) < 0.15 * s_u
    # and u is first-order Markov: its autocorrelation at lag T = L_u / V is e^-1
    lag = round(l_u / speed / dt)
    u = x[:, 0] - np.mean(x[:, 0])
    rho = float(np.dot(u[:-lag], u[lag:]) / np.dot(u, u))
    assert rho == pytest.approx(math.exp(-1.0), abs=0.06)
    # and w decorrelates much faster than u (L_w << L_u)
    w = x[:, 2] - np.mean(x[:, 2])
    rho_w = float(np.dot(w[:-lag], w[lag:]) / np.dot(w, w))
    assert abs(rho_w) < 0.1


def test_turbulence_is_deterministic_per_seed() -> None:
    a = _turbulence(5, 2000, 0.001, 20.0, (3.0, 4.0, 0.0), 1.0)
    b = _turbulence(5, 2000, 0.001, 20.0, (3.0, 4.0, 0.0), 1.0)
    c = _turbulence(6, 2000, 0.001, 20.0, (3.0, 4.0, 0.0), 1.0)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    # reset restarts from rest (the Generator is not reseeded: a new realisation)
    model = WindModel(WindConfig(turbulence="dryden", turbulence_intensity_m_s=1.0), np.random.default_rng(1))
    model.update(0.0, 0.001, 10.0, (0.0, 0.0, 0.0))
    model.reset()
    assert model.turbulence_ned_m_s == (0.0, 0.0, 0.0) and model.wind_ned_m_s == (0.0, 0.0, 0.0)


def test_invalid_wind_configs_name_the_field() -> None:
    with pytest.raises(ValueError, match="turbulence"):
        WindConfig(turbulence="karman")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="turbulence_intensity_m_s"):
        WindConfig(turbulence="dryden", turbulence_intensity_m_s=-1.0)
    with pytest.raises(ValueError, match="mean_ned_m_s"):
        WindConfig(mean_ned_m_s=(1.0, float("inf"), 0.0))
    with pytest.raises(ValueError, match="duration_s"):
        Gust(start_s=1.0, duration_s=0.0, peak_ned_m_s=(1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="start_s"):
        Gust(start_s=-1.0, duration_s=1.0, peak_ned_m_s=(1.0, 0.0, 0.0))
