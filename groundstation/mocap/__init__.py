"""Motion-capture input: frames in our ENU world from OptiTrack NatNet, from Vicon, Qualisys, VRPN
(and OptiTrack, a mock) through the ``motioncapture`` package, a replay or a mock.

The network clients ``natnet`` and ``motioncapture`` are the optional extra
``groundstation[mocap]``: importing this package imports neither; a source imports its client when
it connects and raises :class:`MocapPackageMissing` (a :class:`MocapConnectError`) saying
``pip install "groundstation[mocap]"`` when it is missing. The configuration alone is
:mod:`groundstation.mocap.config`.

``MocapForwarder`` (groundstation.runtime.forward) sends each vehicle its own pose over MAVLink.
See docs/link.md ("Motion capture").
"""

from .config import LIBMOCAP_SYSTEMS, LibMocapConfig, MocapTimestamps, NatNetConfig, mock_rigid_bodies
from .libmocap_source import LibMocapSource, LibMocapStats
from .natnet_source import NatNetSource
from .replay import MockSource, ReplaySource
from .transform import FramePreset, MocapFrameConfig, MocapTransform, RigidBodyConfig, world_from_mocap_matrix
from .types import BodyPose, MocapConnectError, MocapFrame, MocapPackageMissing, MocapSource, SourceStats

__all__ = [
    "LIBMOCAP_SYSTEMS",
    "BodyPose",
    "FramePreset",
    "LibMocapConfig",
    "LibMocapSource",
    "LibMocapStats",
    "MocapConnectError",
    "MocapFrame",
    "MocapFrameConfig",
    "MocapPackageMissing",
    "MocapSource",
    "MocapTimestamps",
    "MocapTransform",
    "MockSource",
    "NatNetConfig",
    "NatNetSource",
    "ReplaySource",
    "RigidBodyConfig",
    "SourceStats",
    "mock_rigid_bodies",
    "world_from_mocap_matrix",
]
