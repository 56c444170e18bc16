"""The flight log as MCAP (``groundstation/log/mcap.py``): read back with the ``mcap`` library, not
with the writer's own code: channels, schemas, message counts, log times, decoded poses, NaN rows,
events, and what a killed writer leaves behind.

The protobuf messages (foxglove.* schemas) are decoded here with a small wire-format reader, so
the test needs no protobuf package; the field numbers are those of Foxglove's published schemas.
"""

from __future__ import annotations

import csv
import json
import math
import shutil
import struct
from pathlib import Path
from typing import Any

import pytest
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader

from groundstation.core.params import PayloadGeometry
from groundstation.log.flightlog import Column
from groundstation.log.mcap import McapSink
from groundstation.log.records import control_columns

PER_CYCLE = {
    "/tf": "foxglove.FrameTransforms",
    "/vehicle0/pose": "foxglove.PoseInFrame",
    "/vehicle1/pose": "foxglove.PoseInFrame",
    "/payload/pose": "foxglove.PoseInFrame",
    "/payload/desired_pose": "foxglove.PoseInFrame",
    "/errors": "groundstation.Errors",
    "/status": "groundstation.Status",
    "/formation": "groundstation.Formation",
    "/commands": "groundstation.Commands",
    "/parameters": "groundstation.Parameters",
}
SIM_ONLY = {"/tensions": "groundstation.Tensions"}
BOUNDED = {"/scene": "foxglove.SceneUpdate", "/plan": "foxglove.SceneUpdate", "/events": "foxglove.Log"}


# -- a protobuf wire-format reader (enough for the foxglove schemas) ---------------------------------
def _varint(data: bytes, i: int) -> tuple[int, int]:
    shift = value = 0
    while True:
        b = data[i]
        i += 1
        value |= (b & 0x7F) << shift
        shift += 7
        if not b & 0x80:
            return value, i


def _fields(data: bytes) -> dict[int, list[Any]]:
    """Field number -> values: int (varint), float (fixed64 double), bytes (length-delimited)."""
    out: dict[int, list[Any]] = {}
    i = 0
    while i < len(data):
        key, i = _varint(data, i)
        num, wire = key >> 3, key & 7
        v: Any
        if wire == 0:
            v, i = _varint(data, i)
        elif wire == 1:
            v = struct.unpack_from("<d", data, i)[0]
            i += 8
        elif wire == 2:
            n, i = _varint(data, i)
            v = data[i : i + n]
            i += n
        elif wire == 5:
            v = struct.unpack_from("<f", data, i)[0]
            i += 4
        else:
            raise AssertionError(f"unexpected wire type {wire}")
        out.setdefault(num, []).append(v)
    return out


def _vec(data: bytes, n: int) -> tuple[float, ...]:
    f = _fields(data)
    return tuple(f.get(k, [0.0])[0] for k in range(1, n + 1))  # proto3 leaves out zeros


def _transforms(data: bytes) -> dict[str, tuple[str, tuple[float, ...], tuple[float, ...]]]:
    """foxglove.FrameTransforms -> child frame: (parent, translation xyz, rotation xyzw)."""
    out = {}
    for raw in _fields(data).get(1, []):
        f = _fields(raw)
        out[f[3][0].decode()] = (
            f[2][0].decode(),
            _vec(f[4][0], 3) if 4 in f else (0.0,) * 3,
            _vec(f[5][0], 4) if 5 in f else (0.0,) * 4,
        )
    return out


def _pose_in_frame(data: bytes) -> tuple[str, tuple[float, ...], tuple[float, ...]]:
    f = _fields(data)
    pose = _fields(f[3][0])
    return f[2][0].decode(), _vec(pose[1][0], 3), _vec(pose[2][0], 4)


