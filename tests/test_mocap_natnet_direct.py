"""The direct NAT_FRAMEOFDATA parser (natnet_source.parse_frame_direct) against natnet's own
parser: the same fields for every packet that parser reads, a refusal for every one it refuses."""

from __future__ import annotations

import random
import struct
import sys
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import fuzzgen

from groundstation.mocap.natnet_source import _packet_buffer, parse_frame_direct
from sitl.natnet_server import encode_frame

natnet = pytest.importorskip("natnet")
VERSIONS = [(3, 0), (3, 1), (4, 0), (4, 1)]


def _generic(data: bytes, version: tuple[int, int]) -> Any:
    f = natnet.DataFrame.read_from_buffer(_packet_buffer(data, 4), natnet.Version(*version, 0, 0))
    bodies = tuple((rb.id_num, *rb.pos, *rb.rot, rb.tracking_valid) for rb in f.rigid_bodies)
    s = f.suffix
    return (f.prefix.frame_number, bodies, s.timestamp, s.stamp_camera_mid_exposure, s.stamp_transmit)


def _direct(data: bytes, version: tuple[int, int]) -> Any:
    f = parse_frame_direct(data, version)
    return (f.frame_number, f.rigid_bodies, f.timestamp, f.stamp_camera_mid_exposure, f.stamp_transmit)


def _outcome(parse: Any, data: bytes, version: tuple[int, int]) -> str:
    try:
        return repr(parse(data, version))
    except Exception:
        return "refused"


def _packets() -> list[bytes]:
    rng = random.Random(3)
    frames = [d for d in fuzzgen.natnet_datagrams(7, 3000) if len(d) >= 4 and struct.unpack_from("<H", d)[0] == 7]
    for v in VERSIONS:
        bodies = [(i, (0.1 * i, -1.0, 2.5), (0.0, 0.6, 0.0, 0.8), i != 2) for i in (1, 2, 3)]
        frames.append(encode_frame(v, 42, bodies, 12.5, (1, 2, 3)))
    mutated = []
    for d in [d for d in frames if len(d) > 8][:400]:
        b = bytearray(d)
        if rng.random() < 0.5:
            b = b[: rng.randrange(len(b))]
        else:
            for _ in range(rng.randint(1, 4)):
                b[rng.randrange(4, len(b))] = rng.randrange(256)
        mutated.append(bytes(b))
    return frames + mutated


@pytest.mark.parametrize("version", VERSIONS)
def test_direct_parser_agrees_with_natnet(version: tuple[int, int]) -> None:
    packets = _packets()
    read = 0
    for d in packets:
        expected = _outcome(_generic, d, version)
        assert _outcome(_direct, d, version) == expected, (version, d.hex())
        read += expected != "refused"
    assert 0 < read < len(packets)  # both kinds were tried


def test_direct_parser_refuses_hostile_counts_at_once() -> None:
    body = struct.pack("<HHI", 7, 0, 1) + struct.pack("<I", 2**32 - 1) + b"x" * 64  # 4 billion marker sets
    with pytest.raises(Exception):  # noqa: B017 - whichever error: refused
        parse_frame_direct(body, (3, 1))
    with pytest.raises(ValueError):
        parse_frame_direct(body, (2, 6))  # below 3.0: natnet's parser only
