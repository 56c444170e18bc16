"""MAVLink 2 message signing of the simulated vehicles, as PX4 does it with a key on its SD card.

With a key every packet a vehicle sends is signed, and a packet it receives is handled only if it
carries a valid signature with a fresh timestamp: unsigned (and MAVLink 1) packets, bad signatures
and replayed timestamps are dropped and counted (``LinkStats.rejected_*``), and logged at most once
every :data:`REJECT_LOG_PERIOD_S`. Unlike PX4 no unsigned message is let through (PX4 accepts a
few, e.g. RADIO_STATUS); there is no radio here.

The key file is the ground station's (the same file may configure both):

* 64 hexadecimal digits (text, surrounding whitespace ignored);
* 32 raw bytes (the key);
* 40 raw bytes: PX4's ``/mavlink/mavlink-signing-key.bin`` layout, the key then the timestamp
  (little-endian uint64).

It must not be accessible to group or others (mode 0600). The signing timestamp (10 us units
since 2015-01-01 UTC) starts at the larger of the wall clock and the value stored in
``KEYFILE.timestamp`` plus one, follows the wall clock, and is stored every
:data:`TIMESTAMP_SAVE_PERIOD_S` while sending and on close, never decreasing.

Written independently of the ground station's ``groundstation/link/signing.py`` (``sitl`` imports
nothing from ``groundstation``), so that the loopback tests check one against the other.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import stat
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

EPOCH_2015_UNIX_S = 1420070400
UNITS_PER_S = 100_000
MAX_TIMESTAMP = (1 << 48) - 1
NEW_STREAM_WINDOW = 60 * UNITS_PER_S
TIMESTAMP_SAVE_PERIOD_S = 10.0
REJECT_LOG_PERIOD_S = 10.0


class SigningError(ValueError):
    """An unusable key or timestamp file (the message names it)."""


def now_timestamp(unix_s: float | None = None) -> int:
    """Signing timestamp of ``unix_s`` (default now) [10 us since 2015-01-01 UTC]."""
    t = time.time() if unix_s is None else unix_s
    return max(0, int((t - EPOCH_2015_UNIX_S) * UNITS_PER_S))


def timestamp_file(key_file: str | Path) -> Path:
    """``KEYFILE.timestamp``, beside the key."""
    p = Path(key_file)
    return p.parent / (p.name + ".timestamp")


def read_key(path: str | Path) -> tuple[bytes, int]:
    """(secret, timestamp stored in a PX4-layout file or 0) of a key file; :class:`SigningError` if unusable."""
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY)
    except FileNotFoundError:
        raise SigningError(f"{p}: signing key file not found") from None
    except OSError as exc:
        raise SigningError(f"{p}: cannot read the signing key: {exc.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise SigningError(f"{p}: signing key is not a regular file")
        if st.st_mode & 0o077:
            raise SigningError(
                f"{p}: signing key is accessible to group or others (mode {stat.S_IMODE(st.st_mode):03o}); chmod 600 it"
            )
        raw = os.read(fd, 4097)
    finally:
        os.close(fd)
    stripped = raw.strip()
    stored = 0
    if len(stripped) == 64 and all(chr(c) in "0123456789abcdefABCDEF" for c in stripped):
        key = bytes.fromhex(stripped.decode("ascii"))
    elif len(raw) == 32:
        key = raw
    elif len(raw) == 40:
        key, stored = raw[:32], min(int.from_bytes(raw[32:], "little"), MAX_TIMESTAMP)
    else:
        raise SigningError(f"{p}: not a signing key ({len(raw)} bytes; want 64 hex digits, 32 or 40 raw bytes)")
    if key == bytes(32):
        raise SigningError(f"{p}: the signing key is all zeros")
    return key, stored


def load_timestamp(path: Path) -> int:
    """The stored timestamp, 0 without a file."""
    try:
        text = path.read_text(encoding="ascii").strip()
    except FileNotFoundError:
        return 0
    except (OSError, UnicodeDecodeError) as exc:
        raise SigningError(f"{path}: cannot read the signing timestamp: {exc}") from None
    if not text.isdigit() or int(text) > MAX_TIMESTAMP:
        raise SigningError(f"{path}: not a signing timestamp (one decimal number)")
    return int(text)


def store_timestamp(path: Path, value: int) -> None:
    """Write ``value`` unless a larger one is stored (write a temporary file, then rename)."""
    try:
        old = load_timestamp(path)
    except SigningError:
        old = 0
    if value <= old:
        return
    tmp = path.parent / f".{path.name}.{os.getpid()}.sitl.tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        os.write(fd, f"{min(value, MAX_TIMESTAMP)}\n".encode("ascii"))
    finally:
        os.close(fd)
    os.replace(tmp, path)


class _Parser(mavlink.MAVLink):  # type: ignore[misc]  # pymavlink has no type stubs
    """A robust parser whose signature check is :meth:`VehicleSigning.verify`."""

    def __init__(self, owner: VehicleSigning, on_reject: Callable[[str], None]) -> None:
        super().__init__(None, srcSystem=0, srcComponent=0)
        self.robust_parsing = True
        self.signing = owner.state
        self.owner = owner
        self.on_reject = on_reject
        self.signature_checked = False

    def decode(self, msgbuf: bytearray) -> Any:
        self.signature_checked = False
        return super().decode(msgbuf)

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:
        self.signature_checked = True
        why = self.owner.verify(msgbuf, srcSystem, srcComponent)
        if why is not None:
            self.on_reject(why)
        return why is None

    def refuse_unsigned(self) -> bool:
        if self.signature_checked:  # asked again after a failed signature: counted already
            self.signature_checked = False
        else:
            self.on_reject("unsigned")
        return False


def _allow_unsigned(mav: Any, msg_id: int) -> bool:
    return bool(mav.refuse_unsigned()) if isinstance(mav, _Parser) else False


class VehicleSigning:
    """One key for every link of the simulator (PX4 signs all its links with its one key)."""

    def __init__(self, key_file: str | Path, *, link_id: int = 0) -> None:
        self.key_file = Path(key_file)
        self.key, stored_in_key = read_key(self.key_file)
        self.timestamp_path = timestamp_file(self.key_file)
        self.state = mavlink.MAVLinkSigning()
        self.state.secret_key = self.key
        self.state.link_id = link_id & 0xFF
        self.state.sign_outgoing = True
        self.state.allow_unsigned_callback = _allow_unsigned
        stored = max(load_timestamp(self.timestamp_path), stored_in_key)
        self.state.timestamp = min(MAX_TIMESTAMP, max(now_timestamp(), stored + 1))
        self._saved_at = time.monotonic()
        try:
            store_timestamp(self.timestamp_path, int(self.state.timestamp))
        except OSError as exc:
            raise SigningError(f"{self.timestamp_path}: cannot store the signing timestamp: {exc.strerror}") from None

    def encoder(self, sink: Any, sysid: int, compid: int) -> Any:
        """A codec writing signed packets to ``sink``."""
        enc = mavlink.MAVLink(sink, srcSystem=sysid, srcComponent=compid)
        enc.signing = self.state
        return enc

    def parser(self, on_reject: Callable[[str], None]) -> Any:
        """A robust parser that drops what is not validly signed, telling ``on_reject`` why."""
        return _Parser(self, on_reject)

    def before_send(self) -> None:
        """Never behind the wall clock; stored every save period."""
        now = now_timestamp()
        if now > self.state.timestamp:
            self.state.timestamp = min(now, MAX_TIMESTAMP)
        if time.monotonic() - self._saved_at >= TIMESTAMP_SAVE_PERIOD_S:
            self.save()

    def save(self) -> None:
        """Store the timestamp (errors are logged by the caller)."""
        self._saved_at = time.monotonic()
        store_timestamp(self.timestamp_path, int(self.state.timestamp))

    def verify(self, msgbuf: bytearray, sysid: int, compid: int) -> str | None:
        """None for a genuine, fresh signed packet, else why it is dropped (signature first)."""
        if len(msgbuf) < 25:
            return "bad signature"
        digest = hashlib.sha256(self.key + bytes(msgbuf[:-6])).digest()[:6]
        if not hmac.compare_digest(digest, bytes(msgbuf[-6:])):
            return "bad signature"
        stamp = int.from_bytes(bytes(msgbuf[-12:-6]), "little")
        stream = (msgbuf[-13], sysid, compid)
        previous = self.state.stream_timestamps.get(stream)
        if previous is not None and stamp <= previous:
            return "replayed"
        if previous is None and stamp + NEW_STREAM_WINDOW < self.state.timestamp:
            return "replayed"
        self.state.stream_timestamps[stream] = stamp
        self.state.timestamp = max(int(self.state.timestamp), stamp)
        return None
