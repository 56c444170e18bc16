"""From a motion-capture system's coordinates to our ENU world, configured and never guessed.

OptiTrack Motive streams y-up by default (x, y up, z); which horizontal axis is our east (world
+x) depends on how the ground plane was set, so it must be configured. Presets:

* ``optitrack_yup``: up = mocap +y; ``east_axis`` one of ``+x -x +z -z``;
* ``zup``: up = mocap +z (Motive set to z-up, Vicon, Qualisys); ``east_axis`` one of ``+x -x +y -y``;
* ``matrix``: an explicit rotation ``M`` (9 numbers, row-major) with ``p_enu = M p_mocap``;
* ``quaternion``: the same rotation as ``(w, x, y, z)``.

North completes a right-handed frame (``north = up x east``). Positions: ``p = M p_mocap + origin_offset_m``.

Orientations: a rigid body's local axes are the mocap world axes at the moment it was created
(Motive's default), so the same rotation applies on both sides: ``R = M R_mocap M^T Rz(yaw_offset)``.
Create each rigid body with the vehicle level and its nose along our east (then
``yaw_offset_deg = 0``), or give the heading it had at creation in ``yaw_offset_deg``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike

from groundstation.core.quaternion import (
    is_rotation_matrix,
    quat_conjugate,
    quat_from_euler,
    quat_from_matrix,
    quat_multiply,
    quat_normalize,
    quat_to_matrix,
)
from groundstation.core.validation import number, numbers, text, validate_fields

from .types import BodyPose

_AXES = {
    "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0),
    "-z": (0.0, 0.0, -1.0),
}


class FramePreset(str, Enum):
    OPTITRACK_YUP = "optitrack_yup"
    ZUP = "zup"
    MATRIX = "matrix"
    QUATERNION = "quaternion"


@dataclass(frozen=True)
class MocapFrameConfig:
    """How mocap coordinates map into world ENU (see module docstring).

    Attributes:
        preset: ``optitrack_yup``, ``zup``, ``matrix`` or ``quaternion`` (required).
        east_axis: for the presets: the mocap axis that points along our east (world +x).
        matrix: for ``matrix``: 9 numbers, row-major, ``p_enu = M p_mocap``.
        quat_wxyz: for ``quaternion``: the rotation mocap -> ENU.
        origin_offset_m: ENU position of the mocap origin in our world [m].
    """

    preset: FramePreset
    east_axis: str = ""
    matrix: tuple[float, ...] = ()
    quat_wxyz: tuple[float, ...] = ()
    origin_offset_m: tuple[float, float, float] = numbers((0.0, 0.0, 0.0), length=3)

    def __post_init__(self) -> None:
        preset = FramePreset(self.preset)
        object.__setattr__(self, "preset", preset)
        validate_fields(self)
        if preset in (FramePreset.OPTITRACK_YUP, FramePreset.ZUP):
            allowed = ("+x", "-x", "+z", "-z") if preset == FramePreset.OPTITRACK_YUP else ("+x", "-x", "+y", "-y")
            if self.east_axis not in allowed:
                raise ValueError(
                    f"east_axis: required for preset {preset.value}: which mocap axis points east "
                    f"(world +x), one of {', '.join(allowed)}; got {self.east_axis!r}"
                )
        elif preset == FramePreset.MATRIX:
            if len(self.matrix) != 9 or not all(math.isfinite(float(v)) for v in self.matrix):
                raise ValueError(f"matrix: need 9 finite numbers (row-major), got {len(self.matrix)}")
            if not is_rotation_matrix(np.array(self.matrix, dtype=float).reshape(3, 3), tol=1e-4):
                raise ValueError("matrix: not a rotation (must be orthonormal with determinant +1)")
        elif preset == FramePreset.QUATERNION:
            q = np.array(self.quat_wxyz, dtype=float)
            if q.shape != (4,) or not np.all(np.isfinite(q)) or abs(np.linalg.norm(q) - 1.0) > 1e-3:
                raise ValueError(f"quat_wxyz: need a unit quaternion (w, x, y, z), got {self.quat_wxyz}")


@dataclass(frozen=True)
class RigidBodyConfig:
    """A streamed rigid body we use.

    Attributes:
        id: the mocap system's rigid-body id (Motive "Streaming ID"); used by NatNet only.
        name: our name for it: ``"vehicle0"``, ``"vehicle1"``, ``"payload"``.
        yaw_offset_deg: our heading (ENU yaw) of the body when its rigid body was created.
        mocap_name: the name the mocap system streams (Vicon subject, QTM 6DOF body, VRPN
            tracker, Motive asset), for the sources that match by name (``LibMocapSource``);
            empty: the streamed name is ``name``.
    """

    id: int = number(ge=0)
    name: str = text()
    yaw_offset_deg: float = number(0.0)
    mocap_name: str = ""

    @property
    def streamed_name(self) -> str:
        """The name to match in a source that identifies bodies by name."""
        return self.mocap_name or self.name

    def __post_init__(self) -> None:
        validate_fields(self)


def world_from_mocap_matrix(config: MocapFrameConfig) -> np.ndarray:
    """The rotation ``M`` (``p_enu = M p_mocap``) a config describes."""
    if config.preset == FramePreset.MATRIX:
        return np.array(config.matrix, dtype=float).reshape(3, 3)
    if config.preset == FramePreset.QUATERNION:
        return quat_to_matrix(quat_normalize(np.array(config.quat_wxyz, dtype=float)))
    up = np.array(_AXES["+y"] if config.preset == FramePreset.OPTITRACK_YUP else _AXES["+z"])
    east = np.array(_AXES[config.east_axis])
    north = np.cross(up, east)
    return np.vstack([east, north, up])  # rows: mocap coordinates of our E, N, U axes


class MocapTransform:
    """Applies a :class:`MocapFrameConfig` to positions and orientations."""

    def __init__(self, world_from_mocap: ArrayLike, origin_offset_m: ArrayLike = (0.0, 0.0, 0.0)) -> None:
        m = np.asarray(world_from_mocap, dtype=float)
        if not is_rotation_matrix(m, tol=1e-4):
            raise ValueError("world_from_mocap: not a rotation matrix")
        self.matrix = m
        self.offset_m = np.asarray(origin_offset_m, dtype=float)
        self._q = quat_from_matrix(m)
        self._q_inv = quat_conjugate(self._q)
        # the float path (pose_f): the same numbers as plain floats
        self._m_f = tuple(float(v) for v in m.reshape(9))
        self._offset_f = tuple(float(v) for v in self.offset_m.reshape(3))
        self._q_f = tuple(float(v) for v in self._q)
        self._yaw_q_f: dict[float, tuple[float, float, float, float]] = {}

    @classmethod
    def from_config(cls, config: MocapFrameConfig) -> MocapTransform:
        return cls(world_from_mocap_matrix(config), config.origin_offset_m)

    def position(self, pos_mocap: ArrayLike) -> np.ndarray:
        """``p_enu = M p_mocap + origin_offset_m`` [m]."""
        p: np.ndarray = self.matrix @ np.asarray(pos_mocap, dtype=float) + self.offset_m
        return p

    def orientation(self, quat_mocap_wxyz: ArrayLike, yaw_offset_rad: float = 0.0) -> np.ndarray:
        """Body (as created in the mocap) -> mocap world quaternion -> body FLU -> ENU quaternion."""
        q = quat_multiply(quat_multiply(self._q, quat_normalize(np.asarray(quat_mocap_wxyz, dtype=float))), self._q_inv)
        if yaw_offset_rad:
            q = quat_multiply(q, quat_from_euler(0.0, 0.0, yaw_offset_rad))
        return quat_normalize(q)

    def pose(self, pos_mocap: ArrayLike, quat_mocap_wxyz: ArrayLike, yaw_offset_rad: float = 0.0) -> BodyPose:
        """:meth:`position` and :meth:`orientation` of one body (computed by :meth:`pose_f`)."""
        x, y, z = (float(v) for v in np.asarray(pos_mocap, dtype=float).reshape(3))
        qw, qx, qy, qz = (float(v) for v in np.asarray(quat_mocap_wxyz, dtype=float).reshape(4))
        return self.pose_f(x, y, z, qw, qx, qy, qz, yaw_offset_rad)

    def pose_f(
        self, x: float, y: float, z: float, qw: float, qx: float, qy: float, qz: float, yaw_offset_rad: float = 0.0
    ) -> BodyPose:
        """:meth:`pose` on plain floats: mocap position [m] and quaternion ``(w, x, y, z)``; the
        same operations as :meth:`position` and :meth:`orientation` in the same order, without
        numpy until the two result arrays (a frame's bodies cost ~60 us less).

        Raises:
            ValueError: for a zero or non-finite quaternion (as ``quat_normalize``).
        """
        m0, m1, m2, m3, m4, m5, m6, m7, m8 = self._m_f
        o0, o1, o2 = self._offset_f
        pos = np.array((m0 * x + m1 * y + m2 * z + o0, m3 * x + m4 * y + m5 * z + o1, m6 * x + m7 * y + m8 * z + o2))
        bw, bx, by, bz = _normalized(qw, qx, qy, qz)
        aw, ax, ay, az = self._q_f
        # a * b (a: the mocap -> ENU rotation), then * conj(a)
        w = aw * bw - ax * bx - ay * by - az * bz
        i = aw * bx + ax * bw + ay * bz - az * by
        j = aw * by - ax * bz + ay * bw + az * bx
        k = aw * bz + ax * by - ay * bx + az * bw
        cx, cy, cz = -ax, -ay, -az
        w, i, j, k = (
            w * aw - i * cx - j * cy - k * cz,
            w * cx + i * aw + j * cz - k * cy,
            w * cy - i * cz + j * aw + k * cx,
            w * cz + i * cy - j * cx + k * aw,
        )
        if yaw_offset_rad:
            yq = self._yaw_q_f.get(yaw_offset_rad)
            if yq is None:
                yw, yx, yy, yz = (float(v) for v in quat_from_euler(0.0, 0.0, yaw_offset_rad))
                yq = self._yaw_q_f[yaw_offset_rad] = (yw, yx, yy, yz)
            yw, yx, yy, yz = yq
            w, i, j, k = (
                w * yw - i * yx - j * yy - k * yz,
                w * yx + i * yw + j * yz - k * yy,
                w * yy - i * yz + j * yw + k * yx,
                w * yz + i * yy - j * yx + k * yw,
            )
        return BodyPose(pos_m=pos, quat_wxyz=np.array(_normalized(w, i, j, k)))


def _normalized(w: float, x: float, y: float, z: float) -> tuple[float, float, float, float]:
    """``quat_normalize`` on floats: unit, ``w >= 0``; ValueError for a zero or non-finite input."""
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not math.isfinite(n) or n < _MIN_NORM:
        raise ValueError(f"quat_wxyz: {[w, x, y, z]} must be finite and non-zero")
    w, x, y, z = w / n, x / n, y / n, z / n
    return (-w, -x, -y, -z) if w < 0.0 else (w, x, y, z)


_MIN_NORM = 1e-9
"""The smallest quaternion norm ``quat_normalize`` accepts (as in :mod:`groundstation.core.quaternion`)."""
