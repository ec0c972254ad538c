"""The vehicle's model of the world: conventions, records, the airframe and the parameter store.

- :mod:`.frames`: NED/FRD, quaternions (w, x, y, z, body to world), geodetic conversions.
- :mod:`.units`: the wire formats' unit factors (degE7, mm, cm/s, hPa), each defined once, named by direction.
- :mod:`.types`: the typed records passed between stages (vehicle state, setpoints, wrenches).
- :mod:`.vehicle`: the airframe description (``airframes/*.toml``: mass, inertia, geometry, motor order).
- :mod:`.params`: parameter declarations (name, unit, default, range) and the store.
- :mod:`.vehicle_setup`: the setup facts under PX4's names (airframe id, sensor calibration ids, stick input).

The bottom of the flight stack: may import only the standard library and numpy; every other package may
import it (``sitl`` too: the airframe and frame conventions are facts both sides share, stated once here).
"""
