"""Measurement and link models: motion capture, vehicle odometry, delay lines.

All are deterministic for a seed (numpy ``Generator``s) and work on the world's integer ticks:
a sensor running at ``rate_hz`` captures at ticks ``round(j * physics_rate_hz / rate_hz)``,
``j = 0, 1, 2, ...`` (so 120 Hz on a 1 kHz world captures every 8 or 9 ticks, with exact
timestamps), and delivers each frame ``latency_s`` after its capture.

Use with a :class:`~sitl.world.World`::

    mocap = MocapModel(seed=1)
    while ...:
        world.step(mocap.next_capture_tick(world.tick) - world.tick)   # or smaller steps
        mocap.feed(world.snapshot())
        for frame in mocap.pop_available(world.t_s): ...

``feed`` ignores snapshots taken between capture ticks, so a loop that steps one tick at a time
and feeds every snapshot also works (it is only slower).

Body names: ``vehicle0``, ``vehicle1`` (centre of mass, body FLU -> world ENU) and ``payload``
(the bar's geometric centre, where a marker set on a bar is centred; bar frame x along the bar
from end 0 to end 1, no roll).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, Generic, Protocol, TypeVar

import numpy as np

from .rotations import quat_from_rotation_vector, quat_multiply
from .validation import number_arg

_EPS_S = 1e-9
VEHICLE_BODIES = ("vehicle0", "vehicle1")
PAYLOAD_BODY = "payload"


@dataclass(frozen=True)
class BodyPose:
    """One rigid body as the motion-capture system reports it.

    Attributes:
        pos_m: position [m; world ENU]. quat_wxyz: attitude, body -> world.
    """

    pos_m: np.ndarray
    quat_wxyz: np.ndarray


@dataclass(frozen=True)
class MocapFrame:
    """One motion-capture frame.

    Attributes:
        frame_number: capture index j (0, 1, ...).
        t_capture_s: when the cameras saw the scene [s; simulated time].
        t_available_s: when the frame reaches the ground station [s].
        bodies: pose per body name; an occluded body is missing.
    """

    frame_number: int
    t_capture_s: float
    t_available_s: float
    bodies: dict[str, BodyPose]


@dataclass(frozen=True)
class BodyOdometry:
    """A vehicle's own state estimate.

    Attributes:
        pos_m [m; ENU], vel_m_s [m/s; ENU], quat_wxyz (body FLU -> ENU), omega_rad_s [rad/s; FLU].
    """

    pos_m: np.ndarray
    vel_m_s: np.ndarray
    quat_wxyz: np.ndarray
    omega_rad_s: np.ndarray


@dataclass(frozen=True)
class OdometryFrame:
    """One odometry sample of the vehicles (what each vehicle would send, e.g. MAVLink ODOMETRY).

    Attributes:
        frame_number, t_capture_s, t_available_s: as :class:`MocapFrame`.
        bodies: odometry per vehicle body name (``vehicle0``, ``vehicle1``).
    """

    frame_number: int
    t_capture_s: float
    t_available_s: float
    bodies: dict[str, BodyOdometry]


class _Delivered(Protocol):
    @property
    def t_available_s(self) -> float: ...


F = TypeVar("F", bound=_Delivered)


class _SampledSensor(Generic[F]):
    """Capture schedule on integer ticks plus a latency queue."""

    def __init__(self, rate_hz: float, latency_s: float, physics_rate_hz: float, seed: int) -> None:
        self.rate_hz = number_arg("rate_hz", rate_hz, gt=0.0)
        self.latency_s = number_arg("latency_s", latency_s, ge=0.0)
        self.physics_rate_hz = number_arg("physics_rate_hz", physics_rate_hz, gt=0.0)
        if self.rate_hz > self.physics_rate_hz:
            raise ValueError(f"rate_hz: must not exceed physics_rate_hz ({physics_rate_hz}), got {rate_hz!r}")
        self._ratio = self.physics_rate_hz / self.rate_hz
        self._rng = np.random.default_rng(seed)
        self._queue: deque[F] = deque()
        self._last_tick = -1

    def capture_tick(self, j: int) -> int:
        """Physics tick of capture ``j``."""
        return int(math.floor(j * self._ratio + 0.5))

    def _index_at_or_after(self, tick: int) -> int:
        # floor(j r + 1/2) >= tick  <=>  j >= (tick - 1/2) / r; the loops only fix rounding
        j = max(0, math.ceil((tick - 0.5) / self._ratio))
        while self.capture_tick(j) < tick:
            j += 1
        while j > 0 and self.capture_tick(j - 1) >= tick:
            j -= 1
        return j

    def next_capture_tick(self, tick: int) -> int:
        """The first capture tick at or after ``tick``."""
        return self.capture_tick(self._index_at_or_after(tick))

    def is_capture_tick(self, tick: int) -> bool:
        return self.next_capture_tick(tick) == tick

    def feed(self, snapshot: Any) -> bool:
        """Record a frame if ``snapshot.tick`` is a capture tick (once per tick); True if recorded."""
        tick = snapshot.tick
        if tick <= self._last_tick:
            return False
        j = self._index_at_or_after(tick)
        if self.capture_tick(j) != tick:
            return False
        self._last_tick = tick
        t_capture = tick / self.physics_rate_hz
        self._queue.append(self._measure(j, t_capture, t_capture + self.latency_s, snapshot))
        return True

    def pop_available(self, t_s: float) -> list[F]:
        """Frames delivered by time ``t_s`` (in capture order), removed from the queue."""
        out = []
        q = self._queue
        while q and q[0].t_available_s <= t_s + _EPS_S:
            out.append(q.popleft())
        return out

    def pending(self) -> int:
        """Frames captured but not yet delivered."""
        return len(self._queue)

    def _measure(self, j: int, t_capture: float, t_available: float, snapshot: Any) -> F:
        raise NotImplementedError

    def _noisy_quat(self, q: np.ndarray, std: float) -> np.ndarray:
        if std <= 0.0:
            return np.array(q, dtype=float)
        r = self._rng.normal(0.0, std, 3)
        dq = quat_from_rotation_vector(float(r[0]), float(r[1]), float(r[2]))
        out: np.ndarray = np.array(quat_multiply([float(x) for x in q], dq))  # body-frame perturbation
        normalized: np.ndarray = out / np.linalg.norm(out)
        return normalized

    def _noisy(self, x: np.ndarray, std: float) -> np.ndarray:
        if std <= 0.0:
            return np.array(x, dtype=float)
        noisy: np.ndarray = np.asarray(x, dtype=float) + self._rng.normal(0.0, std, 3)
        return noisy


class MocapModel(_SampledSensor[MocapFrame]):
    """Motion capture (OptiTrack-like) of both vehicles and the bar.

    Args:
        rate_hz: capture rate [Hz].
        latency_s: capture-to-delivery latency [s].
        pos_noise_m: white position noise, standard deviation per axis [m].
        att_noise_rad: white attitude noise, standard deviation per body axis [rad].
        seed: seed of the noise generator.
        physics_rate_hz: the world's physics rate (capture ticks are integers of it).
        dropout_probability: chance that a body is missing from a frame (occlusion).
    """

    def __init__(
        self,
        rate_hz: float = 120.0,
        latency_s: float = 0.01,
        pos_noise_m: float = 0.0005,
        att_noise_rad: float = 0.002,
        seed: int = 0,
        *,
        physics_rate_hz: float = 1000.0,
        dropout_probability: float = 0.0,
    ) -> None:
        super().__init__(rate_hz, latency_s, physics_rate_hz, seed)
        self.pos_noise_m = number_arg("pos_noise_m", pos_noise_m, ge=0.0)
        self.att_noise_rad = number_arg("att_noise_rad", att_noise_rad, ge=0.0)
        self.dropout_probability = number_arg("dropout_probability", dropout_probability, ge=0.0, le=1.0)

    def _measure(self, j: int, t_capture: float, t_available: float, snapshot: Any) -> MocapFrame:
        truth = [(name, v.pos_m, v.quat_wxyz) for name, v in zip(VEHICLE_BODIES, snapshot.vehicles)]
        truth.append((PAYLOAD_BODY, snapshot.bar.centre_m, snapshot.bar.quat_wxyz))
        if self.dropout_probability == 0.0 and self.pos_noise_m > 0.0 and self.att_noise_rad > 0.0:
            return self._measure_all(j, t_capture, t_available, truth)
        bodies = {}
        for name, pos, quat in truth:
            # draw every number whether the body is seen or not: the noise sequence does not
            # depend on dropouts
            p = self._noisy(pos, self.pos_noise_m)
            q = self._noisy_quat(quat, self.att_noise_rad)
            if self.dropout_probability > 0.0 and self._rng.random() < self.dropout_probability:
                continue
            bodies[name] = BodyPose(pos_m=p, quat_wxyz=q)
        return MocapFrame(frame_number=j, t_capture_s=t_capture, t_available_s=t_available, bodies=bodies)

    def _measure_all(
        self, j: int, t_capture: float, t_available: float, truth: list[tuple[str, Any, Any]]
    ) -> MocapFrame:
        """:meth:`_measure` without dropouts, the noise drawn in one call: the same numbers (a
        generator's normal draws do not depend on how they are chunked) at a third of the cost."""
        z = self._rng.standard_normal(6 * len(truth)).tolist()
        sp, sa = self.pos_noise_m, self.att_noise_rad
        bodies = {}
        sqrt, sin, cos, array, new = math.sqrt, math.sin, math.cos, np.array, object.__new__
        o = 0
        for name, pos, quat in truth:
            # the arithmetic of the array version, on floats: position + noise, then the noise
            # rotation (quat_from_rotation_vector) applied in the body frame (quat_multiply)
            px, py, pz = pos  # floats, or numpy float64s (the same arithmetic)
            p = array((px + (0.0 + sp * z[o]), py + (0.0 + sp * z[o + 1]), pz + (0.0 + sp * z[o + 2])))
            rx, ry, rz = 0.0 + sa * z[o + 3], 0.0 + sa * z[o + 4], 0.0 + sa * z[o + 5]
            angle = sqrt(rx * rx + ry * ry + rz * rz)
            if angle < 1e-12:
                bw, bx, by, bz = 1.0, 0.5 * rx, 0.5 * ry, 0.5 * rz
            else:
                f = sin(0.5 * angle) / angle
                bw, bx, by, bz = cos(0.5 * angle), rx * f, ry * f, rz * f
            aw, ax, ay, az = quat
            qw = aw * bw - ax * bx - ay * by - az * bz
            qx = aw * bx + ax * bw + ay * bz - az * by
            qy = aw * by - ax * bz + ay * bw + az * bx
            qz = aw * bz + ax * by - ay * bx + az * bw
            norm = sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
            pose = new(BodyPose)  # the frozen dataclass without its per-field __setattr__
            pose.__dict__.update(pos_m=p, quat_wxyz=array((qw / norm, qx / norm, qy / norm, qz / norm)))
            bodies[name] = pose
            o += 6
        frame = new(MocapFrame)
        frame.__dict__.update(frame_number=j, t_capture_s=t_capture, t_available_s=t_available, bodies=bodies)
        return frame


class OdometryModel(_SampledSensor[OdometryFrame]):
    """The vehicles' own state estimates (as each autopilot would stream them).

    Args:
        rate_hz, latency_s, seed, physics_rate_hz: as :class:`MocapModel`.
        pos_noise_m, vel_noise_m_s, att_noise_rad, rate_noise_rad_s: white noise, std per axis.
    """

    def __init__(
        self,
        rate_hz: float = 50.0,
        latency_s: float = 0.02,
        pos_noise_m: float = 0.002,
        vel_noise_m_s: float = 0.01,
        att_noise_rad: float = 0.003,
        seed: int = 0,
        *,
        rate_noise_rad_s: float = 0.01,
        physics_rate_hz: float = 1000.0,
    ) -> None:
        super().__init__(rate_hz, latency_s, physics_rate_hz, seed)
        self.pos_noise_m = number_arg("pos_noise_m", pos_noise_m, ge=0.0)
        self.vel_noise_m_s = number_arg("vel_noise_m_s", vel_noise_m_s, ge=0.0)
        self.att_noise_rad = number_arg("att_noise_rad", att_noise_rad, ge=0.0)
        self.rate_noise_rad_s = number_arg("rate_noise_rad_s", rate_noise_rad_s, ge=0.0)

    def _measure(self, j: int, t_capture: float, t_available: float, snapshot: Any) -> OdometryFrame:
        bodies = {}
        for name, v in zip(VEHICLE_BODIES, snapshot.vehicles):
            bodies[name] = BodyOdometry(
                pos_m=self._noisy(v.pos_m, self.pos_noise_m),
                vel_m_s=self._noisy(v.vel_m_s, self.vel_noise_m_s),
                quat_wxyz=self._noisy_quat(v.quat_wxyz, self.att_noise_rad),
                omega_rad_s=self._noisy(v.omega_rad_s, self.rate_noise_rad_s),
            )
        return OdometryFrame(frame_number=j, t_capture_s=t_capture, t_available_s=t_available, bodies=bodies)


T = TypeVar("T")


class DelayLine(Generic[T]):
    """A FIFO that delivers each item ``latency_s`` (+ jitter) after it was pushed.

    Jitter is uniform in ``[0, jitter_s]`` per item (seeded); delivery order is the push order
    (an item never overtakes an earlier one: its due time is at least the previous item's).

    Args:
        latency_s: fixed delay [s].
        jitter_s: extra random delay, uniform in [0, jitter_s] [s].
        seed: seed of the jitter generator.
    """

    def __init__(self, latency_s: float, jitter_s: float = 0.0, seed: int = 0) -> None:
        self.latency_s = number_arg("latency_s", latency_s, ge=0.0)
        self.jitter_s = number_arg("jitter_s", jitter_s, ge=0.0)
        self._rng = np.random.default_rng(seed)
        self._queue: deque[tuple[float, T]] = deque()
        self._last_due = -math.inf

    def push(self, t_s: float, item: T) -> float:
        """Queue ``item`` sent at ``t_s``; returns its delivery time."""
        t = number_arg("t_s", t_s)
        due = t + self.latency_s
        if self.jitter_s > 0.0:
            due += float(self._rng.uniform(0.0, self.jitter_s))
        due = max(due, self._last_due)
        self._last_due = due
        self._queue.append((due, item))
        return due

    def pop_due(self, t_s: float) -> list[T]:
        """Items due by ``t_s``, in push order."""
        out = []
        q = self._queue
        while q and q[0][0] <= t_s + _EPS_S:
            out.append(q.popleft()[1])
        return out

    def due_times(self) -> list[float]:
        """Delivery times of the queued items, oldest first [s] (nothing is removed)."""
        return [due for due, _ in self._queue]

    def peek(self, k: int) -> T:
        """The ``k``-th queued item (0: the oldest), left in the queue."""
        return self._queue[k][1]

    def next_due_s(self) -> float | None:
        """Delivery time of the oldest queued item, or None when empty."""
        return self._queue[0][0] if self._queue else None

    def clear(self) -> None:
        self._queue.clear()

    def __len__(self) -> int:
        return len(self._queue)
