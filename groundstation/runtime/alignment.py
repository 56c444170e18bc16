"""One world frame for two vehicles whose odometry comes in frames of their own.

Every PX4 vehicle reports its local position from the origin where its estimator started, so two
vehicles booted side by side both say "near (0, 0, 0)". ``fly`` with state from odometry puts
them into the world frame (ENU, the mission's frame) with one rigid transform per vehicle,
``world = Rz(yaw) local + offset``, chosen by ``frames.alignment`` (:class:`FramesConfig`):

* ``global_origin``: each vehicle's origin from GPS_GLOBAL_ORIGIN (else what HOME_POSITION
  implies), converted to the tangent plane at the room's reference (:mod:`groundstation.geodesy`);
  no rotation (PX4's local frames are north-aligned);
* ``offsets``: the config's fixed offsets and yaws (``frames.offsets``);
* ``shared``: identity for both (EKF2 fed by one motion-capture system, external vision only);
* ``auto`` (default): ``global_origin`` when both vehicles report an origin within
  ``frames.origin_timeout_s`` (requested with MAV_CMD_REQUEST_MESSAGE when not heard), else
  ``shared``.

Motion capture as the state source is one frame already (:data:`MOCAP`). The transforms apply
where odometry becomes :class:`VehicleState` (:class:`groundstation.runtime.sources.OdometrySource`);
the control core never sees a local frame. Commanded headings go back the other way
(:meth:`FrameTransform.command_to_vehicle`): a vehicle whose frame is rotated by ``yaw`` gets
``yaw_world - yaw``; roll and pitch are relative to the heading and stay as they are.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from groundstation.config import FrameAlignment, FramesConfig
from groundstation.core.quaternion import quat_multiply, quat_normalize
from groundstation.core.types import VehicleCommand, VehicleState
from groundstation.geodesy import GeodeticPoint, to_enu
from groundstation.link.errors import LinkError
from groundstation.link.telemetry import global_origin, home_position
from groundstation.link.vehicle import VehicleLink

GPS_GLOBAL_ORIGIN_ID = 49
HOME_POSITION_ID = 242


@dataclass(frozen=True)
class FrameTransform:
    """One vehicle's local frame in the world frame: ``world = Rz(yaw_rad) local + offset_m``.

    Attributes:
        offset_m: the local origin in the world frame [m; ENU].
        yaw_rad: rotation of the local frame about world z [rad, counter-clockwise].
    """

    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw_rad: float = 0.0

    @property
    def is_identity(self) -> bool:
        return self.yaw_rad == 0.0 and self.offset_m == (0.0, 0.0, 0.0)

    def _rotate(self, v: np.ndarray) -> np.ndarray:
        if self.yaw_rad == 0.0:
            return np.array(v, dtype=float)  # per axis: a NaN (not reported) stays in its axis
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]], dtype=float)

    def apply(self, state: VehicleState) -> VehicleState:
        """The state in the world frame (same time stamp)."""
        if self.is_identity:
            return state
        pos = self._rotate(np.asarray(state.pos_m, dtype=float)) + np.asarray(self.offset_m)
        vel = self._rotate(np.asarray(state.vel_m_s, dtype=float))
        yaw = _wrap(state.yaw_rad + self.yaw_rad)
        quat = state.quat_wxyz
        if quat is not None and self.yaw_rad != 0.0:
            half = 0.5 * self.yaw_rad
            quat = quat_normalize(
                quat_multiply(np.array([math.cos(half), 0.0, 0.0, math.sin(half)]), np.asarray(quat, dtype=float))
            )
        return VehicleState(state.t_s, pos, vel, yaw, quat)

    def command_to_vehicle(self, cmd: VehicleCommand) -> VehicleCommand:
        """A command of the world frame in the vehicle's own frame (only the heading changes)."""
        if self.yaw_rad == 0.0:
            return cmd
        return replace(cmd, yaw_rad=_wrap(cmd.yaw_rad - self.yaw_rad))


IDENTITY = FrameTransform()


