"""Geodetic positions <-> the room's local tangent plane (ENU), as PX4 converts them.

The ground station puts vehicles that report their frames' origins as latitude/longitude/altitude
(GPS_GLOBAL_ORIGIN, HOME_POSITION) into one world frame: east, north, up from the room's geodetic
reference. It converts with the projection PX4 itself uses between its local and global
positions (``lib/geo`` ``MapProjection``): azimuthal equidistant on a sphere of radius 6371 km,
centred on the reference; altitude is the reference's altitude plus ``up``. PX4 computes every
GLOBAL_POSITION_INT from its local position with this projection, so converting back with it
returns PX4's local positions exactly.

Error of this tangent plane against the WGS84 ellipsoid, at these distances: the sphere's radius
differs from the ellipsoid's radii of curvature by at most 0.6 % (at 47 deg N: 0.02 % north-south,
0.3 % east-west), i.e. up to 3 mm per metre of horizontal distance from the reference there (at
10 m, 3 cm; at 100 m, 0.3 m), and the same relative error on the distance between two vehicles; the projection itself is exact in distance from its centre and differs
from a plane by under 1e-9 relative within a kilometre; the Earth's curvature (a point 100 m
away lies 0.8 mm below the tangent plane) is left out of ``up``. The MAVLink integer fields add
their own quantisation: 1e-7 deg is 1.1 cm north and 0.75 cm east at 47 deg, altitude 1 mm. For a
room these are far below a GNSS fix's own error (metres; centimetres with RTK).

Pure functions of numbers (no numpy, no I/O); degrees and metres in, as named.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

EARTH_RADIUS_M = 6371000.0
"""The sphere PX4 projects on (CONSTANTS_RADIUS_OF_EARTH) [m]."""


@dataclass(frozen=True)
class GeodeticPoint:
    """A point on the Earth: latitude, longitude [deg, WGS84] and altitude above mean sea level [m]."""

    lat_deg: float
    lon_deg: float
    alt_m: float

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.lat_deg, self.lon_deg, self.alt_m)):
            raise ValueError("geodetic point: latitude, longitude and altitude must be finite")
        if not -90.0 < self.lat_deg < 90.0 or not -180.0 <= self.lon_deg <= 360.0:
            raise ValueError(f"geodetic point: latitude {self.lat_deg:g} or longitude {self.lon_deg:g} out of range")

    @classmethod
    def from_mavlink(cls, lat_e7: int, lon_e7: int, alt_mm: int) -> GeodeticPoint:
        """From MAVLink's integer fields: latitude, longitude [degE7], altitude [mm]."""
        return cls(lat_e7 * 1e-7, lon_e7 * 1e-7, alt_mm * 1e-3)


def to_enu(point: GeodeticPoint, reference: GeodeticPoint) -> tuple[float, float, float]:
    """East, north, up [m] of ``point`` in the tangent plane at ``reference``."""
    lat0, lat = math.radians(reference.lat_deg), math.radians(point.lat_deg)
    d_lon = math.radians(point.lon_deg - reference.lon_deg)
    cos_c = math.sin(lat0) * math.sin(lat) + math.cos(lat0) * math.cos(lat) * math.cos(d_lon)
    c = math.acos(min(1.0, max(-1.0, cos_c)))  # angular distance from the reference
    k = c / math.sin(c) if c > 0.0 else 1.0
    north = k * (math.cos(lat0) * math.sin(lat) - math.sin(lat0) * math.cos(lat) * math.cos(d_lon))
    east = k * math.cos(lat) * math.sin(d_lon)
    return east * EARTH_RADIUS_M, north * EARTH_RADIUS_M, point.alt_m - reference.alt_m


def from_enu(east_m: float, north_m: float, up_m: float, reference: GeodeticPoint) -> GeodeticPoint:
    """The point ``east_m``, ``north_m``, ``up_m`` [m] from ``reference`` (inverse of :func:`to_enu`)."""
    lat0, lon0 = math.radians(reference.lat_deg), math.radians(reference.lon_deg)
    x, y = north_m / EARTH_RADIUS_M, east_m / EARTH_RADIUS_M
    c = math.hypot(x, y)
    if c == 0.0:
        return GeodeticPoint(reference.lat_deg, reference.lon_deg, reference.alt_m + up_m)
    sin_c, cos_c = math.sin(c), math.cos(c)
    lat = math.asin(cos_c * math.sin(lat0) + x * sin_c * math.cos(lat0) / c)
    lon = lon0 + math.atan2(y * sin_c, c * math.cos(lat0) * cos_c - x * math.sin(lat0) * sin_c)
    return GeodeticPoint(math.degrees(lat), math.degrees(lon), reference.alt_m + up_m)


def distance_m(a: GeodeticPoint, b: GeodeticPoint) -> float:
    """Horizontal distance [m] between two points (great circle on PX4's sphere)."""
    east, north, _ = to_enu(b, a)
    return math.hypot(east, north)


__all__ = ["EARTH_RADIUS_M", "GeodeticPoint", "distance_m", "from_enu", "to_enu"]
