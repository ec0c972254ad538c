"""Unit factors of the MAVLink wire formats, defined once (issue 8: "constants defined once").

Each name says which way it converts: ``DEG_PER_DEG_E7`` turns a degE7 integer into degrees,
``DEG_E7_PER_DEG`` the other way. Pure constants, no imports.
"""

from __future__ import annotations

DEG_PER_DEG_E7 = 1e-7
"""Degrees per degE7 unit (HIL_STATE_QUATERNION, HIL_GPS, MISSION_ITEM_INT lat/lon)."""
DEG_E7_PER_DEG = 10_000_000
"""degE7 units per degree (an exact integer: the mission codec rounds ``deg * DEG_E7_PER_DEG``)."""
M_PER_MM = 1e-3
"""Metres per millimetre (HIL altitudes)."""
M_S_PER_CM_S = 1e-2
"""m/s per cm/s (HIL velocities)."""
M_PER_CM = 1e-2
"""Metres per centimetre (HIL_GPS eph/epv)."""
PA_PER_HPA = 100.0
"""Pascal per hectopascal (HIL_SENSOR abs_pressure)."""
