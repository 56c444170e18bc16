"""Motion-capture input: frames in our ENU world from OptiTrack NatNet, a replay or a mock.

``MocapForwarder`` (groundstation.mocap.forward) sends each vehicle its own pose over MAVLink.
See docs/link.md ("Motion capture").
"""

from .natnet_source import MocapConnectError, MocapTimestamps, NatNetConfig, NatNetSource
from .replay import MockSource, ReplaySource
from .transform import FramePreset, MocapFrameConfig, MocapTransform, RigidBodyConfig, world_from_mocap_matrix
from .types import BodyPose, MocapFrame, MocapSource, SourceStats

__all__ = [
    "BodyPose",
    "FramePreset",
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
    "world_from_mocap_matrix",
]
