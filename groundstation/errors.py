"""Errors shown to the operator: one line that names the place."""

from __future__ import annotations


class InputError(Exception):
    """A bad input file or value, located as precisely as we can.

    ``str(err)`` is one line: ``"missions/x.yaml:12: segments[1].period_s: must be > 0, got -3"``.
    """

    def __init__(self, message: str, source: str | None = None, line: int | None = None) -> None:
        self.message = message
        self.source = source
        self.line = line
        super().__init__(str(self))

    def __str__(self) -> str:
        where = ""
        if self.source is not None:
            where = f"{self.source}:{self.line}: " if self.line is not None else f"{self.source}: "
        return f"{where}{self.message}"