def _read(path: Path) -> list[tuple[str, str, int, bytes]]:
    """(topic, schema name, log time, data) of every message, in file order."""
    with open(path, "rb") as f:
        return [
            (ch.topic, sch.name if sch else "", msg.log_time, msg.data)
            for sch, ch, msg in make_reader(f).iter_messages(log_time_order=False)
        ]


def _no_nan_json(text: bytes) -> Any:
    def bad(token: str) -> None:
        raise AssertionError(f"{token} in JSON")

    return json.loads(text, parse_constant=bad)


def _row(columns: list[Column], **values: float) -> list[float]:
    """A row of ``columns``, 0.0 where not given."""
    return [float(values.get(c.name, 0.0)) for c in columns]


# -- a simulated flight -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Column], list[list[float]]]:
    """A simulated task1 flight's log directory, its columns and rows (from the CSV)."""
    from groundstation.setup import load_setup
    from groundstation.sim.runner import run_simulation

    log_dir = tmp_path_factory.mktemp("sim") / "task1"
    run_simulation(load_setup("paper/task1"), log_dir=log_dir)
    columns = [Column(**c) for c in json.loads((log_dir / "columns.json").read_text())]
    with open(log_dir / "timeseries.csv", newline="") as f:
        rd = csv.reader(f)
        assert next(rd) == [c.name for c in columns]
        rows = [[float(v) for v in r] for r in rd]
    return log_dir, columns, rows


@pytest.fixture(scope="module")
def sim_mcap(
    sim_log: tuple[Path, list[Column], list[list[float]]], tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, list[Column], list[list[float]]]:
    """The simulated flight's rows fed to a McapSink of our own (independent of FlightLog)."""
    _, columns, rows = sim_log
    path = tmp_path_factory.mktemp("mcap") / "flight.mcap"
    with McapSink(path, columns, geometry=PayloadGeometry(bar_length_m=1.2)) as sink:
        sink.event(-1.0, "preflight: ok")
        for k, row in enumerate(rows):
            sink.append(row)
            if k == 100:
                sink.event(row[0], "segment 1: line")
        sink.event(rows[-1][0], "crash: bar on the floor")
    return path, columns, rows


def test_channels_schemas_and_counts(sim_mcap: tuple[Path, list[Column], list[list[float]]]) -> None:
    path, _, rows = sim_mcap
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    topics = {
        ch.topic: (summary.schemas[ch.schema_id].name, summary.statistics.channel_message_counts[cid])
        for cid, ch in summary.channels.items()
    }
    assert set(topics) == set(PER_CYCLE) | set(SIM_ONLY) | set(BOUNDED)
    for topic, schema in {**PER_CYCLE, **SIM_ONLY, **BOUNDED}.items():
        assert topics[topic][0] == schema, topic
    for topic in [*PER_CYCLE, *SIM_ONLY]:
        assert topics[topic][1] == len(rows), topic
    duration_s = rows[-1][0] - rows[0][0]
    assert 0 < topics["/scene"][1] <= 30.0 * duration_s + 2  # bounded scene rate (30 Hz of log time)
    assert 0 < topics["/plan"][1] <= duration_s / 2.0 + 2
    assert topics["/events"][1] == 3
    for ch in summary.channels.values():
        assert ch.message_encoding == ("json" if topics[ch.topic][0].startswith("groundstation.") else "protobuf")


def test_log_times_monotonic_from_zero(sim_mcap: tuple[Path, list[Column], list[list[float]]]) -> None:
    path, _, rows = sim_mcap
    msgs = _read(path)
    times = [t for _, _, t, _ in msgs]
    assert times == sorted(times)
    # The preflight event at t = -1 s moved the origin: log time = (t_s + 1 s) in ns.
    assert times[0] == 0
    tf_times = [t for topic, _, t, _ in msgs if topic == "/tf"]
    assert tf_times == [round((r[0] + 1.0) * 1e9) for r in rows]


