"""A flight as Foxglove messages: an MCAP file next to the CSV log, and the mapping shared with the
live view (:mod:`groundstation.log.foxglove_live`).

One control-cycle row (the columns of :func:`groundstation.log.records.control_columns`, plus the
simulator's tensions; columns are looked up by name, unknown ones are ignored) becomes Foxglove
messages with the standard ``foxglove.*`` schemas (protobuf) and JSON channels to plot:

* every row: ``/tf`` (``foxglove.FrameTransforms``: ``world`` -> ``vehicle0``, ``vehicle1``,
  ``payload``, ``payload_desired``), ``/vehicle0/pose``, ``/vehicle1/pose``, ``/payload/pose``,
  ``/payload/desired_pose`` (``foxglove.PoseInFrame`` in ``world``), and the JSON ``/errors``
  (desired - actual payload), ``/status`` (clocks, phase), ``/formation`` (q, q_des),
  ``/commands`` (``cmd{i}_*``), ``/parameters`` (``theta{i}_*``), ``/tensions`` (if logged);
* ``/scene`` (``foxglove.SceneUpdate``: vehicles as cubes, the bar as a cylinder, the cables as lines
  from vehicle i to bar end i), at most ``scene_rate_hz`` of log time;
* ``/plan`` (``foxglove.SceneUpdate``: the planned payload path so far), every ``PLAN_PERIOD_S``;
* ``/events`` (``foxglove.Log``): the operator events.

The table of channels is in docs/operator-tools.md (section Foxglove).

Frames: ``world`` is ENU, z up (Foxglove's convention too). A vehicle frame is FLU with the ZYX
Euler angles of the row. The ``payload`` frame has its x axis along the bar from end 0 (vehicle 0's
cable, the paper's x_1) to end 1, i.e. the rotation ``Rz(yaw) Ry(-pitch)``: the logged bar pitch is
positive when end 1 is higher. JSON keys keep the unit suffix of their column (``x_m``, ``roll_rad``).

Log times are the row's plan clock ``t_s`` in nanoseconds, 0 at the start of the flight (a row or
event before 0 moves the origin to it), never decreasing; no wall clock enters the messages. A row
whose pose is not measured (NaN, e.g. no payload in the mocap) gets no pose, transform or scene
object for that body; JSON values that are NaN are written as ``null``.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from groundstation.core.params import PayloadGeometry
from groundstation.log.flightlog import Column

if TYPE_CHECKING:  # foxglove is imported when a sink is made, not with this module
    import foxglove

DEFAULT_BAR_LENGTH_M = PayloadGeometry().bar_length_m
"""Bar length used when no geometry is given [m]."""

SCENE_RATE_HZ = 30.0
"""Default bound of the ``/scene`` rate [Hz of log time]."""

PLAN_PERIOD_S = 2.0
"""Period of the ``/plan`` path message [s of log time]."""

PLAN_SPACING_M = 0.05
"""Minimum spacing of the points of the planned path [m]."""

PLAN_MAX_POINTS = 20_000
"""The planned path stops growing at this many points."""

MCAP_FLUSH_PERIOD_S = 1.0
"""The MCAP writer closes a chunk at least this often [s of log time]: a crash loses at most that."""

_WARNING_WORDS = ("fail", "lost", "abort", "timeout", "warn")
_ERROR_WORDS = ("crash", "kill", "error", "exception")
_SCENE_IDS = ("vehicle0", "vehicle1", "payload")


@dataclass(frozen=True)
class _Body:
    """Column indices of a body's position (x, y, z) and ZYX Euler angles (an angle not logged:
    None, taken as 0); ``pitch_sign`` -1 for the bar (its pitch is positive with end 1 up)."""

    frame: str
    pos: tuple[int, int, int]
    roll: int | None
    pitch: int | None
    yaw: int | None
    pitch_sign: float = 1.0


@dataclass(frozen=True)
class _Field:
    """One JSON value: ``group`` (None: top level), key, column index, description."""

    group: str | None
    key: str
    index: int
    description: str


class _JsonTopic:
    """A JSON channel whose message is a fixed layout of row values, formatted from a template:
    ``t_s`` with 9 significant digits, the others with 6 (as the CSV), ``null`` for NaN."""

    def __init__(self, topic: str, title: str, fields: Sequence[_Field]) -> None:
        self.topic = topic
        self.title = title
        self.fields = tuple(fields)
        skeleton: dict[str, Any] = {}
        for f in self.fields:
            (skeleton if f.group is None else skeleton.setdefault(f.group, {}))[f.key] = f.index
        order: list[int] = []

        def mark(node: dict[str, Any]) -> dict[str, Any]:
            out: dict[str, Any] = {}
            for k, v in node.items():
                if isinstance(v, dict):
                    out[k.replace("%", "%%")] = mark(v)
                else:
                    order.append(v)
                    out[k.replace("%", "%%")] = _MARK_T if k == "t_s" and node is skeleton else _MARK
            return out

        self.template = (
            json.dumps(mark(skeleton), separators=(",", ":"))
            .replace(f'"{_MARK}"', "%.6g")
            .replace(f'"{_MARK_T}"', "%.9g")
        )
        self.order = tuple(order)

    def schema(self) -> dict[str, Any]:
        props: dict[str, Any] = {}
        for f in self.fields:
            value = {"type": ["number", "null"], "description": f.description}
            if f.group is None:
                props[f.key] = value
            else:
                props.setdefault(f.group, {"type": "object", "properties": {}})["properties"][f.key] = value
        return {"title": self.title, "type": "object", "properties": props}

    def message(self, row: Sequence[float]) -> str:
        """The JSON text of this topic's values in ``row``."""
        return _format_json(self.template, [float(row[i]) for i in self.order])


