"""The operator's keys: the key map (kill confirmation), the key reader on a pipe and on a
pseudo-terminal (cbreak mode set and restored), and keys reaching the live runtime's inbox."""

from __future__ import annotations

import asyncio
import os
import pty
import termios

import pytest

from groundstation.cycle import OperatorInbox
from groundstation.mission.flightplan import OperatorAction
from groundstation.runtime.keys import KILL_CONFIRM_S, KeyMapper, KeyReader

A = OperatorAction


def test_keys_map_to_actions() -> None:
    m = KeyMapper()
    assert m.feed(" ", 0.0) == (A.TOGGLE_PAUSE, None)
    assert m.feed("l", 0.1) == (A.LAND, None)
    assert m.feed("L", 0.2) == (A.LAND, None)
    assert m.feed("q", 0.3) == (A.QUIT, None)
    assert m.feed("x", 0.4) == (None, None)  # other keys do nothing
    assert m.feed("y", 0.5) == (None, None)  # y alone is no kill


def test_kill_needs_y_within_the_confirmation_time() -> None:
    m = KeyMapper()
    action, text = m.feed("k", 10.0)
    assert action is None and text is not None and "press y" in text and m.kill_pending
    assert m.feed("y", 10.0 + KILL_CONFIRM_S - 0.1)[0] is A.KILL
    assert not m.kill_pending
    # Too late: the y is an ordinary key (nothing), the kill was not confirmed.
    m.feed("k", 20.0)
    assert m.feed("y", 20.0 + KILL_CONFIRM_S + 0.1) == (None, None)
    # Anything else cancels, and does not do its own action either.
    m.feed("k", 30.0)
    assert m.feed("l", 30.5) == (None, "kill cancelled")
    assert m.feed("y", 30.6) == (None, None)
    # The prompt expires by itself.
    m.feed("k", 40.0)
    assert m.expire(40.0 + 1.0) is None and m.kill_pending
    assert m.expire(40.0 + KILL_CONFIRM_S + 0.01) == "kill not confirmed: cancelled" and not m.kill_pending


def _read_through(data: list[bytes], *, clock: list[float]) -> tuple[list[OperatorAction], list[str]]:
    """Write ``data`` (one chunk per loop turn) into a pipe read by a KeyReader; the actions put."""
    inbox = OperatorInbox()
    messages: list[str] = []
    r, w = os.pipe()

    async def main() -> None:
        with KeyReader(inbox.put, messages.append, fd=r, clock=lambda: clock[0]) as reader:
            written = 0
            for chunk in data:
                os.write(w, chunk)
                written += len(chunk)
                for _ in range(400):  # until the reader has taken this chunk
                    await asyncio.sleep(0.005)
                    if reader.keys_read >= written:
                        break
                clock[0] += 1.0
            os.close(w)  # end of input: the reader stops by itself
            await asyncio.sleep(0.02)

    try:
        asyncio.run(asyncio.wait_for(main(), 10.0))
    finally:
        os.close(r)
    return inbox.drain(), messages


def test_key_bytes_through_a_pipe_reach_the_inbox() -> None:
    actions, messages = _read_through([b" ", b"l", b"q", b"k", b"y"], clock=[0.0])
    assert actions == [A.TOGGLE_PAUSE, A.LAND, A.QUIT, A.KILL]
    assert any("press y" in m for m in messages) and "kill confirmed" in messages


def test_several_keys_in_one_read_and_a_cancelled_kill() -> None:
    actions, messages = _read_through([b"  kx", b"q"], clock=[0.0])
    assert actions == [A.TOGGLE_PAUSE, A.TOGGLE_PAUSE, A.QUIT]
    assert "kill cancelled" in messages


def test_key_reader_sets_cbreak_on_a_terminal_and_restores_it() -> None:
    master, slave = pty.openpty()
    try:
        before = termios.tcgetattr(slave)
        assert before[3] & termios.ICANON and before[3] & termios.ECHO
        inbox = OperatorInbox()
        seen: dict[str, int] = {}

        async def main() -> None:
            with KeyReader(inbox.put, fd=slave):
                mode = termios.tcgetattr(slave)
                seen["lflag"] = mode[3]
                os.write(master, b"l")  # a single key, no Enter: arrives in cbreak mode
                for _ in range(200):
                    if len(inbox):
                        break
                    await asyncio.sleep(0.005)

        asyncio.run(asyncio.wait_for(main(), 10.0))
        assert not seen["lflag"] & termios.ICANON and not seen["lflag"] & termios.ECHO
        assert inbox.drain() == [A.LAND]
        assert termios.tcgetattr(slave) == before  # the terminal as it was
    finally:
        os.close(master)
        os.close(slave)


def test_live_flight_request_reaches_its_inbox() -> None:
    """``LiveFlight.request`` (what the key reader's actions become in ``fly``) queues for the loop."""
    from groundstation.config import DEFAULT_LIVE_CONFIG
    from groundstation.runtime.flight import FlyOptions, LiveFlight
    from groundstation.setup import load_setup

    setup = load_setup("paper/task1", default_config=DEFAULT_LIVE_CONFIG, simulated=False)
    inbox = OperatorInbox()
    flight = LiveFlight(FlyOptions(setup=setup), inbox=inbox)
    flight.request(A.LAND)
    flight.request(A.TOGGLE_PAUSE)
    assert inbox.drain() == [A.LAND, A.TOGGLE_PAUSE]
    with pytest.raises(ValueError):
        inbox.put("jump")  # type: ignore[arg-type]  # not an action: refused at once
