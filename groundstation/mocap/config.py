"""The motion-capture configuration, without any network client: what the config files describe.

:class:`NatNetConfig` (our OptiTrack NatNet client), :class:`LibMocapConfig` (Vicon, Qualisys,
VRPN, OptiTrack, mock through the ``motioncapture`` package; :data:`LIBMOCAP_SYSTEMS`),
:class:`MocapTimestamps`, and the frame and rigid-body settings of :mod:`groundstation.mocap.transform`
(:class:`FramePreset`, :class:`MocapFrameConfig`, :class:`RigidBodyConfig`), re-exported here.

This module imports neither ``natnet`` nor ``motioncapture`` (they are the optional extra
``groundstation[mocap]``), so :mod:`groundstation.config` can read every config file without them.
The sources themselves are in :mod:`groundstation.mocap.natnet_source` and
:mod:`groundstation.mocap.libmocap_source`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum

from groundstation.core.validation import number, positive, validate_fields

from .transform import FramePreset, MocapFrameConfig, RigidBodyConfig

# -- NatNet ---------------------------------------------------------------------------------------


class MocapTimestamps(str, Enum):
    """Which time a NatNet frame's ``t_s`` is (see :mod:`groundstation.mocap.natnet_source`)."""

    RECEIVE = "receive"
    """Local receive time minus the server-reported latency (our monotonic clock)."""
    SERVER = "server"
    """The frame's own timestamp [s] (Motive's clock, or simulation time)."""


@dataclass(frozen=True)
class NatNetConfig:
    """Where the NatNet server is and how to listen.

    Attributes:
        server_address: Motive's IP address.
        command_port, data_port: Motive's ports, 1..65535 (defaults 1510 / 1511).
        local_address: our interface: bound for unicast, used to join the group for multicast.
        multicast: Motive's transmission type (multicast is Motive's default).
        multicast_address: Motive's multicast group.
        connect_timeout_s: how long ``connect`` waits for the server info [s].
        keepalive_s: unicast keep-alive period [s].
        timestamps: see :class:`MocapTimestamps`.
        request_model_definitions: ask for rigid-body names (logged and checked against config).
    """

    server_address: str = "127.0.0.1"
    command_port: int = number(1510, gt=0, lt=65536)
    data_port: int = number(1511, gt=0, lt=65536)
    local_address: str = "0.0.0.0"
    multicast: bool = False
    multicast_address: str = "239.255.42.99"
    connect_timeout_s: float = positive(3.0)
    keepalive_s: float = positive(1.0)
    timestamps: MocapTimestamps = MocapTimestamps.RECEIVE
    request_model_definitions: bool = True

    def __post_init__(self) -> None:
        validate_fields(self)


# -- motioncapture (libmotioncapture) -------------------------------------------------------------

LIBMOCAP_SYSTEMS = ("optitrack", "vicon", "qualisys", "vrpn", "mock")
"""The motioncapture backends we use (``motioncapture.connect``'s first argument)."""

DEFAULT_PORTS = {"optitrack": 1510, "vicon": 801, "qualisys": 22222, "vrpn": 3883}
"""The port each SDK uses when none is given (Qualisys: the base port, see libmocap_source)."""

FREEZES_WITHOUT_SERVER = ("vicon", "optitrack")
"""Backends whose ``motioncapture.connect`` freezes the whole process when no server answers."""

MOCK_NAME_MAX = 99
"""Longest rigid-body name of the mock backend (it scans names into a ``char[100]``)."""

_RESERVED_OPTIONS = ("hostname", "port", "port_command")