def test_frame_transform_is_the_row(sim_mcap: tuple[Path, list[Column], list[list[float]]]) -> None:
    path, columns, rows = sim_mcap
    name = [c.name for c in columns]
    tfs = [_transforms(d) for topic, _, _, d in _read(path) if topic == "/tf"]
    for k in (0, len(rows) // 2, len(rows) - 1):
        row, tf = rows[k], tfs[k]
        assert set(tf) == {"vehicle0", "vehicle1", "payload", "payload_desired"}
        for i in range(2):
            parent, trans, rot = tf[f"vehicle{i}"]
            assert parent == "world"
            assert trans == tuple(row[name.index(f"v{i}_{a}_m")] for a in "xyz")
            assert math.isclose(sum(q * q for q in rot), 1.0, rel_tol=1e-9)
        yaw = row[name.index("v0_yaw_rad")]
        roll, pitch = row[name.index("v0_roll_rad")], row[name.index("v0_pitch_rad")]
        qx, qy, qz, qw = tf["vehicle0"][2]
        # The rotated x axis (first column of R) against Rz(yaw) Ry(pitch) Rx(roll) e_x.
        ex = (1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy + qz * qw), 2 * (qx * qz - qy * qw))
        want = (math.cos(yaw) * math.cos(pitch), math.sin(yaw) * math.cos(pitch), -math.sin(pitch))
        assert ex == pytest.approx(want, abs=1e-9)
        # Roll: the rotated z axis's y component is cos(roll) sin(yaw) sin(pitch) - sin(roll) cos(yaw).
        ez_y = 2 * (qy * qz - qx * qw)
        assert ez_y == pytest.approx(
            math.sin(yaw) * math.sin(pitch) * math.cos(roll) - math.cos(yaw) * math.sin(roll), abs=1e-9
        )


def test_bar_and_cables_in_the_scene(sim_mcap: tuple[Path, list[Column], list[list[float]]]) -> None:
    """The payload frame's x axis is the bar, end 0 -> end 1; the cables go from each vehicle to its end."""
    path, columns, rows = sim_mcap
    name = [c.name for c in columns]
    msgs = _read(path)
    k = len(rows) // 2
    t_k = [t for topic, _, t, _ in msgs if topic == "/tf"][k]
    row = rows[k]
    _, _, (qx, qy, qz, qw) = _pose_in_frame([d for topic, _, t, d in msgs if topic == "/payload/pose"][k])
    yaw, pitch = row[name.index("payload_yaw_rad")], row[name.index("payload_pitch_rad")]
    u = (1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy + qz * qw), 2 * (qx * qz - qy * qw))
    assert u == pytest.approx(
        (math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch)), abs=1e-9
    )
    scene = next(d for topic, _, t, d in msgs if topic == "/scene" and t >= t_k)
    t_scene = next(t for topic, _, t, _ in msgs if topic == "/scene" and t >= t_k)
    row = rows[[t for topic, _, t, _ in msgs if topic == "/tf"].index(t_scene)]
    entities = {_fields(e)[3][0].decode(): _fields(e) for e in _fields(scene)[2]}
    assert set(entities) == {"vehicle0", "vehicle1", "payload"}
    payload = entities["payload"]
    cylinder_size = _vec(_fields(payload[10][0])[2][0], 3)
    assert cylinder_size[2] == 1.2  # the geometry's bar length
    centre = [row[name.index(f"payload_{a}_m")] for a in "xyz"]
    yaw, pitch = row[name.index("payload_yaw_rad")], row[name.index("payload_pitch_rad")]
    u = (math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch))
    lines = [_fields(raw) for raw in payload[11]]
    assert len(lines) == 2
    for i, line in enumerate(lines):
        start, end = (_vec(p, 3) for p in line[5])
        assert start == tuple(row[name.index(f"v{i}_{a}_m")] for a in "xyz")
        sign = -1.0 if i == 0 else 1.0
        assert end == pytest.approx([c + sign * 0.6 * e for c, e in zip(centre, u)], abs=1e-9)


