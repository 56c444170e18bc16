"""The floor of every live figure: the bare UDP echo round trip on 127.0.0.1 between two processes
(a MAVLink-sized datagram out, the same back), measured in the same run as the live figures.

    python bench/bench_udp.py [--n 2000]
"""

from __future__ import annotations

import argparse
import socket
import statistics
import subprocess
import sys
import time

import numpy as np

ECHO_PORT = 45600
"""Loopback port of the echo process (45500-45699, away from the tests)."""


def _echo(port: int) -> None:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", port))
    sys.stdout.write("ready\n")
    sys.stdout.flush()
    while True:
        data, addr = sock.recvfrom(2048)
        if data == b"stop":
            return
        sock.sendto(data, addr)


def udp_rtt_us(n: int = 2000, port: int = ECHO_PORT) -> dict[str, float]:
    """Median and p99 of the echo round trip [us] (after 100 warm-up datagrams)."""
    proc = subprocess.Popen(
        [sys.executable, __file__, "--child", "--port", str(port)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout is not None
        proc.stdout.readline()  # ready
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.settimeout(1.0)
        payload = bytes(51)  # a SET_ATTITUDE_TARGET (MAVLink 2, unsigned) is 51 bytes
        rtts = []
        for k in range(n + 100):
            t0 = time.perf_counter_ns()
            sock.sendto(payload, ("127.0.0.1", port))
            sock.recvfrom(2048)
            if k >= 100:
                rtts.append((time.perf_counter_ns() - t0) / 1e3)
            time.sleep(0.0005)  # like a control loop: the echo process sleeps between datagrams
        sock.sendto(b"stop", ("127.0.0.1", port))
    finally:
        proc.wait(timeout=5)
    return {"median": round(statistics.median(rtts), 1), "p99": round(float(np.percentile(rtts, 99)), 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--port", type=int, default=ECHO_PORT)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        _echo(a.port)
        return
    r = udp_rtt_us(a.n, a.port)
    print(f"UDP echo round trip on 127.0.0.1: median {r['median']:.0f} us, p99 {r['p99']:.0f} us")


if __name__ == "__main__":
    main()
