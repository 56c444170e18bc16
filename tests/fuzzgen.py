"""Seeded hostile datagrams for tests/test_fuzz.py: random and mutated MAVLink 1/2 packets and
NatNet packets, none of which is a well-formed packet a configured vehicle or rigid body could
have sent (those are indistinguishable from the genuine ones without signing).

Every generator takes a ``random.Random`` and returns bytes; :func:`mavlink_datagrams` and
:func:`natnet_datagrams` make a reproducible list from a seed.
"""

from __future__ import annotations

import math
import random
import struct
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink

from sitl.natnet_server import encode_frame

CONFIGURED_SYSIDS = frozenset({1, 2})
CONFIGURED_BODIES = frozenset({1, 2, 3})
_SPECIAL_FLOATS = (math.nan, math.inf, -math.inf, 1e38, -1e38, 0.0, -0.0, 1e-45, 3.4e38)


def _float(rng: random.Random) -> float:
    r = rng.random()
    if r < 0.2:
        return rng.choice(_SPECIAL_FLOATS)
    if r < 0.6:
        return rng.uniform(-10.0, 10.0)
    return struct.unpack("<f", rng.randbytes(4))[0]


def _int(rng: random.Random, bits: int, signed: bool = False) -> int:
    v = rng.getrandbits(bits)
    if rng.random() < 0.3:
        v = rng.choice((0, (1 << bits) - 1, 1 << (bits - 1), 1))
    return v - (1 << bits) if signed and v >= 1 << (bits - 1) else v


_TYPE_BITS = {"uint8_t": 8, "int8_t": 8, "uint16_t": 16, "int16_t": 16, "uint32_t": 32, "int32_t": 32}
_TYPE_BITS |= {"uint64_t": 64, "int64_t": 64}

TEMPLATES = tuple(
    mavlink.mavlink_map[i]
    for i in (
        mavlink.MAVLINK_MSG_ID_HEARTBEAT,
        mavlink.MAVLINK_MSG_ID_ODOMETRY,
        mavlink.MAVLINK_MSG_ID_ATTITUDE,
        mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
        mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
        mavlink.MAVLINK_MSG_ID_COMMAND_ACK,
        mavlink.MAVLINK_MSG_ID_COMMAND_LONG,
        mavlink.MAVLINK_MSG_ID_STATUSTEXT,
        mavlink.MAVLINK_MSG_ID_TIMESYNC,
        mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
        mavlink.MAVLINK_MSG_ID_SYS_STATUS,
        mavlink.MAVLINK_MSG_ID_BATTERY_STATUS,
        mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN,
        mavlink.MAVLINK_MSG_ID_HOME_POSITION,
        mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
        mavlink.MAVLINK_MSG_ID_PARAM_VALUE,
        mavlink.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET,
        mavlink.MAVLINK_MSG_ID_ATTITUDE_TARGET,
        mavlink.MAVLINK_MSG_ID_SETUP_SIGNING,
    )
)


def _field(rng: random.Random, ftype: str) -> float | int:
    if ftype in ("float", "double"):
        return _float(rng)
    return _int(rng, _TYPE_BITS[ftype], signed=not ftype.startswith("u"))


def random_message(rng: random.Random) -> mavlink.MAVLink_message:
    """A message of a type the ground station reads, every field random (NaN, inf, extremes)."""
    cls = rng.choice(TEMPLATES)
    args: list[object] = []
    for ftype, length in zip(cls.fieldtypes, cls.array_lengths, strict=True):
        if ftype == "char":
            args.append(bytes(rng.randrange(32, 127) for _ in range(rng.randrange(0, max(1, length) + 1))))
        elif length:
            args.append([_field(rng, ftype) for _ in range(length)])
        else:
            args.append(_field(rng, ftype))
    return cls(*args)


def _packer(sysid: int, compid: int, seq: int) -> mavlink.MAVLink:
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.seq = seq
    return mav


def _foreign_sysid(rng: random.Random) -> int:
    while True:
        s = rng.randrange(0, 256)
        if s not in CONFIGURED_SYSIDS:
            return s


def _pack(rng: random.Random, sysid: int, *, v1: bool = False) -> bytes:
    msg = random_message(rng)
    try:
        return bytes(msg.pack(_packer(sysid, rng.randrange(256), rng.randrange(256)), force_mavlink1=v1))
    except Exception:  # a field value pymavlink cannot pack (e.g. a message id beyond MAVLink 1)
        return bytes(rng.randbytes(rng.randrange(1, 40)))


