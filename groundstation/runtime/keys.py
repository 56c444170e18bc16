"""The operator's keys on the terminal: pause, land, end the mission, kill.

=======  ====================================================================================
key      action
=======  ====================================================================================
space    pause the mission (the formation holds its pose, the mission clock stops) / resume
l        land both vehicles together, the bar level, now
r        resume after a failsafe hold, once its cause has cleared
q        end the mission: hold, set the bar down, land
k        kill: disarm both (motors off, also in the air); only after ``y`` within 3 s
=======  ====================================================================================

:class:`KeyMapper` turns keys into :class:`OperatorAction` s; it is pure (the time of each key is
given), so the confirmation of a kill is tested without a terminal. :class:`KeyReader` reads a
file descriptor (stdin) in the asyncio loop, with the terminal in cbreak mode (keys arrive one by
one, not echoed; Ctrl-C still interrupts) restored on exit; on anything but a TTY it sets no
terminal mode (a pipe in tests). The CLI only reads keys when stdin is a TTY.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import sys
import time
from collections.abc import Callable
from typing import Any

from groundstation.mission.flightplan import OperatorAction

KILL_CONFIRM_S = 3.0
"""A kill needs ``y`` within this long after ``k`` [s]."""

KEY_HELP = "space pause/resume  l land  q end mission  r resume hold  k kill (then y)"
"""The keys, as the dashboard shows them."""

_KEYS = {
    " ": OperatorAction.TOGGLE_PAUSE,
    "l": OperatorAction.LAND,
    "q": OperatorAction.QUIT,
    "r": OperatorAction.RECOVER,
}


class KeyMapper:
    """Keys -> operator actions; ``k`` asks for a confirmation (``y`` within ``confirm_s``; any
    other key, or the time running out, cancels it)."""

    def __init__(self, confirm_s: float = KILL_CONFIRM_S) -> None:
        self.confirm_s = confirm_s
        self._kill_deadline_s: float | None = None

    @property
    def kill_pending(self) -> bool:
        """A ``k`` waits for its ``y``."""
        return self._kill_deadline_s is not None

    def feed(self, key: str, now_s: float) -> tuple[OperatorAction | None, str | None]:
        """One key pressed at ``now_s`` [s]: the action it asks for (None: none) and a message for
        the operator (None: nothing to say)."""
        k = key.lower()
        if self._kill_deadline_s is not None:
            in_time = now_s <= self._kill_deadline_s
            self._kill_deadline_s = None
            if in_time:
                if k == "y":
                    return OperatorAction.KILL, "kill confirmed"
                return None, "kill cancelled"
        if k == "k":
            self._kill_deadline_s = now_s + self.confirm_s
            return None, f"KILL both vehicles (motors off, they fall)? press y within {self.confirm_s:g} s"
        action = _KEYS.get(k)
        return action, None

    def expire(self, now_s: float) -> str | None:
        """Cancel a kill whose time ran out; the message to show, or None."""
        if self._kill_deadline_s is not None and now_s > self._kill_deadline_s:
            self._kill_deadline_s = None
            return "kill not confirmed: cancelled"
        return None


class KeyReader:
    """Reads keys from ``fd`` in the running asyncio loop and hands their actions on.

    Args:
        on_action: called with each action (e.g. :meth:`OperatorInbox.put`).
        on_message: called with what to tell the operator (kill prompts, cancellations).
        fd: the file descriptor (default: stdin).
        clock: wall clock for the kill confirmation [s].

    Use as a context manager inside the loop: ``with KeyReader(...):``. A TTY is put in cbreak
    mode and restored on exit; end of input (a closed pipe) stops the reader.
    """

    def __init__(
        self,
        on_action: Callable[[OperatorAction], None],
        on_message: Callable[[str], None] | None = None,
        *,
        fd: int | None = None,
        clock: Callable[[], float] = time.monotonic,
        confirm_s: float = KILL_CONFIRM_S,
    ) -> None:
        self.on_action = on_action
        self.on_message = on_message or (lambda text: None)
        self.fd = sys.stdin.fileno() if fd is None else fd
        self.clock = clock
        self.mapper = KeyMapper(confirm_s)
        self.keys_read = 0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._saved_mode: Any = None
        self._timer: asyncio.TimerHandle | None = None

    def start(self) -> None:
        """Start reading (in the running loop)."""
        self._loop = asyncio.get_running_loop()
        if os.isatty(self.fd):
            import termios
            import tty

            self._saved_mode = termios.tcgetattr(self.fd)
            tty.setcbreak(self.fd)
        self._loop.add_reader(self.fd, self._readable)

    def close(self) -> None:
        """Stop reading and give the terminal its mode back."""
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        if self._loop is not None:
            with contextlib.suppress(Exception):
                self._loop.remove_reader(self.fd)
            self._loop = None
        if self._saved_mode is not None:
            import termios

            with contextlib.suppress(termios.error):
                termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved_mode)
            self._saved_mode = None

    def __enter__(self) -> KeyReader:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _readable(self) -> None:
        try:
            data = os.read(self.fd, 64)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            data = b""
        if not data:  # end of input
            if self._loop is not None:
                self._loop.remove_reader(self.fd)
            return
        for ch in data.decode("utf-8", errors="ignore"):
            self.feed(ch)

    def feed(self, key: str) -> None:
        """Handle one key (as if read)."""
        self.keys_read += 1
        action, message = self.mapper.feed(key, self.clock())
        if message is not None:
            self.on_message(message)
        if self.mapper.kill_pending and self._loop is not None:
            if self._timer is not None:
                self._timer.cancel()
            self._timer = self._loop.call_later(self.mapper.confirm_s + 0.05, self._expire)
        if action is not None:
            self.on_action(action)

    def _expire(self) -> None:
        self._timer = None
        message = self.mapper.expire(self.clock())
        if message is not None:
            self.on_message(message)