@dataclass(frozen=True)
class LibMocapConfig:
    """Which motion-capture system motioncapture should talk to.

    Attributes:
        system: ``optitrack``, ``vicon``, ``qualisys``, ``vrpn`` or ``mock`` (:data:`LIBMOCAP_SYSTEMS`).
        hostname: the server (IP address or name; required except for ``mock``).
        port: the server's port, 0 for the SDK's default (:data:`DEFAULT_PORTS`; Qualisys: the
            base port). Vicon and VRPN get it as ``hostname:port``, Qualisys as ``port``,
            OptiTrack as ``port_command``.
        options: further motioncapture options, strings (e.g. ``interface_ip`` for optitrack;
            ``rigid_bodies`` and ``frequency`` for mock, see :func:`mock_rigid_bodies`).
        probe: check the server answers before ``connect`` (see libmocap_source). Cannot be
            switched off for vicon and optitrack, whose ``connect`` would freeze the process.
        probe_timeout_s: how long the probe waits [s].
        connect_timeout_s: how long ``connect`` may take in its thread [s] (see libmocap_source).
        stop_timeout_s: how long ``close`` waits for the reader thread [s] (it returns at the next
            frame).
    """

    system: str
    hostname: str = ""
    port: int = 0
    options: Mapping[str, str] = field(default_factory=dict)
    probe: bool = True
    probe_timeout_s: float = positive(2.0)
    connect_timeout_s: float = positive(8.0)
    stop_timeout_s: float = positive(2.0)

    def __post_init__(self) -> None:
        if self.system not in LIBMOCAP_SYSTEMS:
            raise ValueError(f"system: one of {', '.join(LIBMOCAP_SYSTEMS)}, got {self.system!r}")
        if self.system != "mock":
            if not self.hostname:
                raise ValueError(f"hostname: required for {self.system}")
            if ":" in self.hostname or any(c.isspace() for c in self.hostname):
                raise ValueError(
                    f"hostname: a host name or IPv4 address (the port goes in `port`), got {self.hostname!r}"
                )
        top = 65534 if self.system == "qualisys" else 65535  # Qualisys: base port, the SDK uses base + 1
        if not 0 <= self.port <= top:
            raise ValueError(f"port: 0 (the SDK's default) or 1..{top}, got {self.port}")
        for k, v in self.options.items():
            if not isinstance(k, str) or not isinstance(v, str):
                raise ValueError(f"options: keys and values must be strings, got {k!r}: {v!r}")
            if k in _RESERVED_OPTIONS:
                raise ValueError(f"options: {k!r} is set from hostname/port, not from options")
        if self.system == "mock" and "frequency" in self.options:
            f = self.options["frequency"]
            if not f.isdigit() or int(f) <= 0:
                raise ValueError(f"options: mock frequency must be a positive integer [Hz], got {f!r}")
        if self.system == "mock":
            for part in filter(None, self.options.get("rigid_bodies", "").split(";")):
                name = part.partition("(")[0]
                if not name or len(name) > MOCK_NAME_MAX or not part.endswith(")"):
                    raise ValueError(
                        f"options: mock rigid_bodies entry {part[:40]!r}: want name(x,y,z,qw,qx,qy,qz), "
                        f"name 1..{MOCK_NAME_MAX} characters"
                    )
        if not self.probe and self.system in FREEZES_WITHOUT_SERVER:
            raise ValueError(
                f"probe: cannot be off for {self.system} (motioncapture's connect would "
                "freeze the whole process if the server does not answer)"
            )
        validate_fields(self)

    @property
    def effective_port(self) -> int:
        return self.port or DEFAULT_PORTS.get(self.system, 0)

    @property
    def probe_address(self) -> tuple[str, str, int] | None:
        """``(protocol, host, port)`` the probe checks, or None (mock, or probe off)."""
        if self.system == "mock" or not self.probe:
            return None
        if self.system == "optitrack":
            return ("natnet", self.hostname, self.effective_port)
        if self.system == "qualisys":
            return ("tcp", self.hostname, self.effective_port + 1)
        return ("tcp", self.hostname, self.effective_port)

    def sdk_options(self) -> dict[str, str]:
        """The dict handed to ``motioncapture.connect``."""
        cfg = dict(self.options)
        if self.system == "mock":
            return cfg
        host = self.hostname
        if self.system in ("vicon", "vrpn") and self.port:
            host = f"{host}:{self.port}"
        cfg["hostname"] = host
        if self.system == "qualisys" and self.port:
            cfg["port"] = str(self.port)
        if self.system == "optitrack" and self.port:
            cfg["port_command"] = str(self.port)
        return cfg

    def describe(self) -> str:
        return "mock" if self.system == "mock" else f"{self.system} at {self.hostname}:{self.effective_port}"


def mock_rigid_bodies(poses: Mapping[str, tuple[Sequence[float], Sequence[float]]]) -> str:
    """The mock backend's ``rigid_bodies`` option: ``{name: (position_m, quat_wxyz)}`` in the mocap's
    own frame -> ``"name(x,y,z,qw,qx,qy,qz);..."``. The mock streams these poses, unchanging."""
    parts = []
    for name, (pos, q) in poses.items():
        if not name or len(name) > MOCK_NAME_MAX or any(c in name for c in "();,"):
            raise ValueError(f"mock rigid body name {name!r}: 1..{MOCK_NAME_MAX} characters, none of ( ) ; ,")
        values = [float(v) for v in (*pos, *q)]
        if len(values) != 7 or not all(math.isfinite(v) for v in values):
            raise ValueError(f"mock rigid body {name!r}: need 3 finite position and 4 quaternion numbers")
        parts.append(f"{name}({','.join(f'{v:.9g}' for v in values)})")
    return ";".join(parts)


__all__ = [
    "DEFAULT_PORTS",
    "LIBMOCAP_SYSTEMS",
    "FramePreset",
    "LibMocapConfig",
    "MocapFrameConfig",
    "MocapTimestamps",
    "NatNetConfig",
    "RigidBodyConfig",
    "mock_rigid_bodies",
]