@dataclass(frozen=True)
class Alignment:
    """How the two vehicles' states were put into the world frame, and whether that worked.

    Attributes:
        method: ``"mocap"``, ``"shared"``, ``"global_origin"`` or ``"offsets"``.
        transforms: vehicle 0's and vehicle 1's local frame in the world frame.
        text: for the operator and the flight log.
        problem: why no usable alignment was found (the pre-flight checks then refuse), or None.
    """

    method: str
    transforms: tuple[FrameTransform, FrameTransform]
    text: str
    problem: str | None = None

    def apply(self, states: Sequence[VehicleState | None]) -> tuple[VehicleState | None, VehicleState | None]:
        out = [None if s is None else t.apply(s) for s, t in zip(states, self.transforms, strict=True)]
        return (out[0], out[1])


MOCAP = Alignment("mocap", (IDENTITY, IDENTITY), "motion capture: both vehicles measured in one frame")


def _wrap(angle_rad: float) -> float:
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def _fmt(v: Sequence[float]) -> str:
    return "(" + ", ".join(f"{c:.2f}" for c in v) + ") m"


def reference_point(cfg: FramesConfig) -> GeodeticPoint:
    """The room's geodetic reference (the world frame's origin)."""
    return GeodeticPoint(cfg.reference_lat_deg, cfg.reference_lon_deg, cfg.reference_alt_m)


def shared(reason: str = "") -> Alignment:
    """Both local frames are the world frame."""
    text = "shared frame: both vehicles' local frames taken as the world frame"
    return Alignment("shared", (IDENTITY, IDENTITY), text + (f" ({reason})" if reason else ""))


def from_offsets(cfg: FramesConfig, names: Sequence[str]) -> Alignment:
    """The config's fixed offsets (``frames.offsets``)."""
    transforms = [FrameTransform(o.position_m, math.radians(o.yaw_deg)) for o in cfg.offsets]
    parts = [
        f"{n} at {_fmt(o.position_m)}" + (f", yaw {o.yaw_deg:g} deg" if o.yaw_deg else "")
        for n, o in zip(names, cfg.offsets, strict=True)
    ]
    return Alignment("offsets", (transforms[0], transforms[1]), "offsets from the config: " + "; ".join(parts))


def from_origins(
    origins: Sequence[GeodeticPoint], cfg: FramesConfig, names: Sequence[str], sources: Sequence[str] = ()
) -> Alignment:
    """Each vehicle's local origin in the tangent plane at the room's reference (no rotation)."""
    ref = reference_point(cfg)
    offsets = [to_enu(o, ref) for o in origins]
    transforms = (FrameTransform(offsets[0]), FrameTransform(offsets[1]))
    via = f" ({', '.join(sorted(set(sources)))})" if sources else ""
    text = (
        f"global origins{via} in the tangent plane at {ref.lat_deg:.7f}, {ref.lon_deg:.7f}, {ref.alt_m:g} m: "
        + "; ".join(f"{n} local origin at {_fmt(o)}" for n, o in zip(names, offsets, strict=True))
    )
    far = [
        f"{n}'s origin is {math.hypot(o[0], o[1]):.0f} m from the room's reference"
        for n, o in zip(names, offsets, strict=True)
        if math.hypot(o[0], o[1]) > cfg.max_origin_distance_m
    ]
    problem = None
    if far:
        problem = (
            "; ".join(far) + f" (more than frames.max_origin_distance_m = {cfg.max_origin_distance_m:g} m): "
            "set frames.reference_lat_deg / _lon_deg / _alt_m to the room's origin"
        )
    return Alignment("global_origin", transforms, text, problem)


def link_origin(link: VehicleLink) -> tuple[GeodeticPoint | None, str]:
    """The vehicle's local origin as last reported, and from which message."""
    origin = global_origin(link.latest("GPS_GLOBAL_ORIGIN"))
    if origin is not None:
        return origin, "GPS_GLOBAL_ORIGIN"
    home = home_position(link.latest("HOME_POSITION"))
    if home is not None:
        return home.origin(), "HOME_POSITION"
    return None, ""


