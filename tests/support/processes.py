"""Driving real subprocesses in tests: their output collected by a thread (`Output.expect`
waits for a pattern, bounded), a free UDP port, stopping a process for sure.

(tests/system/test_mavproxy.py has its own copies of these, from before this module.)"""

from __future__ import annotations

import re
import socket
import subprocess
import threading
import time
from typing import IO


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Output:
    """A subprocess's stdout collected by a thread; `expect` waits for a pattern after a mark."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.lines: list[str] = []
        self._lock = threading.Lock()
        assert proc.stdout is not None
        self._thread = threading.Thread(target=self._read, args=(proc.stdout,), daemon=True)
        self._thread.start()

    def _read(self, f: IO[str]) -> None:
        for line in f:
            with self._lock:
                self.lines.append(line.rstrip("\n"))

    def mark(self) -> int:
        with self._lock:
            return len(self.lines)

    def expect(self, pattern: str, timeout: float, since: int = 0) -> re.Match[str]:
        rx = re.compile(pattern)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self._lock:
                for line in self.lines[since:]:
                    if m := rx.search(line):
                        return m
            time.sleep(0.05)
        raise AssertionError(f"no {pattern!r} within {timeout} s:\n" + self.text()[-3000:])

    def count(self, pattern: str, since: int = 0) -> int:
        rx = re.compile(pattern)
        with self._lock:
            return sum(1 for line in self.lines[since:] if rx.search(line))

    def text(self) -> str:
        with self._lock:
            return "\n".join(self.lines)


def stop(proc: subprocess.Popen[str], timeout: float = 15.0) -> int | None:
    """Its exit status, waiting up to `timeout`; terminated (then killed) after that: None."""
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)
        return None