_checker = mavlink.MAVLink(None)
_checker.robust_parsing = True


def genuine_looking(data: bytes) -> bool:
    """True if ``data`` parses into a message from a configured system (such bytes are left out)."""
    global _checker
    try:
        msgs = _checker.parse_buffer(data) or []
    except Exception:
        msgs = []
    if _checker.buf_len():
        _checker = mavlink.MAVLink(None)
        _checker.robust_parsing = True
    return any(
        m.get_type() not in ("BAD_DATA",)
        and not m.get_type().startswith("UNKNOWN")
        and m.get_srcSystem() in CONFIGURED_SYSIDS
        for m in msgs
    )


def _mutate(rng: random.Random, data: bytes) -> bytes:
    b = bytearray(data)
    for _ in range(rng.randrange(1, 5)):
        if not b:
            break
        i = rng.randrange(len(b))
        op = rng.random()
        if op < 0.6:
            b[i] ^= 1 << rng.randrange(8)
        elif op < 0.8:
            b[i] = rng.randrange(256)
        elif op < 0.9:
            del b[i]
        else:
            b.insert(i, rng.randrange(256))
    return bytes(b)


def _valid_foreign(rng: random.Random) -> bytes:  # valid CRC, mutated fields, wrong sysid
    return _pack(rng, _foreign_sysid(rng), v1=rng.random() < 0.3)


def _mutated_own(rng: random.Random) -> bytes:  # a configured sysid's packet with bytes changed
    return _mutate(rng, _pack(rng, rng.choice(sorted(CONFIGURED_SYSIDS)), v1=rng.random() < 0.3))


def _truncated(rng: random.Random) -> bytes:
    p = _pack(rng, rng.randrange(256), v1=rng.random() < 0.3)
    return p[: rng.randrange(0, len(p))]


def _wrong_crc(rng: random.Random) -> bytes:
    p = bytearray(_pack(rng, rng.randrange(256), v1=rng.random() < 0.3))
    crc_at = len(p) - 2
    p[crc_at] ^= rng.randrange(1, 256)
    return bytes(p)


def _huge_length(rng: random.Random) -> bytes:
    p = bytearray(_pack(rng, rng.randrange(256), v1=rng.random() < 0.3))
    if len(p) > 1:
        p[1] = rng.choice((255, 254, rng.randrange(256)))
    if rng.random() < 0.5:
        p += rng.randbytes(rng.randrange(0, 300))
    return bytes(p)


def _signed_garbage(rng: random.Random) -> bytes:  # incompat flag "signed", junk signature
    p = bytearray(_pack(rng, rng.randrange(256)))
    if p and p[0] == 0xFD:
        p[2] |= rng.choice((0x01, 0x02, 0xFF))
        p += rng.randbytes(rng.choice((13, 5, 0, 40)))
    return bytes(p)


def _random_bytes(rng: random.Random) -> bytes:
    n = rng.choice((0, 1, 2, 5, 10, 12, 13, 25, 60, 100, 280, 1000))
    data = bytearray(rng.randbytes(n))
    if data and rng.random() < 0.5:
        data[0] = rng.choice((0xFD, 0xFE))
    return bytes(data)


def _several(rng: random.Random) -> bytes:  # packets and junk in one datagram
    parts = [
        rng.choice((_valid_foreign, _mutated_own, _random_bytes, _truncated))(rng) for _ in range(rng.randrange(2, 5))
    ]
    return b"".join(parts)


MAVLINK_KINDS: tuple[tuple[str, float, Callable[[random.Random], bytes]], ...] = (
    ("valid packet, foreign sysid, random fields", 0.22, _valid_foreign),
    ("own sysid, bytes mutated", 0.22, _mutated_own),
    ("truncated", 0.10, _truncated),
    ("wrong CRC", 0.10, _wrong_crc),
    ("huge or wrong length", 0.08, _huge_length),
    ("signed flag, junk signature", 0.08, _signed_garbage),
    ("random bytes", 0.12, _random_bytes),
    ("several in one datagram", 0.08, _several),
)


