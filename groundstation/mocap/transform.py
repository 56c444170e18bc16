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
        return BodyPose(pos_m=self.position(pos_mocap), quat_wxyz=self.orientation(quat_mocap_wxyz, yaw_offset_rad))
