"""MAVLink 2 message signing of the ground station's links: the key file, the timestamp, the check.

One key signs every packet the ground station sends and must have signed every packet it accepts
(the vehicles' telemetry); unsigned packets, MAVLink 1 packets (which cannot be signed), bad
signatures and replayed timestamps are dropped before any subscriber sees them, and counted.

Key file (``links.signing.key_file`` of the pair config, relative to the config file), one of:

* 64 hexadecimal digits (text, surrounding whitespace ignored): what ``groundstation keygen``
  writes;
* 32 raw bytes: the key itself;
* 40 raw bytes: PX4's ``/mavlink/mavlink-signing-key.bin`` (the key, then the signing timestamp as
  a little-endian uint64), so a vehicle's file can be used as it is.

The file must not be readable or writable by group or others (``chmod 600``), like an SSH key;
an all-zero key is refused (PX4 reads it as "signing off").

Timestamp. A signed packet carries a 48-bit timestamp in 10 microsecond units since
2015-01-01 00:00 UTC, which must grow packet by packet for each (link id, system id, component id)
across sessions, or the receiver drops the packets as replayed. The ground station starts from the
larger of the wall clock and the timestamp stored in ``KEYFILE.timestamp`` (decimal text, written
every :data:`TIMESTAMP_SAVE_PERIOD_S` while sending and on close, never decreasing), and never lets
its outgoing timestamp fall behind the wall clock.

Receiving. pymavlink's own check records a stream's timestamp before it looks at the signature,
so one forged packet with a huge timestamp would make every later genuine packet of that stream
look replayed; :class:`LinkSigning` checks the signature first (constant time) and only then the
timestamp (strictly increasing per stream; a new stream at most one minute behind our time).
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
import stat
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pymavlink.dialects.v20 import common as mavlink

from .errors import LinkError

if TYPE_CHECKING:
    import typer

MAVLINK_EPOCH_UNIX_S = 1420070400
"""2015-01-01 00:00:00 UTC as a Unix time [s]: the origin of signing timestamps."""
TIMESTAMP_UNITS_PER_S = 100_000
"""Signing timestamps count 10 microsecond units."""
TIMESTAMP_MAX = (1 << 48) - 1
NEW_STREAM_WINDOW = 60 * TIMESTAMP_UNITS_PER_S
"""A stream never heard before may start at most one minute behind our own timestamp (the spec's rule)."""
TIMESTAMP_SAVE_PERIOD_S = 10.0
"""How often the timestamp is written while packets are sent [s] (the spec asks for at least once a minute)."""
KEY_LENGTH = 32
PX4_KEY_FILE_LENGTH = 40
SIGNATURE_BLOCK_LENGTH = 13


class SigningKeyError(LinkError, ValueError):
    """A key or timestamp file that cannot be used; the message names the file and what to do."""


def timestamp_now(unix_time_s: float | None = None) -> int:
    """The signing timestamp of ``unix_time_s`` (default: now) [10 us since 2015-01-01 UTC]."""
    t = time.time() if unix_time_s is None else unix_time_s
    return max(0, int((t - MAVLINK_EPOCH_UNIX_S) * TIMESTAMP_UNITS_PER_S))


def timestamp_path(key_file: str | Path) -> Path:
    """Where the signing timestamp of ``key_file`` is kept: ``KEYFILE.timestamp`` beside it."""
    p = Path(key_file)
    return p.with_name(p.name + ".timestamp")


def _check_private(path: Path, st: os.stat_result) -> None:
    if not stat.S_ISREG(st.st_mode):
        raise SigningKeyError(f"{path}: signing key is not a regular file")
    if st.st_mode & 0o077:
        raise SigningKeyError(
            f"{path}: signing key is accessible to group or others (mode {stat.S_IMODE(st.st_mode):03o}); "
            f"run chmod 600 {path}"
        )


@dataclass(frozen=True)
class SigningKey:
    """A loaded key.

    Attributes:
        path: the key file.
        secret: the 32-byte secret.
        file_timestamp: the timestamp stored inside a PX4 40-byte key file (0 for other formats).
    """

    path: Path
    secret: bytes
    file_timestamp: int = 0

    def __repr__(self) -> str:  # never print the secret
        return f"SigningKey({str(self.path)!r})"


def load_key(path: str | Path) -> SigningKey:
    """Read and check a key file (module docstring); :class:`SigningKeyError` naming the file if unusable."""
    p = Path(path)
    try:
        with open(p, "rb") as f:
            _check_private(p, os.fstat(f.fileno()))
            data = f.read(4097)
    except FileNotFoundError:
        raise SigningKeyError(f"{p}: signing key file not found (create one with: groundstation keygen {p})") from None
    except OSError as exc:
        raise SigningKeyError(f"{p}: cannot read the signing key: {exc.strerror}") from None
    file_ts = 0
    text = data.strip()
    if len(text) == 2 * KEY_LENGTH and all(c in b"0123456789abcdefABCDEF" for c in text):
        secret = bytes.fromhex(text.decode("ascii"))
    elif len(data) == KEY_LENGTH:
        secret = data
    elif len(data) == PX4_KEY_FILE_LENGTH:
        secret = data[:KEY_LENGTH]
        file_ts = min(int.from_bytes(data[KEY_LENGTH:], "little"), TIMESTAMP_MAX)
    else:
        raise SigningKeyError(
            f"{p}: not a signing key ({len(data)} bytes; expected 64 hex digits, 32 raw bytes, or PX4's "
            f"40-byte key + timestamp)"
        )
    if not any(secret):
        raise SigningKeyError(f"{p}: the signing key is all zeros (PX4 reads that as signing off)")
    return SigningKey(p, secret, file_ts)


def write_new_key(path: str | Path) -> Path:
    """Create a new random key file at ``path`` (64 hex digits, mode 0600); never overwrites a file."""
    p = Path(path)
    try:
        fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        raise SigningKeyError(
            f"{p}: exists; not overwritten (a new key would lock out every vehicle set up with it)"
        ) from None
    except OSError as exc:
        raise SigningKeyError(f"{p}: cannot create the key file: {exc.strerror}") from None
    try:
        os.fchmod(fd, 0o600)  # whatever the umask
        os.write(fd, (secrets.token_bytes(KEY_LENGTH).hex() + "\n").encode("ascii"))
    finally:
        os.close(fd)
    return p


def read_timestamp(path: str | Path) -> int:
    """The stored timestamp of a ``.timestamp`` file; 0 if there is none; :class:`SigningKeyError` if unreadable."""
    p = Path(path)
    try:
        text = p.read_text(encoding="ascii").strip()
    except FileNotFoundError:
        return 0
    except (OSError, UnicodeDecodeError) as exc:
        raise SigningKeyError(f"{p}: cannot read the signing timestamp: {exc}") from None
    if not text.isdigit() or int(text) > TIMESTAMP_MAX:
        raise SigningKeyError(f"{p}: not a signing timestamp (one decimal number expected); delete it to start again")
    return int(text)


def write_timestamp(path: str | Path, value: int) -> int:
    """Store ``value`` unless the file already holds a larger one (atomic replace); returns what is stored."""
    p = Path(path)
    try:
        stored = read_timestamp(p)
    except SigningKeyError:
        stored = 0
    value = min(max(int(value), stored), TIMESTAMP_MAX)
    if value == stored and p.exists():
        return value
    tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        os.write(fd, f"{value}\n".encode("ascii"))
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, p)
    return value