def test_json_channels_plot(sim_mcap: tuple[Path, list[Column], list[list[float]]]) -> None:
    path, columns, rows = sim_mcap
    name = [c.name for c in columns]
    msgs = _read(path)
    k = len(rows) // 3
    row = rows[k]
    by_topic = {
        topic: _no_nan_json([d for t2, _, _, d in msgs if t2 == topic][k])
        for topic in ("/errors", "/commands", "/parameters", "/tensions", "/formation", "/status")
    }
    err = by_topic["/errors"]
    assert err["t_s"] == pytest.approx(row[0], rel=1e-8)
    for a in "xyz":
        want = row[name.index(f"payload_des_{a}_m")] - row[name.index(f"payload_{a}_m")]
        assert err[f"{a}_m"] == pytest.approx(want, rel=1e-5, abs=1e-9)
    assert err["norm_m"] == pytest.approx(row[name.index("payload_error_norm_m")], rel=1e-5)
    assert by_topic["/commands"]["vehicle1"]["u_z_1"] == pytest.approx(row[name.index("cmd1_u_z_1")], rel=1e-5)
    assert by_topic["/commands"]["vehicle0"]["thrust_1"] is None  # NaN for climb-rate autopilots
    assert by_topic["/parameters"]["vehicle0"]["b3"] == pytest.approx(row[name.index("theta0_b3_1")], rel=1e-5)
    assert by_topic["/tensions"]["tension1_n"] == pytest.approx(row[name.index("tension1_n")], rel=1e-5)
    assert by_topic["/formation"]["q_des"]["rho_m"] == pytest.approx(row[name.index("q_des_rho_m")], rel=1e-5)
    assert by_topic["/status"]["phase_1"] == row[name.index("phase_1")]


def test_events_are_logs(sim_mcap: tuple[Path, list[Column], list[list[float]]]) -> None:
    path, _, _ = sim_mcap
    logs = [_fields(d) for topic, _, _, d in _read(path) if topic == "/events"]
    assert [f[3][0].decode() for f in logs] == ["preflight: ok", "segment 1: line", "crash: bar on the floor"]
    levels = [f.get(2, [0])[0] for f in logs]
    assert levels == [2, 2, 4]  # foxglove.Log: INFO = 2, ERROR = 4


def test_flight_log_writes_flight_mcap(sim_log: tuple[Path, list[Column], list[list[float]]]) -> None:
    """``run_simulation(..., log_dir=...)`` leaves ``flight.mcap`` (FlightLog's own sink) with a message
    per cycle on every per-cycle channel."""
    log_dir, _, rows = sim_log
    path = log_dir / "flight.mcap"
    assert path.is_file(), f"{path} missing; events.log: {(log_dir / 'events.log').read_text()}"
    counts: dict[str, int] = {}
    for topic, _, _, _ in _read(path):
        counts[topic] = counts.get(topic, 0) + 1
    for topic in [*PER_CYCLE, *SIM_ONLY]:
        assert counts.get(topic) == len(rows), topic


# -- a live flight's rows --------------------------------------------------------------------------------
LIVE = control_columns(("a1", "b1"), truth=False) + [Column("meas0_x_m", "m", "a column the sink does not know")]


