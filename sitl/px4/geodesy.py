"""Local <-> global positions as PX4 converts them: the azimuthal equidistant projection on a sphere.

PX4 turns its local NED position into latitude/longitude with ``lib/geo``'s map projection
(``MapProjection::reproject``), centred on the EKF2 origin, on a sphere of radius
``CONSTANTS_RADIUS_OF_EARTH`` = 6371 km; altitude is the origin's altitude minus local ``z``.
This simulator does the same, so GLOBAL_POSITION_INT = GPS_GLOBAL_ORIGIN + local position as
PX4 computes it. The room (the physics world) has one geodetic reference; each vehicle's origin
is the projection of its local origin's world position from that reference.

Written for the simulator alone (``sitl/`` imports nothing from the ground station, whose
:mod:`groundstation.geodesy` is the independent counterpart the loopback tests cross-check).
"""

from __future__ import annotations

import math

EARTH_RADIUS_M = 6371000.0
"""PX4's CONSTANTS_RADIUS_OF_EARTH [m]."""


def reproject(lat0_deg: float, lon0_deg: float, north_m: float, east_m: float) -> tuple[float, float]:
    """Latitude, longitude [deg] of the point ``north_m``, ``east_m`` from (lat0, lon0)."""
    lat0 = math.radians(lat0_deg)
    lon0 = math.radians(lon0_deg)
    x = north_m / EARTH_RADIUS_M
    y = east_m / EARTH_RADIUS_M
    c = math.hypot(x, y)
    if c == 0.0:
        return lat0_deg, lon0_deg
    sin_c, cos_c = math.sin(c), math.cos(c)
    lat = math.asin(cos_c * math.sin(lat0) + x * sin_c * math.cos(lat0) / c)
    lon = lon0 + math.atan2(y * sin_c, c * math.cos(lat0) * cos_c - x * math.sin(lat0) * sin_c)
    return math.degrees(lat), math.degrees(lon)


def project(lat0_deg: float, lon0_deg: float, lat_deg: float, lon_deg: float) -> tuple[float, float]:
    """North, east [m] of (lat, lon) from (lat0, lon0) (the inverse of :func:`reproject`)."""
    lat0, lat = math.radians(lat0_deg), math.radians(lat_deg)
    d_lon = math.radians(lon_deg - lon0_deg)
    arg = math.sin(lat0) * math.sin(lat) + math.cos(lat0) * math.cos(lat) * math.cos(d_lon)
    c = math.acos(min(1.0, max(-1.0, arg)))
    k = c / math.sin(c) if abs(c) > 0.0 else 1.0
    north = k * (math.cos(lat0) * math.sin(lat) - math.sin(lat0) * math.cos(lat) * math.cos(d_lon)) * EARTH_RADIUS_M
    east = k * math.cos(lat) * math.sin(d_lon) * EARTH_RADIUS_M
    return north, east


def to_mavlink(lat_deg: float, lon_deg: float, alt_m: float) -> tuple[int, int, int]:
    """Latitude, longitude [degE7] and altitude [mm] as the MAVLink integer fields."""
    return int(round(lat_deg * 1e7)), int(round(lon_deg * 1e7)), int(round(alt_m * 1000.0))