RejectHandler = Callable[[str], None]
"""Told the reason of each dropped packet: ``"unsigned"``, ``"bad signature"`` or ``"replayed"``."""


class _SignedMAVLink(mavlink.MAVLink):  # type: ignore[misc]  # pymavlink has no type stubs
    """pymavlink's codec with our signature check (signature first, then the timestamp)."""

    def __init__(self, owner: LinkSigning, on_reject: RejectHandler | None, **kw: Any) -> None:
        super().__init__(None, **kw)
        self.signing = owner.state
        self.robust_parsing = True
        self._owner = owner
        self._on_reject = on_reject
        self._checked_signature = False

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:
        self._checked_signature = True
        reason = self._owner.check(msgbuf, srcSystem, srcComponent)
        if reason is not None and self._on_reject is not None:
            self._on_reject(reason)
        return reason is None

    def unsigned(self, msg_id: int) -> bool:
        """Never accept an unsigned packet (pymavlink asks this for unsigned packets, and again after a
        failed signature, which is counted once)."""
        if self._checked_signature:
            self._checked_signature = False
        elif self._on_reject is not None:
            self._on_reject("unsigned")
        return False

    def decode(self, msgbuf: bytearray) -> Any:
        self._checked_signature = False
        return super().decode(msgbuf)


def _refuse_unsigned(mav: Any, msg_id: int) -> bool:
    """pymavlink's ``allow_unsigned_callback`` of the shared state: asks the parser that decodes."""
    return bool(mav.unsigned(msg_id)) if isinstance(mav, _SignedMAVLink) else False


