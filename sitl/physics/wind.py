"""Wind at the vehicle: a constant mean, Dryden turbulence and discrete 1-cosine gusts (NED, m/s).

The wind is the velocity of the air mass at the vehicle. It acts on the vehicle only through the drag
terms of :mod:`sitl.physics.dynamics` (body drag and rotor drag on the air-relative velocity ``v - wind``), never
as a made-up force.

Turbulence: the Dryden forms of MIL-F-8785C for low altitude (below 1000 ft), with the turbulence axes
aligned with the mean wind (``u`` along the horizontal mean-wind direction, north when there is none;
``v`` to its right, horizontal; ``w`` down):

- scale lengths ``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2`` (h in ft, 10 ft <= h <= 1000 ft);
- intensities: ``turbulence_intensity_m_s`` is the horizontal ``sigma_u = sigma_v``, and
  ``sigma_w = sigma_u * (0.177 + 0.000823 h)^0.4``;
- forming filters with ``T = L / V``: ``H_u(s) = sigma_u sqrt(2 T) / (1 + T s)`` and
  ``H_v(s) = sigma_v sqrt(T) (1 + sqrt(3) T s) / (1 + T s)^2`` (same for ``w``), driven by unit white
  noise: MIL-F-8785C's shapes, scaled so each component's stationary variance is exactly sigma^2.
  ``H_v`` is built as the cascade ``H1 (sqrt(3) + (1 - sqrt(3)) H1)`` with ``H1 = 1 / (1 + T s)``.
- ``V`` is the speed at which the vehicle moves through the frozen turbulence field (Taylor's
  hypothesis): ``|v_vehicle - wind_mean|``, at least :data:`MIN_CONVECTION_SPEED_M_S` so that a vehicle
  hovering in calm air still sees a finite correlation time.

Discretisation: once per physics step, the white noise is held over the step (``n / sqrt(dt)``, ``n``
standard normal from the seeded Generator) and the filters are propagated exactly for that held input
(zero-order hold); the stationary variance is then right to O((dt/T)^2), i.e. better than 1e-4 here.
Deterministic: same seed, same calls, same wind.

Gusts: discrete full-cycle 1-cosine gusts, ``v(t) = peak/2 * (1 - cos(2 pi (t - start) / duration))``
for ``start <= t <= start + duration``, zero otherwise; the peak is reached mid-gust.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from autopilot.model.frames import Vec3

FT_M = 0.3048
MIN_HEIGHT_M = 10.0 * FT_M
"""MIL-F-8785C's low-altitude model holds from 10 ft; lower heights use 10 ft."""
MAX_HEIGHT_M = 1000.0 * FT_M
"""... up to 1000 ft; higher heights use 1000 ft."""
MIN_CONVECTION_SPEED_M_S = 1.0
"""Lower bound of the speed V through the turbulence field (a hovering vehicle in calm air)."""

_SQRT3 = math.sqrt(3.0)
_NORMAL_BATCH = 3 * 1024

TurbulenceKind = Literal["none", "dryden"]
TURBULENCE_KINDS: tuple[str, ...] = ("none", "dryden")


def _finite_vec3(name: str, v: Vec3) -> None:
    if len(v) != 3 or not all(isinstance(c, (int, float)) and math.isfinite(c) for c in v):
        raise ValueError(f"{name} must be 3 finite numbers, got {v!r}")


