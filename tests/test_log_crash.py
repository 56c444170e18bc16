"""A running ``groundstation sim --realtime`` (paced to the wall clock) killed with SIGKILL
mid-flight: its log holds everything but at most the last second (the flush period of
:mod:`groundstation.log.flightlog`), reads as cut off, and ``groundstation log`` says so.

The flight is watched through its log on disk until it is a few seconds in, then flies on for
2.5 s before the kill: paced to the wall clock, by the kill it had flown at least what the disk
showed plus the wall time since, and all of that but the last second must be in the log. (A log
held in memory for longer than that fails this test: tried with a 16 MB write buffer and a 3 s
flush period.)
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from groundstation.cli import app
from groundstation.log.reader import LogError, read_log

runner = CliRunner()
MAX_LOSS_S = 1.0
"""The issue's bound: a SIGKILL loses at most the last second of the flight [s]."""
SLACK_S = 0.5
"""Scheduling slack on a loaded 2-core machine [s] (the bound itself is the flush period)."""


def _kill(proc: subprocess.Popen[str]) -> float:
    t_kill = time.monotonic()
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    return t_kill


def _assert_cut_off(log_dir: Path) -> None:
    data = read_log(log_dir)
    assert not data.complete and "never closed" in (data.truncated_reason or "")
    result = runner.invoke(app, ["log", str(log_dir), "--json", "-"])
    assert result.exit_code == 0, result.output
    s = json.loads(result.stdout)
    assert s["complete"] is False and "never closed" in s["truncated_reason"]
    table = runner.invoke(app, ["log", str(log_dir)])
    assert table.exit_code == 0 and "cut off" in table.output.lower(), table.output


def test_sigkill_of_sim_realtime_loses_at_most_the_last_second(tmp_path: Path) -> None:
    assert "--realtime" in runner.invoke(app, ["sim", "--help"]).output
    log_dir = tmp_path / "realtime"
    proc = subprocess.Popen(
        [sys.executable, "-m", "groundstation.cli", "sim", "paper/task1", "--realtime", "--log", str(log_dir)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        stdin=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 60.0
        seen_t, seen_wall = -1.0, 0.0
        while time.monotonic() < deadline and seen_t < 3.0:  # a few seconds into the flight, as the disk shows it
            time.sleep(0.1)
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            try:
                t = read_log(log_dir).column("t_s")
            except LogError:
                continue
            if t.size:
                seen_t, seen_wall = float(t[-1]), time.monotonic()
        assert seen_t >= 3.0, "the flight did not start"
        time.sleep(2.5)
        t_kill = _kill(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    # Paced to the wall clock: by the kill the flight had flown at least seen_t + (t_kill - seen_wall).
    computed_t = seen_t + (t_kill - seen_wall)
    data = read_log(log_dir)
    logged_t = float(np.max(data.column("t_s")))
    assert logged_t >= computed_t - MAX_LOSS_S - SLACK_S, (logged_t, computed_t)
    assert np.all(np.diff(data.column("t_s")) > 0)  # whole rows, in order
    assert (log_dir / "mission.yaml").is_file() and not (log_dir / "metrics.json").exists()
    _assert_cut_off(log_dir)
