"""The physics world: two quadrotors, two cables, one bar, the floor and the wind.

Frames and conventions (docs/architecture.md): world ENU (z up), body FLU, SI units,
``R = Rz(yaw) Ry(pitch) Rx(roll)`` body -> world, quaternions ``(w, x, y, z)``. Vehicle 0 is
the paper's vehicle 1 (the formation origin).

Layout at start: the bar rests on the floor (its axis at z = radius) centred at
``bar_centre_m`` with yaw ``bar_yaw_rad``; its axis ``a = (cos yaw, sin yaw, 0)`` points from
end 0 to end 1. Vehicle 0 sits on the floor (centre of mass at z = 0) at the horizontal
position of end 0, ``centre - (L/2) a``, vehicle 1 at that of end 1, ``centre + (L/2) a``;
cables slack, motors off.
Positions along the bar (point masses, ``com_offset_m``) are measured from the geometric
centre, positive towards vehicle 0's end.

Models (parameters in :mod:`sitl.params`):

* vehicles: :class:`~sitl.quadrotor.Quadrotor` (translational rigid bodies behind their
  autopilots' inner loops).
* cables: massless springs that only pull, attached at the vehicle's centre of mass and at a
  bar end.
* bar: :class:`~sitl.bar.Bar`, a rigid slender body with point masses on its axis; translation
  of the centre of mass and rotation about it. Cross-flow quadratic drag.
* floor: inelastic constraint with Coulomb friction for vehicles, penalty contact with friction
  at the bar ends.
* wind: constant + Ornstein-Uhlenbeck gusts (seeded), uniform in space (:mod:`sitl.wind`).

Layout of the code: the state types (input setpoint, snapshots, crash, energy) are in
:mod:`sitl.state`, each vehicle in :mod:`sitl.quadrotor`, the bar in :mod:`sitl.bar`, the wind in
:mod:`sitl.wind`; :class:`World` owns them and the cables and runs the tick loop (one loop over
the two cables; inlined float arithmetic on locals, the hot path of every simulation).

Integration: fixed step ``dt = 1 / physics_rate_hz``, symplectic (semi-implicit) Euler for the
coupled system: every force from the state at tick k, then velocities, then positions with the
new velocities. It conserves energy of the stiff cable-bar oscillators without drift (the
error oscillates, bounded, of order ``omega dt``); ``WorldParams`` refuses a rate too low for
the stiffness. Time is ``tick * dt`` with an integer tick.

Faults (issue 8): :meth:`World.snap_cable` (that cable pulls no more), :meth:`World.fail_motor`
and :meth:`World.derate_thrust` (model in :mod:`sitl.quadrotor`), :meth:`World.add_gust` (a
1 - cosine gust on top of the wind; the wind is updated every ``GUST_UPDATE_TICKS`` ticks while a
gust blows) and :meth:`World.snag_bar` (a tether from the floor holds one bar end: a spring that
only pulls, rest length the end's height when it snags, released after a time or above a pull).

Crashes end the flight: the first one is recorded in :attr:`World.crash`, after which
:meth:`World.step` does nothing (time stops too). The kinds and their thresholds are listed in
:mod:`sitl.crashes`; with a ``room`` the walls and the ceiling are judged too, and a judge outside
the physics (the runner's flight plan) may end the flight with :meth:`World.declare_crash`.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from . import crashes
from .bar import Bar
from .params import DragPlateParams, RoomParams, WorldParams
from .quadrotor import Quadrotor
from .rotations import quat_from_euler
from .state import AttitudeSetpoint, BarSnapshot, CrashInfo, Energy, VehicleSnapshot, WorldSnapshot
from .validation import number_arg, vector_arg
from .wind import Wind

_TWO_PI = 2.0 * math.pi

_DIVERGENCE_CHECK_TICKS = 64
GUST_UPDATE_TICKS = 10
"""While a gust blows, the wind velocity is updated every this many physics ticks."""
SNAG_DAMPING_N_S_M = 1.0
"""Damping of the snag's tether [N s/m] (as a cable's)."""


class _Snag:
    """A bar end held by a tether from the floor (see :meth:`World.snag_bar`)."""

    __slots__ = ("anchor", "end", "release_force_n", "rest_m", "stiffness_n_m", "tension_n", "until_tick")

    def __init__(
        self,
        end: int,
        anchor: tuple[float, float, float],
        rest_m: float,
        stiffness_n_m: float,
        release_force_n: float | None,
        until_tick: int | None,
    ) -> None:
        self.end = end
        self.anchor = anchor
        self.rest_m = rest_m
        self.stiffness_n_m = stiffness_n_m
        self.release_force_n = math.inf if release_force_n is None else release_force_n
        self.until_tick = until_tick
        self.tension_n = 0.0


class World:
    """Two quadrotors, two cables, one bar, the floor and the wind, stepped at a fixed rate.

    Args:
        params: the world's physical parameters.
        seed: seed of the gust generator (the only random source of the physics).
        bar_centre_m: (x, y, 0) centre of the bar resting on the floor [m; world ENU].
        bar_yaw_rad: yaw of the bar axis (end 0 -> end 1) [rad].
        room: walls and ceiling that end the flight when touched (None: an open world).
    """

    def __init__(
        self,
        params: WorldParams,
        *,
        seed: int,
        bar_centre_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
        bar_yaw_rad: float = 0.0,
        room: RoomParams | None = None,
    ) -> None:
        if not isinstance(params, WorldParams):
            raise ValueError(f"params: must be WorldParams, got {type(params).__name__}")
        if room is not None and not isinstance(room, RoomParams):
            raise ValueError(f"room: must be RoomParams or None, got {type(room).__name__}")
        self.room = room
        cx, cy, cz = vector_arg("bar_centre_m", bar_centre_m)
        if cz != 0.0:
            raise ValueError("bar_centre_m: the bar starts resting on the floor, z must be 0")
        yaw = number_arg("bar_yaw_rad", bar_yaw_rad)
        self.params = params
        self.dt_s = 1.0 / params.physics_rate_hz
        self._tick = 0
        self._crash: CrashInfo | None = None
        env = params.environment
        self._g = env.gravity_m_s2
        self._ground = env.ground_enabled

        # bar
        self._bar = Bar(params.bar, env, cx, cy, yaw)
        half = self._bar.half
        ex, ey = self._bar.ex, self._bar.ey

        # vehicles at the horizontal positions of the ends
        self._vehicles = (
            Quadrotor(0, params.vehicles[0], params, cx - half * ex, cy - half * ey),
            Quadrotor(1, params.vehicles[1], params, cx + half * ex, cy + half * ey),
        )
        self._collision_distance = params.vehicles[0].collision_radius_m + params.vehicles[1].collision_radius_m

        # cables
        self._cable = params.cables
        self._attached = [True, True]

        # faults: discrete gusts (start tick, ticks, peak velocity), the wind offset they add now,
        # and a snagged bar end
        self._gusts: list[tuple[int, int, tuple[float, float, float]]] = []
        self._gust_offset = (0.0, 0.0, 0.0)
        self._snag: _Snag | None = None
        self.snag_released_t_s: float | None = None
        """When the last snag let go [s] (None: none has)."""

        # wind and gusts
        self._wind = Wind(
            np.random.default_rng(seed),
            self.dt_s,
            env.wind_velocity_m_s,
            env.gust_std_m_s,
            env.gust_correlation_time_s,
        )

    # ------------------------------------------------------------------ properties

    @property
    def tick(self) -> int:
        """Integer physics tick; ``t_s == tick / physics_rate_hz``."""
        return self._tick

    @property
    def t_s(self) -> float:
        """Simulated time [s] (integer tick count times dt, never accumulated)."""
        return self._tick / self.params.physics_rate_hz

    @property
    def crash(self) -> CrashInfo | None:
        """The crash that ended the flight, or None."""
        return self._crash

    def declare_crash(self, kind: str, reason: str, *, vehicle: int | None = None) -> None:
        """End the flight now as crashed on a judgement made outside the physics (e.g. the
        simulation runner: the payload far from its flight plan). ``kind``: one of
        :data:`sitl.crashes.CRASH_KINDS`; ``reason``: one line (the time is appended). Does nothing
        once crashed (the first crash stands)."""
        if kind not in crashes.CRASH_KINDS:
            raise ValueError(f"kind: must be one of {', '.join(crashes.CRASH_KINDS)}, got {kind!r}")
        if not isinstance(reason, str) or not reason.strip():
            raise ValueError(f"reason: must be a non-empty line, got {reason!r}")
        if vehicle is not None:
            self._vehicle(vehicle)
        if self._crash is None:
            self._record_crash(kind, reason, vehicle)

    @property
    def payload_mass_kg(self) -> float:
        """Bar plus point masses [kg]."""
        return self._bar.mass

    # ------------------------------------------------------------------ inputs

    def set_setpoint(self, i: int, sp: AttitudeSetpoint | None) -> None:
        """Give vehicle ``i``'s autopilot a setpoint (held until the next); None: motors off.

        Any object with the fields of :class:`AttitudeSetpoint` is accepted (e.g. the core's
        ``VehicleCommand``). Roll/pitch are clamped to the vehicle's max tilt, the climb rate to
        its max climb rate, the thrust to [0, 1]. Raises ValueError when the field the vehicle's
        autopilot needs is missing or a value is not finite.
        """
        self._vehicle(i).set_setpoint(sp)

    def add_point_mass(self, offset_m: float, mass_kg: float) -> None:
        """Attach a point mass on the bar, ``offset_m`` from its centre (+ towards vehicle 0's end).

        The mass joins moving with the bar at that point (no impulse): the centre of mass, the
        total mass and the inertia change; the rigid velocity field is kept.
        """
        offset = number_arg("offset_m", offset_m)
        mass = number_arg("mass_kg", mass_kg, gt=0.0)
        if abs(offset) > self._bar.half + 1e-9:
            raise ValueError(f"offset_m: must lie on the bar, |offset| <= {self._bar.half}, got {offset_m!r}")
        self._bar.add_point_mass(offset, mass)

    def set_wind(
        self,
        velocity_m_s: tuple[float, float, float],
        gust_std_m_s: float = 0.0,
        gust_correlation_time_s: float | None = None,
    ) -> None:
        """Set the constant wind [m/s; ENU] and the gusts' standard deviation (per axis)."""
        vx, vy, vz = vector_arg("velocity_m_s", velocity_m_s)
        ox, oy, oz = self._gust_offset
        self._wind.velocity = (vx + ox, vy + oy, vz + oz)
        std = number_arg("gust_std_m_s", gust_std_m_s, ge=0.0)
        if gust_correlation_time_s is not None:
            self._wind.tau_s = number_arg("gust_correlation_time_s", gust_correlation_time_s, gt=0.0)
        self._wind.set_gust_std(std)

    def set_drag_plates(
        self,
        enabled: bool,
        area_m2: float = 0.0625,
        drag_coefficient: float = 1.2,
        mass_kg: float = 0.06,
        *,
        normal_body: tuple[float, float, float] | None = None,
        thrust_loss: float = 0.0,
        vehicles: tuple[int, ...] = (0, 1),
    ) -> None:
        """Mount (``enabled``) or remove drag plates on the given vehicles (model: DragPlateParams)."""
        plate = (
            DragPlateParams(
                area_m2=float(area_m2),
                drag_coefficient=float(drag_coefficient),
                mass_kg=float(mass_kg),
                normal_body=None if normal_body is None else vector_arg("normal_body", normal_body),
                thrust_loss=float(thrust_loss),
            )
            if enabled
            else None
        )
        for i in vehicles:
            self._vehicle(i).configure_plate(plate, self.params.environment.air_density_kg_m3)

    def set_cable_attached(self, i: int, attached: bool) -> None:
        """Detach (release the payload end) or re-attach cable ``i``."""
        self._vehicle(i)
        self._attached[i] = bool(attached)

    # ------------------------------------------------------------------ faults

    def snap_cable(self, i: int) -> None:
        """Cable ``i`` (vehicle ``i``'s) snaps: its tension is zero for the rest of the flight."""
        self.set_cable_attached(i, False)

    def fail_motor(self, i: int, motor: int, thrust_loss: float) -> None:
        """Motor ``motor`` (1..4, PX4 quad-X) of vehicle ``i`` loses the fraction ``thrust_loss``
        of its thrust (model: :mod:`sitl.quadrotor`)."""
        self._vehicle(i).fail_motor(motor, thrust_loss)

    def derate_thrust(self, i: int, loss: float) -> None:
        """Vehicle ``i``'s maximum thrust times ``1 - loss`` (a sagging battery; ``loss`` <= 0.5)."""
        self._vehicle(i).derate_thrust(loss)

    def add_gust(self, velocity_m_s: tuple[float, float, float], duration_s: float) -> None:
        """A 1 - cosine gust from now: the air velocity gains ``velocity_m_s`` [m/s; ENU] at
        mid-gust, nothing at its start and after ``duration_s`` [s]."""
        v = vector_arg("velocity_m_s", velocity_m_s)
        d = number_arg("duration_s", duration_s, gt=0.0)
        self._gusts.append((self._tick, max(1, int(round(d * self.params.physics_rate_hz))), v))

    def gust_offset_m_s(self) -> tuple[float, float, float]:
        """What the discrete gusts add to the wind now [m/s; ENU]."""
        return self._gust_offset

    def snag_bar(
        self,
        end: int,
        duration_s: float | None = None,
        release_force_n: float | None = None,
        stiffness_n_m: float = 2000.0,
    ) -> None:
        """Bar end ``end`` snags on the floor: a tether from the floor point below it, its rest
        length the end's height now, pulls the end towards that point when taut (spring
        ``stiffness_n_m`` [N/m], a little damping). It lets go after ``duration_s`` [s] or as soon
        as its tension exceeds ``release_force_n`` [N]; with neither, never. One snag at a time."""
        if end not in (0, 1) or isinstance(end, bool):
            raise ValueError(f"end: must be 0 or 1, got {end!r}")
        k = number_arg("stiffness_n_m", stiffness_n_m, gt=0.0)
        until = None
        if duration_s is not None:
            until = self._tick + max(
                1, int(round(number_arg("duration_s", duration_s, gt=0.0) * self.params.physics_rate_hz))
            )
        release = None if release_force_n is None else number_arg("release_force_n", release_force_n, gt=0.0)
        b = self._bar
        lk = b.l0 if end == 0 else b.l1
        px, py, pz = b.cx + lk * b.ex, b.cy + lk * b.ey, b.cz + lk * b.ez
        self._snag = _Snag(end, (px, py, 0.0), max(0.0, pz), k, release, until)

    @property
    def snag_tension_n(self) -> float | None:
        """Tension of the snag's tether now [N], or None when no end is snagged."""
        return None if self._snag is None else self._snag.tension_n

    def _update_gusts(self) -> None:
        """Set the gust offset for the current tick (drop gusts that are over)."""
        tick = self._tick
        ox = oy = oz = 0.0
        live = []
        for start, ticks, (gx, gy, gz) in self._gusts:
            u = (tick - start) / ticks
            if u >= 1.0:
                continue
            live.append((start, ticks, (gx, gy, gz)))
            s = 0.5 * (1.0 - math.cos(_TWO_PI * u))
            ox += s * gx
            oy += s * gy
            oz += s * gz
        self._gusts = live
        px, py, pz = self._gust_offset
        wx, wy, wz = self._wind.velocity
        self._wind.velocity = (wx - px + ox, wy - py + oy, wz - pz + oz)
        self._gust_offset = (ox, oy, oz)

    def hold_vehicle(
        self,
        i: int,
        pos_m: tuple[float, float, float] | None,
        vel_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> None:
        """Test rig: hold vehicle ``i`` on an ideal mount (None releases it).

        A held vehicle moves from ``pos_m`` at the constant ``vel_m_s`` whatever the forces (an
        infinite mass); its cable still pulls on the bar. Used to check the cable-bar physics
        (pendulum periods, static tensions, energy) apart from the autopilots.
        """
        v = self._vehicle(i)
        if pos_m is None:
            v.release()
            return
        v.hold(vector_arg("pos_m", pos_m), vector_arg("vel_m_s", vel_m_s))

    # ------------------------------------------------------------------ stepping

    def step(self, n: int = 1, marks: Sequence[StepMark] = ()) -> list[PoseSnapshot]:
        """Advance ``n`` physics ticks (nothing happens once crashed).

        ``marks``: things to do between ticks without leaving the loop, in tick order, each at an
        absolute tick after ``tick`` and at most ``tick + n``: after that tick's physics, the poses
        motion capture sees are recorded (``capture``, as :meth:`pose_snapshot`) and then the
        setpoints are given (as :meth:`set_setpoint`, in order). The same flight, bit for bit, as
        stepping to each mark, doing that, and stepping on; one call pays the loop's set-up once
        (the simulator's runner: the capture ticks and setpoint arrivals between two control
        ticks). Marks after a crash are dropped. Returns the recorded poses, in order.
        """
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise ValueError(f"n: must be a non-negative int, got {n!r}")
        poses: list[PoseSnapshot] = []
        if self._crash is not None or n == 0:
            return poses
        end = self._tick + n
        pending: deque[StepMark] | None = None
        if marks:
            pending = deque(marks)
            last = self._tick
            for m in pending:
                if not last < m.tick <= end:
                    raise ValueError(f"marks: ticks must increase within ({self._tick}, {end}], got {m.tick}")
                last = m.tick
        if not (self._gusts or self._gust_offset != (0.0, 0.0, 0.0)):
            self._step(n, pending, poses)
            return poses
        # A gust blows: its wind update restarts at each mark, as when stepping mark to mark.
        stops = [m.tick for m in marks if m.tick < end] + [end]
        for stop in stops:
            k = stop - self._tick
            if self._crash is not None:
                break
            if not (self._gusts or self._gust_offset != (0.0, 0.0, 0.0)):
                self._step(k, pending, poses)
                continue
            while k > 0 and self._crash is None:
                self._update_gusts()
                c = min(k, GUST_UPDATE_TICKS)
                self._step(c, pending, poses)
                k -= c
            if not self._gusts:
                self._update_gusts()  # back to the wind alone
        return poses

    def _step(self, n: int, marks: deque[StepMark] | None = None, poses: list[PoseSnapshot] | None = None) -> None:
        """``n`` ticks of the coupled physics (the hot loop); ``marks`` (consumed) and ``poses``
        (appended to): see :meth:`step`."""
        dt = self.dt_s
        g = self._g
        v0, v1 = self._vehicles
        f0 = v0.forces
        f1 = v1.forces
        i0 = v0.integrate
        i1 = v1.integrate
        ground = self._ground
        # bar constants
        bar = self._bar
        mass = bar.mass
        dt_m = dt / mass
        dt_i = dt / bar.inertia
        weight = mass * g
        l0 = bar.l0
        l1 = bar.l1
        radius = bar.radius
        bar_drag = bar.drag
        env = self.params.environment
        kg = env.ground_stiffness_n_m
        cg = env.ground_damping_n_s_m
        mu = env.ground_friction_coefficient
        ct = env.ground_friction_damping_n_s_m
        cab = self._cable
        rest = cab.length_m
        rest2 = rest * rest
        kc = cab.stiffness_n_m
        cc = cab.damping_n_s_m
        tmax = cab.max_tension_n
        # one cable per vehicle: vehicle k -> bar end k, at the arm l_k from the centre of mass
        cables = tuple((k, v, lk) for k, (v, lk) in enumerate(((v0, l0), (v1, l1))) if self._attached[k])
        tension = [0.0, 0.0]
        coll2 = self._collision_distance**2
        # room and bar contact (sitl.crashes): cheap bounding tests every tick, the exact check
        # only when one fails. arm: the farthest end from the CoM, plus the bar's radius.
        room = self.room
        rv0 = v0.params.collision_radius_m
        rv1 = v1.params.collision_radius_m
        arm = max(abs(l0), abs(l1)) + radius
        box = crashes.room_box(room, rv0, rv1, arm)
        x0lo, x0hi, y0lo, y0hi, z0hi, x1lo, x1hi, y1lo, y1hi, z1hi, xblo, xbhi, yblo, ybhi, zbhi = box
        reach0 = (arm + rv0) ** 2  # a vehicle closer than this to the CoM may touch the bar
        reach1 = (arm + rv1) ** 2
        arm_lo, arm_hi = min(l0, l1), max(l0, l1)
        touch0 = (rv0 + radius) ** 2 * (1.0 + 1e-9)  # contact when the axis is closer (with margin)
        touch1 = (rv1 + radius) ** 2 * (1.0 + 1e-9)
        bar_up = True  # no end on the floor
        # wind
        wind = self._wind
        w0x, w0y, w0z = wind.velocity
        gx, gy, gz = wind.gust
        ga = wind.a
        gb = wind.b
        gusting = gb > 0.0
        noise = wind.noise
        ni = wind.noise_i
        # bar state
        cx, cy, cz = bar.cx, bar.cy, bar.cz
        bvx, bvy, bvz = bar.vx, bar.vy, bar.vz
        ex, ey, ez = bar.ex, bar.ey, bar.ez
        wx, wy, wz = bar.wx, bar.wy, bar.wz
        sqrt = math.sqrt
        tick = self._tick
        crash: tuple[str, str, int | None] | None = None
        snag = self._snag
        if snag is not None:
            s_arm = l0 if snag.end == 0 else l1
            s_ax, s_ay, s_az = snag.anchor
            s_rest = snag.rest_m
            s_k = snag.stiffness_n_m
            s_release = snag.release_force_n
            s_until = snag.until_tick if snag.until_tick is not None else 2**62

        next_mark = marks[0].tick if marks else -1
        for _ in range(n):
            # --- wind
            if gusting:
                if ni + 3 > len(noise):
                    noise = wind.refill()
                    ni = 0
                gx = ga * gx + gb * noise[ni]
                gy = ga * gy + gb * noise[ni + 1]
                gz = ga * gz + gb * noise[ni + 2]
                ni += 3
            ax = w0x + gx
            ay = w0y + gy
            az = w0z + gz

            # --- vehicles' own forces (inner loops advanced to this tick), into v.fx, v.fy, v.fz
            f0(ax, ay, az)
            f1(ax, ay, az)

            # --- bar kinematics
            oex = wy * ez - wz * ey  # omega x axis
            oey = wz * ex - wx * ez
            oez = wx * ey - wy * ex
            # forces on the bar (at the CoM) and G = sum(l_k F_k) (torque = axis x G)
            fx = 0.0
            fy = 0.0
            fz = -weight
            gxs = gys = gzs = 0.0
            if bar_drag:
                ux = bvx - ax
                uy = bvy - ay
                uz = bvz - az
                ua = ux * ex + uy * ey + uz * ez
                ux -= ua * ex
                uy -= ua * ey
                uz -= ua * ez
                s = -bar_drag * sqrt(ux * ux + uy * uy + uz * uz)
                fx += s * ux
                fy += s * uy
                fz += s * uz

            # --- cables (tension only: a massless spring-damper that pulls when stretched)
            tension[0] = tension[1] = 0.0
            for k, v, lk in cables:
                dx = v.px - (cx + lk * ex)
                dy = v.py - (cy + lk * ey)
                dz = v.pz - (cz + lk * ez)
                d2 = dx * dx + dy * dy + dz * dz
                if d2 > rest2:
                    d = sqrt(d2)
                    rate = (
                        dx * (v.vx - bvx - lk * oex) + dy * (v.vy - bvy - lk * oey) + dz * (v.vz - bvz - lk * oez)
                    ) / d
                    t = kc * (d - rest) + cc * rate
                    if t > 0.0:
                        tension[k] = t
                        s = t / d
                        cfx = s * dx
                        cfy = s * dy
                        cfz = s * dz
                        fx += cfx
                        fy += cfy
                        fz += cfz
                        gxs += lk * cfx
                        gys += lk * cfy
                        gzs += lk * cfz
                        v.fx -= cfx
                        v.fy -= cfy
                        v.fz -= cfz

            # --- floor under the bar ends (penalty + regularized Coulomb friction)
            if ground:
                bar_up = True
                for lk in (l0, l1):
                    pen = radius - (cz + lk * ez)
                    if pen > 0.0:
                        bar_up = False
                        evx = bvx + lk * oex
                        evy = bvy + lk * oey
                        nrm = kg * pen - cg * (bvz + lk * oez)
                        if nrm > 0.0:
                            vt = sqrt(evx * evx + evy * evy)
                            fr = ct * vt
                            cap = mu * nrm
                            if fr > cap:
                                fr = cap
                            if vt > 0.0:
                                s = -fr / vt
                                cfx = s * evx
                                cfy = s * evy
                            else:
                                cfx = cfy = 0.0
                            fx += cfx
                            fy += cfy
                            fz += nrm
                            gxs += lk * cfx
                            gys += lk * cfy
                            gzs += lk * nrm

            # --- a snagged end: the tether pulls it towards its floor anchor when taut
            if snag is not None:
                if tick >= s_until:
                    snag.tension_n = 0.0
                    snag = None
                    self.snag_released_t_s = tick * dt
                else:
                    dx = s_ax - (cx + s_arm * ex)
                    dy = s_ay - (cy + s_arm * ey)
                    dz = s_az - (cz + s_arm * ez)
                    d2 = dx * dx + dy * dy + dz * dz
                    t = 0.0
                    if d2 > s_rest * s_rest and d2 > 0.0:
                        d = sqrt(d2)
                        rate = -(dx * (bvx + s_arm * oex) + dy * (bvy + s_arm * oey) + dz * (bvz + s_arm * oez)) / d
                        t = s_k * (d - s_rest) + SNAG_DAMPING_N_S_M * rate
                    if t > s_release:
                        snag.tension_n = 0.0
                        snag = None
                        self.snag_released_t_s = tick * dt
                    elif t > 0.0:
                        snag.tension_n = t
                        s = t / d
                        cfx = s * dx
                        cfy = s * dy
                        cfz = s * dz
                        fx += cfx
                        fy += cfy
                        fz += cfz
                        gxs += s_arm * cfx
                        gys += s_arm * cfy
                        gzs += s_arm * cfz
                    else:
                        snag.tension_n = 0.0

            # --- integrate the bar (symplectic Euler)
            bvx += fx * dt_m
            bvy += fy * dt_m
            bvz += fz * dt_m
            cx += bvx * dt
            cy += bvy * dt
            cz += bvz * dt
            wx += (ey * gzs - ez * gys) * dt_i
            wy += (ez * gxs - ex * gzs) * dt_i
            wz += (ex * gys - ey * gxs) * dt_i
            dex = (wy * ez - wz * ey) * dt
            dey = (wz * ex - wx * ez) * dt
            dez = (wx * ey - wy * ex) * dt
            ex += dex
            ey += dey
            ez += dez
            s = 1.0 / sqrt(ex * ex + ey * ey + ez * ez)
            ex *= s
            ey *= s
            ez *= s

            # --- integrate the vehicles, floor, crash checks
            k0 = i0()
            k1 = i1()
            tick += 1
            if k0 is not None:
                crash = (k0, "", 0)
                break
            if k1 is not None:
                crash = (k1, "", 1)
                break
            dx = v0.px - v1.px
            dy = v0.py - v1.py
            dz = v0.pz - v1.pz
            if dx * dx + dy * dy + dz * dz < coll2:
                p0, p1 = ((v.px, v.py, v.pz) for v in (v0, v1))
                crash = ("vehicle_collision", crashes.collision_reason(p0, p1, self._collision_distance), None)
                break
            t0, t1 = tension
            if t0 > tmax or t1 > tmax:
                k = 0 if t0 > t1 else 1
                crash = ("cable_overload", f"cable {k} tension {max(t0, t1):.1f} N exceeded {tmax:.1f} N", k)
                break
            # fmt: off
            if room is not None and not (
                x0lo < v0.px < x0hi and y0lo < v0.py < y0hi and v0.pz < z0hi
                and x1lo < v1.px < x1hi and y1lo < v1.py < y1hi and v1.pz < z1hi
                and xblo < cx < xbhi and yblo < cy < ybhi and cz < zbhi
            ):
                # fmt: on
                bodies = [(v.px, v.py, v.pz, r) for v, r in ((v0, rv0), (v1, rv1))]
                out = crashes.room_exit(room, bodies, (cx, cy, cz), (ex, ey, ez), (l0, l1), radius)
                if out is not None:
                    crash = ("left_room", out[1], out[0])
                    break
            if bar_up:
                dx = v0.px - cx
                dy = v0.py - cy
                dz = v0.pz - cz
                ux = v1.px - cx
                uy = v1.py - cy
                uz = v1.pz - cz
                if dx * dx + dy * dy + dz * dz < reach0 or ux * ux + uy * uy + uz * uz < reach1:
                    # distance to the bar's axis segment on floats, with a margin; the exact
                    # check (crashes.bar_contacts) only when a vehicle may touch
                    touch = False
                    for qx, qy, qz, t2 in ((dx, dy, dz, touch0), (ux, uy, uz, touch1)):
                        s = qx * ex + qy * ey + qz * ez
                        s = arm_lo if s < arm_lo else arm_hi if s > arm_hi else s
                        qx -= s * ex
                        qy -= s * ey
                        qz -= s * ez
                        if qx * qx + qy * qy + qz * qz < t2:
                            touch = True
                    if touch:
                        bodies = [(v.px, v.py, v.pz, r) for v, r in ((v0, rv0), (v1, rv1))]
                        out = crashes.bar_contacts(bodies, (cx, cy, cz), (ex, ey, ez), (l0, l1), radius)
                        if out is not None:
                            crash = ("vehicle_bar_contact", out[1], out[0])
                            break
            if not tick % _DIVERGENCE_CHECK_TICKS and crashes.diverged(
                (cx, cy, cz, bvx, bvy, bvz, wx, wy, wz), [(v.px, v.py, v.pz, v.vx, v.vy, v.vz) for v in (v0, v1)]
            ):
                crash = ("divergence", "state diverged (non-finite or out of bounds)", None)
                break
            if tick == next_mark:
                assert marks is not None and poses is not None
                mark = marks.popleft()
                if mark.capture:
                    poses.append(self._poses(tick, cx, cy, cz, ex, ey, ez))
                for i, sp in mark.setpoints:
                    self._vehicles[i].set_setpoint(sp)
                next_mark = marks[0].tick if marks else -1

        # store back
        self._tick = tick
        bar.cx, bar.cy, bar.cz = cx, cy, cz
        bar.vx, bar.vy, bar.vz = bvx, bvy, bvz
        bar.ex, bar.ey, bar.ez = ex, ey, ez
        bar.wx, bar.wy, bar.wz = wx, wy, wz
        wind.gust = [gx, gy, gz]
        wind.noise_i = ni
        self._snag = snag
        if crash is not None:
            self._record_crash(*crash)

    # ------------------------------------------------------------------ outputs

    def snapshot(self) -> WorldSnapshot:
        """Truth of the world now (allocates; call at the rate you need it).

        The arrays are fresh, read-only views of one buffer per snapshot (copy to modify).
        """
        b = self._bar
        ex, ey, ez = b.ex, b.ey, b.ez
        oex = b.wy * ez - b.wz * ey
        oey = b.wz * ex - b.wx * ez
        oez = b.wx * ey - b.wy * ex
        ends = []
        end_vels = []
        for lk in (b.l0, b.l1):
            ends.append((b.cx + lk * ex, b.cy + lk * ey, b.cz + lk * ez))
            end_vels.append((b.vx + lk * oex, b.vy + lk * oey, b.vz + lk * oez))
        tensions = []
        taut = []
        for k, v in enumerate(self._vehicles):
            t, d = self._cable_tension(v, ends[k], end_vels[k]) if self._attached[k] else (0.0, 0.0)
            tensions.append(t)
            taut.append(self._attached[k] and d > self._cable.length_m)
        yaw = math.atan2(ey, ex)
        pitch = math.atan2(ez, math.hypot(ex, ey))
        wind_now = self._wind.now_m_s()
        sc = b.s_com
        # one allocation, read-only views
        # fmt: off
        a = np.array(
            (b.cx, b.cy, b.cz, b.vx, b.vy, b.vz, b.cx - sc * ex, b.cy - sc * ey, b.cz - sc * ez, ex, ey, ez)
            + quat_from_euler(0.0, -pitch, yaw)
            + (b.wx, b.wy, b.wz)
            + ends[0] + ends[1] + end_vels[0] + end_vels[1]
            + (tensions[0], tensions[1]) + wind_now
        )
        # fmt: on
        a.flags.writeable = False
        bar = BarSnapshot(
            pos_m=a[0:3],
            vel_m_s=a[3:6],
            centre_m=a[6:9],
            axis=a[9:12],
            quat_wxyz=a[12:16],
            yaw_rad=yaw,
            pitch_rad=pitch,
            omega_rad_s=a[16:19],
            end_pos_m=a[19:25].reshape(2, 3),
            end_vel_m_s=a[25:31].reshape(2, 3),
            mass_kg=b.mass,
            inertia_kg_m2=b.inertia,
            com_offset_m=0.0 - sc,
            ends_on_ground=(self._ground and ends[0][2] < b.radius, self._ground and ends[1][2] < b.radius),
        )
        return WorldSnapshot(
            t_s=self.t_s,
            tick=self._tick,
            vehicles=(self._vehicles[0].snapshot(), self._vehicles[1].snapshot()),
            bar=bar,
            cable_tension_n=a[31:33],
            cable_taut=(taut[0], taut[1]),
            cable_attached=(self._attached[0], self._attached[1]),
            payload_mass_kg=b.mass,
            wind_m_s=a[33:36],
            crash=self._crash,
        )

    def vehicle_snapshots(self) -> tuple[VehicleSnapshot, VehicleSnapshot]:
        """The vehicles of :meth:`snapshot` alone (what a PX4-like autopilot reads of the truth)."""
        return (self._vehicles[0].snapshot(), self._vehicles[1].snapshot())

    def pose_snapshot(self) -> PoseSnapshot:
        """Only the poses motion capture sees (vehicles, bar centre), as plain tuples: what
        :meth:`sitl.MocapModel.feed` reads, about 10x cheaper than :meth:`snapshot`, with the same
        numbers (the simulator's capture ticks between control ticks)."""
        b = self._bar
        return self._poses(self._tick, b.cx, b.cy, b.cz, b.ex, b.ey, b.ez)

    def _poses(self, tick: int, cx: float, cy: float, cz: float, ex: float, ey: float, ez: float) -> PoseSnapshot:
        """:meth:`pose_snapshot` from the bar's centre of mass and axis (the hot loop's locals)."""
        sc = self._bar.s_com
        yaw = math.atan2(ey, ex)
        pitch = math.atan2(ez, math.hypot(ex, ey))
        v0, v1 = self._vehicles
        return PoseSnapshot(
            tick,
            (
                BodyPoseTruth((v0.px, v0.py, v0.pz), quat_from_euler(v0.roll, v0.pitch, v0.yaw)),
                BodyPoseTruth((v1.px, v1.py, v1.pz), quat_from_euler(v1.roll, v1.pitch, v1.yaw)),
            ),
            BodyPoseTruth((cx - sc * ex, cy - sc * ey, cz - sc * ez), quat_from_euler(0.0, -pitch, yaw)),
        )

    def bar_truth(self) -> BarTruth:
        """The bar's geometric centre, ends and heading, as plain floats: what the runner's plan
        judge and metrics read at a control tick (the same numbers as :meth:`snapshot`'s
        ``bar``, without its allocations)."""
        b = self._bar
        ex, ey, ez = b.ex, b.ey, b.ez
        sc = b.s_com
        l0, l1 = b.l0, b.l1
        return BarTruth(
            (b.cx - sc * ex, b.cy - sc * ey, b.cz - sc * ez),
            ((b.cx + l0 * ex, b.cy + l0 * ey, b.cz + l0 * ez), (b.cx + l1 * ex, b.cy + l1 * ey, b.cz + l1 * ez)),
            math.atan2(ey, ex),
            math.atan2(ez, math.hypot(ex, ey)),
        )

    def energy(self) -> Energy:
        """Mechanical energy: kinetic (vehicles, bar translation and rotation), gravity, springs.

        Springs are the cables and the floor contact of the bar ends. Held vehicles count with
        their prescribed velocity.
        """
        b = self._bar
        g = self._g
        ke = 0.5 * b.mass * (b.vx**2 + b.vy**2 + b.vz**2)
        ke += 0.5 * b.inertia * (b.wx**2 + b.wy**2 + b.wz**2)
        pe = b.mass * g * b.cz
        for v in self._vehicles:
            ke += 0.5 * v.mass * (v.vx**2 + v.vy**2 + v.vz**2)
            pe += v.mass * g * v.pz
        el = 0.0
        ex, ey, ez = b.ex, b.ey, b.ez
        for k, (v, lk) in enumerate(zip(self._vehicles, (b.l0, b.l1))):
            d = math.dist((v.px, v.py, v.pz), (b.cx + lk * ex, b.cy + lk * ey, b.cz + lk * ez))
            if self._attached[k] and d > self._cable.length_m:
                el += 0.5 * self._cable.stiffness_n_m * (d - self._cable.length_m) ** 2
            if self._ground:
                pen = b.radius - (b.cz + lk * ez)
                if pen > 0.0:
                    el += 0.5 * self.params.environment.ground_stiffness_n_m * pen * pen
        return Energy(kinetic_j=ke, potential_j=pe, elastic_j=el)

    # ------------------------------------------------------------------ internals

    def _vehicle(self, i: int) -> Quadrotor:
        if i not in (0, 1) or isinstance(i, bool):
            raise ValueError(f"i: vehicle index must be 0 or 1, got {i!r}")
        return self._vehicles[i]

    def _cable_tension(
        self, v: Quadrotor, end: tuple[float, float, float], end_vel: tuple[float, float, float]
    ) -> tuple[float, float]:
        """Tension [N] of the cable from ``v`` to a bar end, and its length [m]."""
        dx, dy, dz = v.px - end[0], v.py - end[1], v.pz - end[2]
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        if d <= self._cable.length_m:
            return 0.0, d
        rate = (dx * (v.vx - end_vel[0]) + dy * (v.vy - end_vel[1]) + dz * (v.vz - end_vel[2])) / d
        t = self._cable.stiffness_n_m * (d - self._cable.length_m) + self._cable.damping_n_s_m * rate
        return max(0.0, t), d

    def _record_crash(self, kind: str, reason: str, vehicle: int | None) -> None:
        """Record the crash (``reason`` empty: the vehicle's own, ``ground_impact`` or ``tilt``)."""
        t = self.t_s
        if not reason and vehicle is not None:
            reason = self._vehicles[vehicle].crash_reason(kind)
        self._crash = CrashInfo(kind=kind, reason=f"{reason} at t = {t:.3f} s", t_s=t, vehicle=vehicle)


__all__ = [
    "AttitudeSetpoint",
    "BarSnapshot",
    "BarTruth",
    "CrashInfo",
    "Energy",
    "StepMark",
    "VehicleSnapshot",
    "World",
    "WorldSnapshot",
]


class BodyPoseTruth(NamedTuple):
    """True pose of one body: position [m; world ENU] and attitude (w, x, y, z), plain floats.

    ``centre_m`` is the same as ``pos_m`` (the name :class:`BarSnapshot` gives the bar centre)."""

    pos_m: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float]

    @property
    def centre_m(self) -> tuple[float, float, float]:
        return self.pos_m


class PoseSnapshot(NamedTuple):
    """:meth:`World.pose_snapshot`: the tick and the poses of the vehicles and the bar."""

    tick: int
    vehicles: tuple[BodyPoseTruth, BodyPoseTruth]
    bar: BodyPoseTruth


class BarTruth(NamedTuple):
    """:meth:`World.bar_truth`: the bar's geometric centre [m; world ENU], its ends 0 and 1 [m]
    and the heading of its axis (end 0 -> end 1): yaw and pitch [rad], plain floats."""

    centre_m: tuple[float, float, float]
    end_pos_m: tuple[tuple[float, float, float], tuple[float, float, float]]
    yaw_rad: float
    pitch_rad: float


class StepMark(NamedTuple):
    """Something :meth:`World.step` does after physics tick ``tick`` (absolute) without leaving
    its loop: record the poses motion capture sees (``capture``), then give each ``(vehicle,
    setpoint)`` of ``setpoints`` in order (None: motors off)."""

    tick: int
    capture: bool = False
    setpoints: tuple[tuple[int, AttitudeSetpoint | None], ...] = ()