@dataclass(frozen=True, slots=True)
class Gust:
    """A discrete full-cycle 1-cosine gust: zero before ``start_s``, ``peak_ned_m_s`` at mid-gust."""

    start_s: float
    duration_s: float
    peak_ned_m_s: Vec3

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start_s) and self.start_s >= 0.0):
            raise ValueError(f"Gust.start_s must be finite and >= 0, got {self.start_s!r}")
        if not (math.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise ValueError(f"Gust.duration_s must be finite and > 0, got {self.duration_s!r}")
        _finite_vec3("Gust.peak_ned_m_s", self.peak_ned_m_s)

    def velocity_ned_m_s(self, t_s: float) -> Vec3:
        """Gust velocity (NED, m/s) at simulated time ``t_s``."""
        x = t_s - self.start_s
        if x <= 0.0 or x >= self.duration_s:
            return (0.0, 0.0, 0.0)
        f = 0.5 * (1.0 - math.cos(2.0 * math.pi * x / self.duration_s))
        pn, pe, pd = self.peak_ned_m_s
        return (f * pn, f * pe, f * pd)


@dataclass(frozen=True, slots=True)
class WindConfig:
    """The wind field: constant mean (NED, m/s), optional Dryden turbulence, discrete gusts."""

    mean_ned_m_s: Vec3 = (0.0, 0.0, 0.0)
    turbulence: TurbulenceKind = "none"
    turbulence_intensity_m_s: float = 0.0
    """Horizontal turbulence standard deviation sigma_u = sigma_v (m/s); sigma_w follows MIL-F-8785C."""
    gusts: tuple[Gust, ...] = ()

    def __post_init__(self) -> None:
        _finite_vec3("WindConfig.mean_ned_m_s", self.mean_ned_m_s)
        if self.turbulence not in TURBULENCE_KINDS:
            raise ValueError(f"WindConfig.turbulence must be one of {TURBULENCE_KINDS}, got {self.turbulence!r}")
        s = self.turbulence_intensity_m_s
        if not (isinstance(s, (int, float)) and math.isfinite(s) and s >= 0.0):
            raise ValueError(f"WindConfig.turbulence_intensity_m_s must be finite and >= 0, got {s!r}")
        for g in self.gusts:
            if not isinstance(g, Gust):
                raise ValueError(f"WindConfig.gusts must hold Gust records, got {g!r}")

    @property
    def is_constant(self) -> bool:
        """True when the wind is just the mean (no turbulence, no gusts)."""
        return not self.gusts and (self.turbulence == "none" or self.turbulence_intensity_m_s == 0.0)


def dryden_scales(height_m: float, sigma_horizontal_m_s: float) -> tuple[float, float, float, float]:
    """MIL-F-8785C low-altitude scale lengths and intensities at ``height_m`` above ground.

    Returns ``(L_u_m, L_w_m, sigma_u_m_s, sigma_w_m_s)`` (``L_v = L_u``, ``sigma_v = sigma_u``); the
    height is clamped to [10 ft, 1000 ft], the model's range.
    """
    h_m = min(MAX_HEIGHT_M, max(MIN_HEIGHT_M, height_m))
    h_ft = h_m / FT_M
    base = 0.177 + 0.000823 * h_ft
    l_u_m = h_m / base**1.2
    sigma_w = sigma_horizontal_m_s * base**0.4
    return (l_u_m, h_m, sigma_horizontal_m_s, sigma_w)


class WindModel:
    """The wind at the vehicle, advanced once per physics step.

    ``rng`` is used only for turbulence (nothing is drawn when turbulence is off); the normals are
    drawn in batches, which changes nothing about determinism: the same seed and the same sequence of
    calls give the same wind.
    """

    def __init__(self, config: WindConfig, rng: np.random.Generator) -> None:
        self.config = config
        self._rng = rng
        mn, me, _ = config.mean_ned_m_s
        h = math.hypot(mn, me)
        self._cos_dir, self._sin_dir = (mn / h, me / h) if h > 0.0 else (1.0, 0.0)
        self._turbulent = config.turbulence == "dryden" and config.turbulence_intensity_m_s > 0.0
        self.reset()

    def reset(self) -> None:
        """Back to the initial wind (filters at rest); the Generator is not reseeded."""
        self._zu = 0.0
        self._z1v = self._z2v = 0.0
        self._z1w = self._z2w = 0.0
        self._normals: list[float] = []
        self._ni = 0
        self._turb_ned: Vec3 = (0.0, 0.0, 0.0)
        self._wind: Vec3 = self.config.mean_ned_m_s

    @property
    def wind_ned_m_s(self) -> Vec3:
        """The wind (NED, m/s) of the last :meth:`update` (the mean before the first)."""
        return self._wind

    @property
    def turbulence_ned_m_s(self) -> Vec3:
        """The turbulence part of the last :meth:`update` (NED, m/s)."""
        return self._turb_ned

    def update(self, t_s: float, dt_s: float, height_m: float, vel_ned_m_s: Vec3) -> Vec3:
        """Advance the turbulence by ``dt_s`` and return the wind (NED, m/s) to hold over [t, t + dt].

        ``height_m`` is the height above ground (m, up); ``vel_ned_m_s`` the vehicle's velocity, which
        sets the speed through the turbulence field.
        """
        cfg = self.config
        wn, we, wd = cfg.mean_ned_m_s
        if self._turbulent:
            l_u, l_w, s_u, s_w = dryden_scales(height_m, cfg.turbulence_intensity_m_s)
            rn, re, rd = vel_ned_m_s[0] - wn, vel_ned_m_s[1] - we, vel_ned_m_s[2] - wd
            speed = max(MIN_CONVECTION_SPEED_M_S, math.sqrt(rn * rn + re * re + rd * rd))
            t_u = l_u / speed
            t_w = l_w / speed
            # the next three standard normals of the batch (this runs at the physics rate: no helper calls)
            i = self._ni
            if i + 3 > len(self._normals):
                self._normals = self._rng.standard_normal(_NORMAL_BATCH).tolist()
                i = 0
            nu, nv, nw = self._normals[i:i + 3]
            self._ni = i + 3
            k = 1.0 / math.sqrt(dt_s)
            # u: first order, exact ZOH propagation of z' = (eta - z) / T for the held eta.
            a = math.exp(-dt_s / t_u)
            zu = nu * k + (self._zu - nu * k) * a
            self._zu = zu
            # v (same T as u) and w: two identical first-order lags in cascade, exact ZOH. The exact step of
            # z1' = (u - z1)/T, z2' = (z1 - z2)/T over dt for constant u, with a = e^-x, x = dt/T, d1 = z1 - u:
            # z1 <- u + d1 a, z2 <- u + (z2 - u) a + d1 x a.
            u, x = nv * k, dt_s / t_u
            d1 = self._z1v - u
            z1v, z2v = u + d1 * a, u + (self._z2v - u) * a + d1 * x * a
            self._z1v, self._z2v = z1v, z2v
            aw = math.exp(-dt_s / t_w)
            u, x = nw * k, dt_s / t_w
            d1 = self._z1w - u
            z1w, z2w = u + d1 * aw, u + (self._z2w - u) * aw + d1 * x * aw
            self._z1w, self._z2w = z1w, z2w
            tu = s_u * math.sqrt(2.0 * t_u) * zu
            tv = s_u * math.sqrt(t_u) * (_SQRT3 * z1v + (1.0 - _SQRT3) * z2v)
            tw = s_w * math.sqrt(t_w) * (_SQRT3 * z1w + (1.0 - _SQRT3) * z2w)
            c, s = self._cos_dir, self._sin_dir
            self._turb_ned = (c * tu - s * tv, s * tu + c * tv, tw)
            wn += self._turb_ned[0]
            we += self._turb_ned[1]
            wd += tw
        for g in cfg.gusts:
            gn, ge, gd = g.velocity_ned_m_s(t_s)
            wn += gn
            we += ge
            wd += gd
        self._wind = (wn, we, wd)
        return self._wind