async def wait_origin(link: VehicleLink, timeout_s: float) -> tuple[GeodeticPoint | None, str]:
    """The vehicle's origin: as heard, else requested (GPS_GLOBAL_ORIGIN, then HOME_POSITION, by
    MAV_CMD_REQUEST_MESSAGE) and waited for up to ``timeout_s``; (None, "") if the vehicle refuses
    both requests or stays silent."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    origin = link_origin(link)
    if origin[0] is not None:
        return origin
    refused = 0
    for msg_id in (GPS_GLOBAL_ORIGIN_ID, HOME_POSITION_ID):
        remaining = deadline - loop.time()
        if remaining <= 0:
            break
        try:
            await asyncio.wait_for(link.request_message(msg_id), remaining)
        except (TimeoutError, LinkError):  # refused (no such origin) or unanswered
            refused += 1
        origin = link_origin(link)
        if origin[0] is not None:
            return origin
    while refused < 2 and loop.time() < deadline:
        origin = link_origin(link)
        if origin[0] is not None:
            return origin
        await asyncio.sleep(0.02)
    return link_origin(link)


async def resolve(cfg: FramesConfig, links: Sequence[VehicleLink], names: Sequence[str]) -> Alignment:
    """The alignment ``frames.alignment`` asks for, from what the vehicles report."""
    if cfg.alignment is FrameAlignment.SHARED:
        return shared("frames.alignment: shared")
    if cfg.alignment is FrameAlignment.OFFSETS:
        return from_offsets(cfg, names)
    results = await asyncio.gather(*(wait_origin(link, cfg.origin_timeout_s) for link in links))
    origins = [o for o, _ in results]
    sources = [src for _, src in results]
    if all(o is not None for o in origins):
        return from_origins([o for o in origins if o is not None], cfg, names, sources)
    missing = [n for n, o in zip(names, origins, strict=True) if o is None]
    if cfg.alignment is FrameAlignment.GLOBAL_ORIGIN:
        problem = (
            f"frames.alignment: global_origin, but {', '.join(missing)} reported no GPS_GLOBAL_ORIGIN or "
            f"HOME_POSITION within {cfg.origin_timeout_s:g} s (no GNSS fix? use offsets or shared)"
        )
        return Alignment("global_origin", (IDENTITY, IDENTITY), "no global origins", problem)
    if len(missing) == len(names):
        return shared("auto: no vehicle reports a global origin")
    return shared(f"auto: only {', '.join(n for n in names if n not in missing)} reports a global origin")


class FrameAligner:
    """Resolves the alignment in the background once the links are up (:func:`resolve`)."""

    def __init__(self, cfg: FramesConfig, links: Sequence[VehicleLink], names: Sequence[str]) -> None:
        self.alignment: Alignment | None = None
        self._task = asyncio.get_running_loop().create_task(self._run(cfg, links, names), name="frame alignment")

    async def _run(self, cfg: FramesConfig, links: Sequence[VehicleLink], names: Sequence[str]) -> None:
        try:
            self.alignment = await resolve(cfg, links, names)
        except Exception as exc:  # never leave the flight waiting: refuse it with the reason
            self.alignment = Alignment("none", (IDENTITY, IDENTITY), "no alignment", f"frame alignment failed: {exc!r}")

    async def close(self) -> None:
        self._task.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await self._task


__all__ = [
    "IDENTITY",
    "MOCAP",
    "Alignment",
    "FrameAligner",
    "FrameTransform",
    "command_to_vehicle",
    "frames_text",
    "from_offsets",
    "from_origins",
    "link_origin",
    "reference_point",
    "resolve",
    "shared",
    "source_alignment",
    "wait_origin",
]


def source_alignment(source: object) -> Alignment | None:
    """The alignment of a state source (None: not known, or a source without one)."""
    alignment = getattr(source, "alignment", None)
    return alignment if isinstance(alignment, Alignment) else None


def command_to_vehicle(source: object, index: int, cmd: VehicleCommand) -> VehicleCommand:
    """Vehicle ``index``'s command in its own frame (unchanged without an alignment)."""
    alignment = source_alignment(source)
    return cmd if alignment is None else alignment.transforms[index].command_to_vehicle(cmd)


def frames_text(source: object) -> str:
    """What the operator and the flight log are told about the frames."""
    alignment = source_alignment(source)
    return "frames: " + ("not aligned" if alignment is None else f"{alignment.method}: {alignment.text}")
