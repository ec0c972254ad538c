"""The mixer (paper III.C): collective thrust and body torques -> four motor thrusts -> motor commands.

Allocation. Rotor ``i`` at ``(x_i, y_i, z_i)`` FRD pushes ``f_i >= 0`` along -z FRD and its drag reaction
turns the body by ``yaw_sign_i * (k_m / k_f) * f_i`` about +z FRD (:mod:`autopilot.model.vehicle`). So

    thrust  =  sum f_i
    tau_x   = -sum y_i f_i          (a rotor on the right lifts the right side: roll left, negative)
    tau_y   =  sum x_i f_i          (a rotor in front lifts the nose: pitch up, positive)
    tau_z   =  sum yaw_sign_i (k_m / k_f) f_i

which is the paper's X-configuration table (III.C) written from the airframe's own motor positions, spin
directions and index order instead of hand-signed rows. The 4x4 matrix is inverted once, at construction.
Thrust ~ speed^2 is kept: each thrust becomes a command through :meth:`Airframe.thrust_to_command` (the
paper's linear speed simplification is not needed).

Limits and desaturation priority (PX4 / ArduPilot practice; the order the issue asks for):
  1. roll and pitch authority: the roll/pitch part of the allocation is kept whole if it fits between the
     per-motor limits at some collective (without yaw); otherwise it is scaled down (keeping the torque
     direction) to the largest part that fits;
  2. collective thrust: shifted (along the pure-thrust column) to the value nearest the demand for which
     every motor can stay within [f_min, f_max] with some fraction (0..1) of the yaw demand;
  3. yaw: then the largest fraction of the demanded yaw that fits at that collective.
When the whole demand fits it is the exact inverse of the allocation (round trip to rounding error).
``f_min`` is 0 (no negative thrust) or the idle thrust when ``MOT_IDLE`` > 0; ``f_max`` is the rotor's
thrust at full speed. :class:`~autopilot.model.types.Saturation` reports every channel whose achieved value
differs from the demand, and ``MixerOutput.achieved`` is the wrench the thrusts really make.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from autopilot.model.params import ParamSpec, ParamStore
from autopilot.model.types import NO_SATURATION, MixerOutput, Saturation, Wrench
from autopilot.model.vehicle import Airframe

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("MOT_IDLE", 0.05, 0.0, 0.3, "command",
              "Motor command (0..1 of full speed) each armed motor keeps at least (idle spin)"),
)

_sqrt = math.sqrt

_REL_TOL = 1e-9
"""Relative tolerance under which an achieved channel counts as delivered (not saturated)."""


class MixerError(ValueError):
    """A non-finite wrench was given to the mixer; names the field and value."""


class Mixer:
    """Quad-X allocation with limits, desaturation priority and a saturation report.

    ``params`` (optional) supplies ``MOT_IDLE``; it is re-read whenever ``params.version`` changes.
    Without a store the idle command is ``MOT_IDLE``'s default.
    """

    def __init__(self, airframe: Airframe, params: ParamStore | None = None) -> None:
        if len(airframe.motors) != 4:
            raise MixerError(f"the mixer needs 4 motors, airframe {airframe.name!r} has {len(airframe.motors)}")
        self.airframe = airframe
        self._params = params
        self._params_version = -1
        km_over_kf = airframe.torque_coefficient_nm_per_rad2_s2 / airframe.thrust_coefficient_n_per_rad2_s2
        a = np.array([
            [1.0, 1.0, 1.0, 1.0],
            [-m.position_frd_m[1] for m in airframe.motors],
            [m.position_frd_m[0] for m in airframe.motors],
            [m.yaw_sign * km_over_kf for m in airframe.motors],
        ])
        if abs(np.linalg.det(a)) < 1e-12:
            raise MixerError(f"airframe {airframe.name!r}: the motor layout cannot make independent torques")
        inv = np.linalg.inv(a)
        self._a = tuple(tuple(float(v) for v in row) for row in a)
        # columns of the inverse: thrusts per unit thrust / roll / pitch / yaw demand
        self._col_t = tuple(float(v) for v in inv[:, 0])
        self._col_x = tuple(float(v) for v in inv[:, 1])
        self._col_y = tuple(float(v) for v in inv[:, 2])
        self._col_z = tuple(float(v) for v in inv[:, 3])
        if min(self._col_t) <= 0.0:
            raise MixerError(f"airframe {airframe.name!r}: pure thrust needs every rotor to push (check positions)")
        self._inv_ct = tuple(1.0 / v for v in self._col_t)
        self._inv_kf = 1.0 / airframe.thrust_coefficient_n_per_rad2_s2
        self._inv_wmax = 1.0 / airframe.motor_speed_max_rad_s
        self.thrust_max_n = airframe.motor_thrust_max_n
        """Largest thrust of one rotor (N)."""
        self.idle_command = PARAMS[0].default
        self.thrust_min_n = 0.0
        """Smallest thrust of one armed rotor (N): the idle thrust."""
        self._set_idle(PARAMS[0].default)
        self._sync()

    # ---- configuration ---------------------------------------------------------------------------------
    def _set_idle(self, idle_command: float) -> None:
        self.idle_command = idle_command
        w = self.airframe.command_to_speed_rad_s(idle_command)
        self.thrust_min_n = self.airframe.thrust_coefficient_n_per_rad2_s2 * w * w

    def _sync(self) -> None:
        p = self._params
        if p is not None and p.version != self._params_version:
            self._params_version = p.version
            self._set_idle(p.get("MOT_IDLE"))

    @property
    def allocation(self) -> tuple[tuple[float, ...], ...]:
        """Rows of the 4x4 matrix A with (thrust, tau_x, tau_y, tau_z) = A @ thrusts."""
        return self._a

    def wrench_from_thrusts(self, thrusts_n: tuple[float, float, float, float]) -> Wrench:
        """The wrench four rotor thrusts (motor index order) make."""
        a = self._a
        f0, f1, f2, f3 = thrusts_n
        return Wrench(
            thrust_n=a[0][0] * f0 + a[0][1] * f1 + a[0][2] * f2 + a[0][3] * f3,
            torque_frd_nm=(a[1][0] * f0 + a[1][1] * f1 + a[1][2] * f2 + a[1][3] * f3,
                           a[2][0] * f0 + a[2][1] * f1 + a[2][2] * f2 + a[2][3] * f3,
                           a[3][0] * f0 + a[3][1] * f1 + a[3][2] * f2 + a[3][3] * f3))

    # ---- the mix ---------------------------------------------------------------------------------------
    def mix(self, wrench: Wrench) -> MixerOutput:
        """Motor commands (0..1, motor index order) for a demanded wrench, desaturated by priority."""
        p = self._params
        if p is not None and p.version != self._params_version:
            self._sync()
        thrust = wrench.thrust_n
        tx, ty, tz = wrench.torque_frd_nm
        isfinite = math.isfinite
        if not (isfinite(thrust) and isfinite(tx) and isfinite(ty) and isfinite(tz)):
            raise MixerError(f"wrench must be finite, got thrust_n={thrust!r} torque_frd_nm={wrench.torque_frd_nm!r}")
        f_lo = self.thrust_min_n
        f_hi = self.thrust_max_n
        ct, cx, cy, cz = self._col_t, self._col_x, self._col_y, self._col_z
        # the exact inverse; kept whenever every motor is within its limits (the usual case)
        f0 = thrust * ct[0] + tx * cx[0] + ty * cy[0] + tz * cz[0]
        f1 = thrust * ct[1] + tx * cx[1] + ty * cy[1] + tz * cz[1]
        f2 = thrust * ct[2] + tx * cx[2] + ty * cy[2] + tz * cz[2]
        f3 = thrust * ct[3] + tx * cx[3] + ty * cy[3] + tz * cz[3]
        if f_lo <= f0 <= f_hi and f_lo <= f1 <= f_hi and f_lo <= f2 <= f_hi and f_lo <= f3 <= f_hi:
            # _command() four times, inlined (the 500 Hz path): thrust = k_f w^2, w = command * w_max
            k, r = self._inv_kf, self._inv_wmax
            c0 = _sqrt(f0 * k) * r if f0 > 0.0 else 0.0
            c1 = _sqrt(f1 * k) * r if f1 > 0.0 else 0.0
            c2 = _sqrt(f2 * k) * r if f2 > 0.0 else 0.0
            c3 = _sqrt(f3 * k) * r if f3 > 0.0 else 0.0
            return MixerOutput((c0 if c0 < 1.0 else 1.0, c1 if c1 < 1.0 else 1.0, c2 if c2 < 1.0 else 1.0,
                                c3 if c3 < 1.0 else 1.0), (f0, f1, f2, f3), wrench, NO_SATURATION)
        return self._desaturate(thrust, tx, ty, tz)

    def _command(self, thrust_n: float) -> float:
        """Airframe.thrust_to_command, inlined (thrust = k_f w^2, w = command * w_max)."""
        c = math.sqrt(thrust_n * self._inv_kf) * self._inv_wmax if thrust_n > 0.0 else 0.0
        return c if c < 1.0 else 1.0

    def _desaturate(self, thrust: float, tx: float, ty: float, tz: float) -> MixerOutput:
        """Some motor is past a limit: roll/pitch first, then the collective, then yaw (module docstring).

        With ``inv_i = 1 / ct_i`` every limit reads ``lo_i - m yb_i <= s <= hi_i - m yb_i`` for the collective
        ``s``, where ``lo_i = (f_lo - d_i) inv_i``, ``hi_i = (f_hi - d_i) inv_i``, ``yb_i = y_i inv_i``, ``d`` the
        (scaled) roll/pitch part and ``m`` the fraction of the yaw part ``y`` kept.
        """
        f_lo = self.thrust_min_n
        f_hi = self.thrust_max_n
        ct, cx, cy, cz, inv = self._col_t, self._col_x, self._col_y, self._col_z, self._inv_ct
        r = range(4)
        d = _scaled_roll_pitch(tx, ty, cx, cy, inv, f_lo, f_hi)
        lo = [(f_lo - d[i]) * inv[i] for i in r]
        hi = [(f_hi - d[i]) * inv[i] for i in r]
        y = [tz * cz[i] for i in r]
        yb = [y[i] * inv[i] for i in r]
        s, m = _collective_and_yaw(thrust, lo, hi, yb, _max_yaw_fraction(lo, hi, yb))
        f = [s * ct[i] + d[i] + m * y[i] for i in r]
        thrusts = (min(f_hi, max(f_lo, f[0])), min(f_hi, max(f_lo, f[1])),
                   min(f_hi, max(f_lo, f[2])), min(f_hi, max(f_lo, f[3])))
        achieved = self.wrench_from_thrusts(thrusts)
        ax, ay, az = achieved.torque_frd_nm
        t_tol = _REL_TOL * max(1.0, abs(thrust))
        q_tol = _REL_TOL * max(1e-3, abs(tx) + abs(ty) + abs(tz))
        saturation = Saturation(
            thrust_high=achieved.thrust_n < thrust - t_tol,
            thrust_low=achieved.thrust_n > thrust + t_tol,
            roll=abs(ax - tx) > q_tol,
            pitch=abs(ay - ty) > q_tol,
            yaw=abs(az - tz) > q_tol,
        )
        commands = (self._command(thrusts[0]), self._command(thrusts[1]), self._command(thrusts[2]),
                    self._command(thrusts[3]))
        return MixerOutput(commands=commands, thrusts_n=thrusts, achieved=achieved, saturation=saturation)


def _scaled_roll_pitch(tx: float, ty: float, cx: Sequence[float], cy: Sequence[float], inv: Sequence[float],
                       f_lo: float, f_hi: float) -> list[float]:
    """Step 1 of :meth:`Mixer._desaturate`: the roll/pitch part ``d`` of the motor thrusts, scaled down as far as
    needed for some collective to fit it."""
    r = range(4)
    # 1. roll/pitch part, scaled by k in [0, 1] so that some collective fits it (m = 0):
    #    need f_lo inv_i - k u_i <= f_hi inv_j - k u_j for all i, j (u = d inv)
    d = [tx * cx[i] + ty * cy[i] for i in r]
    u = [d[i] * inv[i] for i in r]
    k = 1.0
    eps = 1e-12 * max(abs(u[0]), abs(u[1]), abs(u[2]), abs(u[3]))    # slopes that differ by rounding only
    for i in r:
        for j in r:
            coef = u[j] - u[i]
            if coef > eps:
                rhs = f_hi * inv[j] - f_lo * inv[i]
                if k * coef > rhs:
                    k = max(0.0, rhs / coef)
    if k < 1.0:
        d = [k * v for v in d]
    return d


def _max_yaw_fraction(lo: list[float], hi: list[float], yb: list[float]) -> float:
    """Step 2: the largest yaw fraction for which some collective fits."""
    r = range(4)
    # lo_i - m yb_i <= hi_j - m yb_j
    m_feas = 1.0
    eps = 1e-12 * max(abs(yb[0]), abs(yb[1]), abs(yb[2]), abs(yb[3]))
    for i in r:
        for j in r:
            coef = yb[j] - yb[i]
            if coef > eps:
                rhs = hi[j] - lo[i]
                if m_feas * coef > rhs:
                    m_feas = max(0.0, rhs / coef)
    return m_feas


def _collective_and_yaw(thrust: float, lo: list[float], hi: list[float], yb: list[float],
                        m_feas: float) -> tuple[float, float]:
    """Steps 3 and 4: the collective ``s`` (the demand if reachable, else the nearest reachable one) and the yaw
    fraction ``m`` kept at it."""
    r = range(4)
    # 3. the collective: the demand itself if it fits with some m in [0, m_feas] ...
    m_a, m_b = 0.0, m_feas
    for i in r:
        if yb[i] > 0.0:
            m_b = min(m_b, (hi[i] - thrust) / yb[i])
            m_a = max(m_a, (lo[i] - thrust) / yb[i])
        elif yb[i] < 0.0:
            m_b = min(m_b, (lo[i] - thrust) / yb[i])
            m_a = max(m_a, (hi[i] - thrust) / yb[i])
        elif not lo[i] <= thrust <= hi[i]:
            m_a, m_b = 1.0, 0.0
    if m_a <= m_b + 1e-12:          # (a tolerance: at k < 1 the reachable set is a segment, m_a = m_b)
        s, m = thrust, max(m_a, m_b)
    else:
        # ... else the nearest reachable one: s_hi(m) = min_i(hi_i - m yb_i) is concave and
        # s_lo(m) = max_i(lo_i - m yb_i) convex, piecewise linear; their extremes over [0, m_feas] lie at the
        # ends or where two lines cross. T above s_hi(0) means it is above every reachable collective.
        too_high = thrust > min(hi)
        a_ = hi if too_high else lo
        cands = [0.0, m_feas]
        for i in r:
            for j in range(i + 1, 4):
                db = yb[i] - yb[j]
                if db != 0.0:
                    mc = (a_[i] - a_[j]) / db
                    if 0.0 < mc < m_feas:
                        cands.append(mc)
        if too_high:
            s = max(min(hi[i] - mc * yb[i] for i in r) for mc in cands)
        else:
            s = min(max(lo[i] - mc * yb[i] for i in r) for mc in cands)
        # 4. then as much yaw as fits at that collective
        m_lo, m = 0.0, m_feas
        for i in r:
            if yb[i] > 0.0:
                m = min(m, (hi[i] - s) / yb[i])
                m_lo = max(m_lo, (lo[i] - s) / yb[i])
            elif yb[i] < 0.0:
                m = min(m, (lo[i] - s) / yb[i])
                m_lo = max(m_lo, (hi[i] - s) / yb[i])
        m = max(m, m_lo, 0.0)      # m >= m_lo up to rounding: the collective was chosen reachable
    return s, m