def mavlink_datagrams(seed: int, n: int) -> list[bytes]:
    """``n`` hostile MAVLink datagrams (MAVLink 1 and 2), reproducible from ``seed``."""
    rng = random.Random(seed)
    kinds = [k[2] for k in MAVLINK_KINDS]
    weights = [k[1] for k in MAVLINK_KINDS]
    out: list[bytes] = []
    while len(out) < n:
        data = rng.choices(kinds, weights)[0](rng)
        if data and not genuine_looking(data):
            out.append(data[:65000])
    return out


# -- NatNet --------------------------------------------------------------------------------------


def _frame(rng: random.Random) -> bytes:
    version = rng.choice(((4, 1), (3, 1), (3, 0), (2, 9)))
    bodies = []
    for _ in range(rng.randrange(0, 6)):
        body_id = rng.randrange(4, 2**31) if rng.random() < 0.5 else rng.randrange(4, 64)
        pos = tuple(_float(rng) for _ in range(3))
        q = tuple(_float(rng) for _ in range(4))
        bodies.append((body_id, pos, q, rng.random() < 0.5))
    stamps = (rng.getrandbits(64), rng.getrandbits(64), rng.getrandbits(64))
    try:
        return encode_frame(version, rng.getrandbits(32), bodies, _float(rng), stamps)  # type: ignore[arg-type]
    except (struct.error, ValueError, OverflowError):  # a stamp the 4.1 header cannot hold
        return encode_frame(version, rng.getrandbits(32), bodies, rng.uniform(0.0, 1e6), stamps)  # type: ignore[arg-type]


def _natnet_invalid_own(rng: random.Random) -> bytes:
    """A frame of the configured bodies that cannot be a measurement: non-finite pose, or flagged
    untracked (a well-formed, finite, tracked pose would be indistinguishable from the truth)."""
    version = rng.choice(((4, 1), (3, 1)))
    bodies = []
    for body_id in sorted(CONFIGURED_BODIES):
        pos = [rng.uniform(-3.0, 3.0) for _ in range(3)]
        q = [0.0, 0.0, 0.0, 1.0]
        valid = rng.random() < 0.7
        if valid:  # then poison it
            target = pos if rng.random() < 0.5 else q
            target[rng.randrange(len(target))] = rng.choice((math.nan, math.inf, -math.inf))
        bodies.append((body_id, tuple(pos), tuple(q), valid))
    return encode_frame(version, rng.getrandbits(32), bodies, rng.uniform(0.0, 1e5), (0, 0, 0))  # type: ignore[arg-type]


def _natnet_mutated(rng: random.Random) -> bytes:
    """A frame with bytes changed where it cannot keep a configured body well-formed: the header
    (message id, length) and the counts."""
    b = bytearray(_frame(rng))
    target = rng.choice(("id", "length", "counts", "truncate"))
    if target == "id":
        b[0:2] = struct.pack("<H", rng.choice((0, 1, 3, 5, 7, 9, 10, 99, 65535)))
    elif target == "length":
        b[2:4] = struct.pack("<H", rng.randrange(65536))
    elif target == "counts" and len(b) > 12:
        b[8:12] = struct.pack("<I", rng.choice((2**31, 2**32 - 1, 1000, rng.getrandbits(32))))
    else:
        del b[rng.randrange(len(b)) :]
    return bytes(b)


def _natnet_random(rng: random.Random) -> bytes:
    head = struct.pack("<HH", rng.choice((1, 3, 5, 7, 10, rng.randrange(65536))), rng.randrange(65536))
    return head + rng.randbytes(rng.choice((0, 4, 20, 100, 500)))


NATNET_KINDS: tuple[tuple[str, float, Callable[[random.Random], bytes]], ...] = (
    ("frame of unconfigured bodies, random poses and stamps", 0.25, _frame),
    ("frame of the configured bodies, non-finite or untracked", 0.15, _natnet_invalid_own),
    ("frame with header or counts mutated, or truncated", 0.35, _natnet_mutated),
    ("random bytes behind a NatNet header", 0.25, _natnet_random),
)


def natnet_datagrams(seed: int, n: int) -> list[bytes]:
    """``n`` hostile NatNet datagrams, reproducible from ``seed``."""
    rng = random.Random(seed)
    kinds = [k[2] for k in NATNET_KINDS]
    weights = [k[1] for k in NATNET_KINDS]
    return [rng.choices(kinds, weights)[0](rng) for _ in range(n)]