class LinkSigning:
    """The signing state of one process: one key, one outgoing timestamp, the streams heard.

    Shared by all the ground station's connections (``MavConnection(signing=...)``).

    Args:
        key: the loaded key.
        link_id: the signature's link id of our packets (0..255).
        wall_clock: Unix time [s] (for the timestamp).
        monotonic: for the save period [s].
    """

    def __init__(
        self,
        key: SigningKey,
        *,
        link_id: int = 0,
        wall_clock: Callable[[], float] = time.time,
        monotonic: Callable[[], float] = time.monotonic,
    ) -> None:
        if not 0 <= link_id <= 255:
            raise ValueError(f"link_id: 0..255, got {link_id}")
        self.key = key
        self.timestamp_file = timestamp_path(key.path)
        self._wall = wall_clock
        self._monotonic = monotonic
        self.state = mavlink.MAVLinkSigning()
        self.state.secret_key = key.secret
        self.state.link_id = link_id
        self.state.sign_outgoing = True
        self.state.allow_unsigned_callback = _refuse_unsigned
        stored = max(read_timestamp(self.timestamp_file), key.file_timestamp)
        self.state.timestamp = min(TIMESTAMP_MAX, max(timestamp_now(self._wall()), stored + 1))
        self._last_save = -float("inf")
        try:
            self.save()
        except OSError as exc:
            raise SigningKeyError(
                f"{self.timestamp_file}: cannot store the signing timestamp: {exc.strerror}"
            ) from None

    @classmethod
    def open(cls, key_file: str | Path, **kw: Any) -> LinkSigning:
        """Load ``key_file`` and its timestamp; :class:`SigningKeyError` naming the file if unusable."""
        return cls(load_key(key_file), **kw)

    @property
    def timestamp(self) -> int:
        """The timestamp the next signed packet carries [10 us since 2015-01-01 UTC]."""
        return int(self.state.timestamp)

    def encoder(self, system_id: int, component_id: int) -> Any:
        """A pymavlink codec that signs what it packs (call :meth:`before_send` before each packet)."""
        enc = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        enc.signing = self.state
        return enc

    def parser(self, on_reject: RejectHandler | None = None) -> Any:
        """A robust pymavlink parser that drops (and reports) unsigned and badly signed packets."""
        return _SignedMAVLink(self, on_reject)

    def before_send(self) -> None:
        """Keep the outgoing timestamp at or after the wall clock; store it every save period."""
        now = timestamp_now(self._wall())
        if now > self.state.timestamp:
            self.state.timestamp = min(now, TIMESTAMP_MAX)
        if self._monotonic() - self._last_save >= TIMESTAMP_SAVE_PERIOD_S:
            self.save()

    def save(self) -> None:
        """Store the timestamp (never backwards); an unwritable file is reported by :meth:`open` already."""
        self._last_save = self._monotonic()
        write_timestamp(self.timestamp_file, self.state.timestamp)

    def check(self, msgbuf: bytearray, src_system: int, src_component: int) -> str | None:
        """None if the signed packet ``msgbuf`` is genuine and new, else why it is dropped."""
        if len(msgbuf) < SIGNATURE_BLOCK_LENGTH + 12:
            return "bad signature"
        expected = hashlib.sha256(self.key.secret + bytes(msgbuf[:-6])).digest()[:6]
        if not hmac.compare_digest(expected, bytes(msgbuf[-6:])):
            return "bad signature"
        link_id = msgbuf[-SIGNATURE_BLOCK_LENGTH]
        ts = int.from_bytes(bytes(msgbuf[-12:-6]), "little")
        stream = (link_id, src_system, src_component)
        last = self.state.stream_timestamps.get(stream)
        if last is not None and ts <= last:
            return "replayed"
        if last is None and ts + NEW_STREAM_WINDOW < self.state.timestamp:
            return "replayed"
        self.state.stream_timestamps[stream] = ts
        if ts > self.state.timestamp:
            self.state.timestamp = ts
        return None


def open_signing(key_file: str | None, **kw: Any) -> LinkSigning | None:
    """:class:`LinkSigning` for a configured key file, None when signing is off (empty or None)."""
    return LinkSigning.open(key_file, **kw) if key_file else None


def register(app: typer.Typer) -> None:
    """Add ``groundstation keygen PATH`` to the command line (a typer app)."""
    import typer

    @app.command()
    def keygen(
        path: Path = typer.Argument(
            ..., help="Key file to create (never overwritten); name it in links.signing.key_file."
        ),
    ) -> None:
        """Create a new MAVLink 2 signing key (32 random bytes as 64 hex digits, mode 0600)."""
        from rich.console import Console

        try:
            write_new_key(path)
        except SigningKeyError as exc:
            Console(stderr=True).print(f"[bold red]error:[/] {exc}", highlight=False, markup=False, soft_wrap=True)
            raise typer.Exit(2) from None
        Console().print(
            f"signing key written to {path} (mode 0600); set links.signing.key_file in the pair config and "
            "send it to each vehicle once over USB (docs/link.md, Signing)",
            highlight=False,
            markup=False,
        )