_MARK = "@@value@@"
_MARK_T = "@@time@@"


def _format_json(template: str, values: list[float]) -> str:
    """``template % values`` with ``%.Ng`` placeholders; NaN and infinities become ``null``."""
    total = sum(values)
    if total - total == 0.0:  # no NaN, no infinity (a sum that overflows takes the slow path)
        return template % tuple(values)
    slow = re.sub(r"%\.\d+g", "%s", template)
    return slow % tuple(repr(v) if math.isfinite(v) else "null" for v in values)


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def _quat_xyzw(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of ``Rz(yaw) Ry(pitch) Rx(roll)`` (Foxglove's order)."""
    cr, sr = math.cos(roll / 2.0), math.sin(roll / 2.0)
    cp, sp = math.cos(pitch / 2.0), math.sin(pitch / 2.0)
    cy, sy = math.cos(yaw / 2.0), math.sin(yaw / 2.0)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


class _Layout:
    """Where each signal is in a row, looked up once by column name."""

    def __init__(self, columns: Sequence[Column]) -> None:
        self.names = tuple(c.name for c in columns)
        idx = {c.name: i for i, c in enumerate(columns)}
        desc = {c.name: c.description for c in columns}
        if "t_s" not in idx:
            raise ValueError("Foxglove log: the columns have no t_s")
        self.t = idx["t_s"]

        def triple(prefix: str) -> tuple[int, int, int] | None:
            x, y, z = (idx.get(f"{prefix}_{a}_m") for a in "xyz")
            return (x, y, z) if x is not None and y is not None and z is not None else None

        self.bodies: list[_Body] = []
        for i in range(2):
            pos = triple(f"v{i}")
            if pos is not None:
                self.bodies.append(
                    _Body(
                        f"vehicle{i}",
                        pos,
                        idx.get(f"v{i}_roll_rad"),
                        idx.get(f"v{i}_pitch_rad"),
                        idx.get(f"v{i}_yaw_rad"),
                    )
                )
        for name, prefix in (("payload", "payload"), ("payload_desired", "payload_des")):
            pos = triple(prefix)
            if pos is not None:
                self.bodies.append(
                    _Body(
                        name, pos, None, idx.get(f"{prefix}_pitch_rad"), idx.get(f"{prefix}_yaw_rad"), pitch_sign=-1.0
                    )
                )
        self.body = {b.frame: b for b in self.bodies}

        def field(group: str | None, key: str, name: str) -> _Field:
            return _Field(group, key, idx[name], desc[name])

        status = [field(None, n, n) for n in ("mission_t_s", "phase_1") if n in idx]
        formation = [
            field("q_des", n.removeprefix("q_des_"), n)
            if n.startswith("q_des_")
            else field("q", n.removeprefix("q_"), n)
            for n in self.names
            if n.startswith("q_")
        ]
        commands, parameters = [], []
        for i in range(2):
            commands += [field(f"vehicle{i}", n[len(f"cmd{i}_") :], n) for n in self.names if n.startswith(f"cmd{i}_")]
            parameters += [
                field(f"vehicle{i}", n[len(f"theta{i}_") :].removesuffix("_1"), n)
                for n in self.names
                if n.startswith(f"theta{i}_")
            ]
        tensions = [
            field(None, n, n)
            for n in self.names
            if (n.startswith("tension") and n.endswith("_n")) or n == "payload_mass_kg"
        ]
        stamp = [field(None, "t_s", "t_s")]  # the plan clock first in every message
        self.json_topics = tuple(
            _JsonTopic(topic, title, stamp + fields)
            for topic, title, fields in (
                ("/status", "groundstation.Status", status),
                ("/formation", "groundstation.Formation", formation),
                ("/commands", "groundstation.Commands", commands),
                ("/parameters", "groundstation.Parameters", parameters),
                ("/tensions", "groundstation.Tensions", tensions),
            )
            if fields
        )
        self.err_norm = idx.get("payload_error_norm_m")


_ERRORS_SCHEMA: dict[str, Any] = {
    "title": "groundstation.Errors",
    "type": "object",
    "properties": {
        "t_s": {"type": "number", "description": "plan clock [s]"},
        **{f"{a}_m": {"type": ["number", "null"], "description": f"desired - actual payload {a} [m]"} for a in "xyz"},
        "norm_m": {"type": ["number", "null"], "description": "|desired - actual payload position| [m]"},
        "yaw_rad": {"type": ["number", "null"], "description": "desired - actual bar yaw, wrapped [rad]"},
        "pitch_rad": {"type": ["number", "null"], "description": "desired - actual bar pitch [rad]"},
    },
}
_ERRORS_TEMPLATE = (
    "{" + ",".join(f'"{k}":' + ("%.9g" if k == "t_s" else "%.6g") for k in _ERRORS_SCHEMA["properties"]) + "}"
)


class FoxglovePublisher:
    """Turns rows and events into Foxglove messages on channels of one ``foxglove.Context``.

    Shared by :class:`McapSink` (the context writes an MCAP file) and
    :class:`groundstation.log.foxglove_live.FoxgloveLiveSink` (the context feeds a WebSocket
    server). ``only_subscribed``: build a message only when a sink listens to its channel (live).
    """

    def __init__(
        self,
        columns: Sequence[Column],
        context: foxglove.Context,
        *,
        geometry: PayloadGeometry | None = None,
        scene_rate_hz: float = SCENE_RATE_HZ,
        only_subscribed: bool = False,
    ) -> None:
        import foxglove
        import foxglove.channels as fc
        import foxglove.messages as fm

        self._m = fm
        self.layout = _Layout(columns)
        self.bar_length_m = geometry.bar_length_m if geometry is not None else DEFAULT_BAR_LENGTH_M
        self._scene_period_ns = int(1e9 / scene_rate_hz) if scene_rate_hz > 0 else 0
        self._only_subscribed = only_subscribed
        self._origin_ns: int | None = None
        self._last_ns = 0
        self._next_scene_ns = 0
        self._next_plan_ns = 0
        self._plan_last: tuple[float, float, float] | None = None
        self._plan_points: list[Any] = []  # foxglove Point3s, each built once
        ctx = context
        self.tf = fc.FrameTransformsChannel("/tf", context=ctx)
        self.poses = {b.frame: fc.PoseInFrameChannel(_pose_topic(b.frame), context=ctx) for b in self.layout.bodies}
        self.scene = fc.SceneUpdateChannel("/scene", context=ctx)
        self.plan = fc.SceneUpdateChannel("/plan", context=ctx)
        self.events = fc.LogChannel("/events", context=ctx)
        self.errors = (
            foxglove.Channel("/errors", schema=_ERRORS_SCHEMA, context=ctx)
            if "payload" in self.layout.body and "payload_desired" in self.layout.body
            else None
        )
        self.json = [(t, foxglove.Channel(t.topic, schema=t.schema(), context=ctx)) for t in self.layout.json_topics]
        self._white = fm.Color(r=0.9, g=0.9, b=0.9, a=1.0)
        self._colors = {
            "vehicle0": fm.Color(r=0.1, g=0.5, b=1.0, a=1.0),
            "vehicle1": fm.Color(r=1.0, g=0.4, b=0.1, a=1.0),
            "payload": fm.Color(r=0.9, g=0.8, b=0.1, a=1.0),
            "plan": fm.Color(r=0.2, g=0.9, b=0.3, a=0.8),
        }

    # -- time -------------------------------------------------------------------------------------
    def log_time_ns(self, t_s: float) -> int:
        """Log time [ns] of plan-clock time ``t_s`` [s]: from 0, never decreasing."""
        t_ns = round(t_s * 1e9) if math.isfinite(t_s) else self._last_ns + (self._origin_ns or 0)
        if self._origin_ns is None:
            self._origin_ns = min(0, t_ns)
        self._last_ns = max(self._last_ns, t_ns - self._origin_ns)
        return self._last_ns

    @property
    def last_log_time_ns(self) -> int:
        """The latest log time published [ns]."""
        return self._last_ns

    def _stamp(self, ns: int) -> Any:
        return self._m.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)

    def _wants(self, channel: Any) -> bool:
        return not self._only_subscribed or bool(channel.has_sinks())

    # -- rows -------------------------------------------------------------------------------------
    def publish_row(self, row: Sequence[float]) -> None:
        """Publish one control cycle, values in the order of the columns."""
        lay = self.layout
        if len(row) != len(lay.names):
            raise ValueError(f"Foxglove log: row has {len(row)} values for {len(lay.names)} columns")
        ns = self.log_time_ns(float(row[lay.t]))
        m = self._m
        stamp = self._stamp(ns)
        poses = {b.frame: p for b in lay.bodies if (p := _pose(b, row)) is not None}
        if poses and self._wants(self.tf):
            self.tf.log(
                m.FrameTransforms(
                    transforms=[
                        m.FrameTransform(
                            timestamp=stamp,
                            parent_frame_id="world",
                            child_frame_id=f,
                            translation=m.Vector3(x=p[0], y=p[1], z=p[2]),
                            rotation=m.Quaternion(x=p[3], y=p[4], z=p[5], w=p[6]),
                        )
                        for f, p in poses.items()
                    ]
                ),
                log_time=ns,
            )
        for f, p in poses.items():
            pose_channel = self.poses[f]
            if self._wants(pose_channel):
                pose_channel.log(m.PoseInFrame(timestamp=stamp, frame_id="world", pose=_fox_pose(m, p)), log_time=ns)
        if self.errors is not None and self._wants(self.errors):
            self.errors.log(self._errors(row), log_time=ns)
        for topic, ch in self.json:
            if self._wants(ch):
                ch.log(topic.message(row), log_time=ns)
        des = poses.get("payload_desired")
        if (
            des is not None
            and len(self._plan_points) < PLAN_MAX_POINTS
            and (self._plan_last is None or math.dist(self._plan_last, des[:3]) >= PLAN_SPACING_M)
        ):
            self._plan_last = (des[0], des[1], des[2])
            self._plan_points.append(m.Point3(x=des[0], y=des[1], z=des[2]))
        if ns >= self._next_scene_ns:  # at most one per slot of the scene period
            self._next_scene_ns = next_slot(ns, self._scene_period_ns)
            if self._wants(self.scene):
                self.scene.log(self._scene(poses, stamp), log_time=ns)
        if ns >= self._next_plan_ns and self._plan_points:
            self._next_plan_ns = next_slot(ns, int(PLAN_PERIOD_S * 1e9))
            if self._wants(self.plan):
                self.plan.log(self._plan_update(stamp), log_time=ns)

    def publish_event(self, t_s: float, text: str) -> None:
        """Publish an operator event as a ``foxglove.Log`` on ``/events``."""
        ns = self.log_time_ns(float(t_s))
        m = self._m
        low = text.lower()
        level = (
            m.LogLevel.Error
            if any(w in low for w in _ERROR_WORDS)
            else m.LogLevel.Warning
            if any(w in low for w in _WARNING_WORDS)
            else m.LogLevel.Info
        )
        self.events.log(m.Log(timestamp=self._stamp(ns), level=level, message=text, name="groundstation"), log_time=ns)

    def _errors(self, row: Sequence[float]) -> str:
        lay = self.layout
        act, des = lay.body["payload"], lay.body["payload_desired"]
        e = [float(row[d]) - float(row[a]) for d, a in zip(des.pos, act.pos)]
        norm = float(row[lay.err_norm]) if lay.err_norm is not None else math.sqrt(sum(x * x for x in e))
        yaw = (
            _wrap(float(row[des.yaw]) - float(row[act.yaw]))
            if des.yaw is not None and act.yaw is not None
            else math.nan
        )
        pitch = (
            float(row[des.pitch]) - float(row[act.pitch])
            if des.pitch is not None and act.pitch is not None
            else math.nan
        )
        return _format_json(_ERRORS_TEMPLATE, [float(row[lay.t]), *e, norm, yaw, pitch])

    def _scene(self, poses: dict[str, tuple[float, ...]], stamp: Any) -> Any:
        m = self._m
        entities = []
        for i in range(2):
            p = poses.get(f"vehicle{i}")
            if p is not None:
                entities.append(
                    m.SceneEntity(
                        timestamp=stamp,
                        frame_id="world",
                        id=f"vehicle{i}",
                        cubes=[
                            m.CubePrimitive(
                                pose=_fox_pose(m, p),
                                size=m.Vector3(x=0.3, y=0.3, z=0.08),
                                color=self._colors[f"vehicle{i}"],
                            )
                        ],
                    )
                )
        bar = poses.get("payload")
        if bar is not None:
            ends = self.bar_ends(bar)
            # A cylinder's axis is its z: turn the payload frame's x axis (the bar) onto it.
            axis_pose = _fox_pose(m, bar[:3] + _quat_mul(bar[3:], (0.0, math.sqrt(0.5), 0.0, math.sqrt(0.5))))
            lines = []
            for i in range(2):
                v = poses.get(f"vehicle{i}")
                if v is not None:
                    lines.append(
                        m.LinePrimitive(
                            type=m.LinePrimitiveLineType.LineStrip,
                            thickness=0.01,
                            points=[
                                m.Point3(x=v[0], y=v[1], z=v[2]),
                                m.Point3(x=ends[i][0], y=ends[i][1], z=ends[i][2]),
                            ],
                            color=self._white,
                        )
                    )
            entities.append(
                m.SceneEntity(
                    timestamp=stamp,
                    frame_id="world",
                    id="payload",
                    cylinders=[
                        m.CylinderPrimitive(
                            pose=axis_pose,
                            size=m.Vector3(x=0.03, y=0.03, z=self.bar_length_m),
                            bottom_scale=1.0,
                            top_scale=1.0,
                            color=self._colors["payload"],
                        )
                    ],
                    lines=lines,
                )
            )
        # A body not measured now: remove its old object rather than show it where it was.
        shown = {"vehicle0", "vehicle1", "payload"} & poses.keys()
        deletions = [
            m.SceneEntityDeletion(timestamp=stamp, type=m.SceneEntityDeletionType.MatchingId, id=i)
            for i in _SCENE_IDS
            if i not in shown
        ]
        return m.SceneUpdate(entities=entities, deletions=deletions)

    def _plan_update(self, stamp: Any) -> Any:
        m = self._m
        line = m.LinePrimitive(
            type=m.LinePrimitiveLineType.LineStrip,
            thickness=0.01,
            color=self._colors["plan"],
            points=self._plan_points,
        )
        return m.SceneUpdate(entities=[m.SceneEntity(timestamp=stamp, frame_id="world", id="plan", lines=[line])])

    def bar_ends(
        self, payload_pose: tuple[float, ...]
    ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Bar ends 0 and 1 [m] of a payload pose ``(x, y, z, qx, qy, qz, qw)``: centre -+ L/2 u."""
        x, y, z, qx, qy, qz, qw = payload_pose
        # u = R e_x, first column of the rotation matrix of (qx, qy, qz, qw).
        u = (1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy + qz * qw), 2.0 * (qx * qz - qy * qw))
        h = self.bar_length_m / 2.0
        return ((x - h * u[0], y - h * u[1], z - h * u[2]), (x + h * u[0], y + h * u[1], z + h * u[2]))


def next_slot(ns: int, period_ns: int) -> int:
    """Start [ns] of the period slot after the one holding ``ns`` (``period_ns`` 0: ``ns`` itself)."""
    return (ns // period_ns + 1) * period_ns if period_ns > 0 else ns


def _pose_topic(frame: str) -> str:
    return {"payload_desired": "/payload/desired_pose"}.get(frame, f"/{frame}/pose")


def _pose(body: _Body, row: Sequence[float]) -> tuple[float, ...] | None:
    """``(x, y, z, qx, qy, qz, qw)`` of a body in ``world``, or None when not measured (NaN)."""
    ix, iy, iz = body.pos
    x, y, z = float(row[ix]), float(row[iy]), float(row[iz])
    roll = float(row[body.roll]) if body.roll is not None else 0.0
    pitch = body.pitch_sign * float(row[body.pitch]) if body.pitch is not None else 0.0
    yaw = float(row[body.yaw]) if body.yaw is not None else 0.0
    total = x + y + z + roll + pitch + yaw
    if total - total != 0.0:  # a NaN (not measured) or an infinity
        return None
    return (x, y, z, *_quat_xyzw(roll, pitch, yaw))


def _fox_pose(m: Any, p: Sequence[float]) -> Any:
    return m.Pose(position=m.Vector3(x=p[0], y=p[1], z=p[2]), orientation=m.Quaternion(x=p[3], y=p[4], z=p[5], w=p[6]))


def _quat_mul(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float, float]:
    """Hamilton product of two ``(x, y, z, w)`` quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


class McapSink:
    """A LogSink writing a flight as ``flight.mcap`` (see the module docstring for the content).

    ``path``: the MCAP file (overwritten if it exists). ``geometry``: the bar length for the scene
    (default 1.45 m). The file is complete after :meth:`close`; before, every second of log time
    is flushed as a finished chunk, so a killed process loses at most the last second.
    """

    def __init__(
        self,
        path: Path,
        columns: Sequence[Column],
        *,
        geometry: PayloadGeometry | None = None,
        scene_rate_hz: float = SCENE_RATE_HZ,
    ) -> None:
        import foxglove
        from foxglove.mcap import MCAPCompression, MCAPWriteOptions

        self.path = Path(path)
        self._context = foxglove.Context()
        # Compress in this thread (no zstd worker threads competing with the control loop).
        options = MCAPWriteOptions(compression=MCAPCompression.Zstd, compression_threads=0)
        self._writer = foxglove.open_mcap(
            self.path, allow_overwrite=True, context=self._context, writer_options=options
        )
        self._closed = False
        try:
            self._publisher = FoxglovePublisher(columns, self._context, geometry=geometry, scene_rate_hz=scene_rate_hz)
            # The one wall-clock reading, at the edge: when the file was opened (metadata only).
            self._writer.write_metadata(
                "groundstation",
                {
                    "log_time": "plan clock t_s [ns], 0 = start of take-off",
                    "opened_utc": datetime.now(UTC).isoformat(timespec="seconds"),
                    "bar_length_m": repr(self._publisher.bar_length_m),
                },
            )
        except Exception:
            self._writer.close()
            raise
        self._next_flush_ns = int(MCAP_FLUSH_PERIOD_S * 1e9)

    def append(self, row: Sequence[float]) -> None:
        """Write one control cycle (values in the order of the columns)."""
        if self._closed:
            return
        self._publisher.publish_row(row)
        self._flush_if_due()

    def event(self, t_s: float, text: str) -> None:
        """Write an operator event at plan-clock time ``t_s`` [s]."""
        if self._closed:
            return
        self._publisher.publish_event(t_s, text)

    def _flush_if_due(self) -> None:
        now = self._publisher.last_log_time_ns
        if now >= self._next_flush_ns:
            self._next_flush_ns = now + int(MCAP_FLUSH_PERIOD_S * 1e9)
            self._writer.flush()

    def close(self) -> None:
        """Finish the file (summary and index); idempotent."""
        if not self._closed:
            self._closed = True
            self._writer.close()

    def __enter__(self) -> McapSink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