def test_nan_rows_give_no_nan_poses(tmp_path: Path) -> None:
    """No payload measured (NaN): no payload pose, transform or scene object; JSON nulls; no error."""
    path = tmp_path / "flight.mcap"
    nan = math.nan
    with McapSink(path, LIVE) as sink:
        for k in range(40):
            t = 0.02 * k
            payload = (
                dict(
                    payload_x_m=nan,
                    payload_y_m=nan,
                    payload_z_m=nan,
                    payload_yaw_rad=nan,
                    payload_pitch_rad=nan,
                    payload_error_norm_m=nan,
                )
                if k % 2
                else {}
            )
            v1 = nan if k == 5 else 2.0
            sink.append(_row(LIVE, t_s=t, v0_x_m=1.0 + t, v1_x_m=v1, payload_des_z_m=1.0, **payload))
    msgs = _read(path)
    count = {t: sum(1 for m in msgs if m[0] == t) for t in {m[0] for m in msgs}}
    assert count["/tf"] == 40 and count["/errors"] == 40
    assert count["/payload/pose"] == 20 and count["/vehicle1/pose"] == 39 and count["/vehicle0/pose"] == 40
    for topic, _, _, data in msgs:
        if topic == "/tf":
            for _, trans, rot in _transforms(data).values():
                assert all(math.isfinite(v) for v in (*trans, *rot))
        elif topic in ("/vehicle0/pose", "/vehicle1/pose", "/payload/pose", "/payload/desired_pose"):
            _, trans, rot = _pose_in_frame(data)
            assert all(math.isfinite(v) for v in (*trans, *rot))
    tf1 = _transforms([d for t, _, _, d in msgs if t == "/tf"][1])
    assert set(tf1) == {"vehicle0", "vehicle1", "payload_desired"}
    errors = [_no_nan_json(d) for t, _, _, d in msgs if t == "/errors"]
    assert errors[1]["z_m"] is None and errors[0]["z_m"] == 1.0
    assert {"a1", "b1"} == set(_no_nan_json(next(d for t, _, _, d in msgs if t == "/parameters"))["vehicle0"])
    assert "/tensions" not in count  # not logged live
    scenes = [_fields(d) for t, _, _, d in msgs if t == "/scene"]
    without = [f for f in scenes if "payload" not in {_fields(e)[3][0].decode() for e in f.get(2, [])}]
    assert without, "no scene at a row without payload"
    for f in without:  # the stale bar is removed, not left where it was
        assert "payload" in {_fields(d)[3][0].decode() for d in f.get(1, [])}


def test_time_never_goes_back(tmp_path: Path) -> None:
    path = tmp_path / "flight.mcap"
    with McapSink(path, LIVE) as sink:
        for t in (0.0, 0.5, 0.4, 1.0):
            sink.append(_row(LIVE, t_s=t))
        sink.event(0.2, "late event")
        sink.append(_row(LIVE, t_s=math.nan))
    times = [t for _, _, t, _ in _read(path)]
    assert times == sorted(times)
    assert [t for topic, _, t, _ in _read(path) if topic == "/tf"] == [
        0,
        500_000_000,
        500_000_000,
        1_000_000_000,
        1_000_000_000,
    ]


def test_bad_rows_and_close(tmp_path: Path) -> None:
    sink = McapSink(tmp_path / "flight.mcap", LIVE)
    with pytest.raises(ValueError, match="row has 3 values"):
        sink.append([0.0, 0.0, 0.0])
    sink.close()
    sink.close()
    sink.append(_row(LIVE))  # after close: ignored, no error
    assert [t for t, _, _, _ in _read(tmp_path / "flight.mcap")] == []
    with pytest.raises(ValueError, match="no t_s"):
        McapSink(tmp_path / "other.mcap", LIVE[1:])


def test_killed_writer_loses_at_most_a_second(tmp_path: Path) -> None:
    """The bytes on disk of a writer that was never closed (a SIGKILL) read back up to the last second."""
    path = tmp_path / "flight.mcap"
    sink = McapSink(path, LIVE)
    rate, duration = 50, 5.0
    for k in range(int(rate * duration)):
        sink.append(_row(LIVE, t_s=k / rate))
    cut = tmp_path / "cut.mcap"
    shutil.copyfile(path, cut)  # what a crash leaves: no summary, no footer
    sink.close()
    last = -1
    with open(cut, "rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Message):
                    last = max(last, record.log_time)
        except (McapError, struct.error, EOFError, ValueError):
            pass  # the unfinished end
    assert last >= (duration - 1.0 - 1.0 / rate) * 1e9
