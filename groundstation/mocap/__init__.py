"""Motion-capture input: frames in our ENU world from OptiTrack NatNet, from Vicon, Qualisys, VRPN
(and OptiTrack, a mock) through the ``motioncapture`` package, a replay or a mock.

``MocapForwarder`` (groundstation.runtime.forward) sends each vehicle its own pose over MAVLink.
See docs/link.md ("Motion capture").
"""

from .libmocap_source import LibMocapConfig, LibMocapSource, LibMocapStats, mock_rigid_bodies
from .natnet_source import MocapConnectError, MocapTimestamps, NatNetConfig, NatNetSource
from .replay import MockSource, ReplaySource
from .transform import FramePreset, MocapFrameConfig, MocapTransform, RigidBodyConfig, world_from_mocap_matrix
from .types import BodyPose, MocapFrame, MocapSource, SourceStats

__all__ = [
    "BodyPose",
    "FramePreset",
    "LibMocapConfig",
    "LibMocapSource",
    "LibMocapStats",
    "MockSource",
    "MocapConnectError",
    "MocapFrame",
    "MocapFrameConfig",
    "MocapSource",
    "MocapTimestamps",
    "MocapTransform",
    "NatNetConfig",
    "NatNetSource",
    "ReplaySource",
    "RigidBodyConfig",
    "SourceStats",
    "mock_rigid_bodies",
    "world_from_mocap_matrix",
]
