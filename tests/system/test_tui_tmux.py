"""A real terminal: `groundstation --emulate` under tmux, driven by send-keys, read by capture-pane.

This is the whole program as the operator starts it (emulator subprocess on ptys, runtime
process, Textual on a real pty with a real terminal emulator in between). The tmux server runs
on a private socket (`-L`), so the test never touches anyone's tmux sessions.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from groundstation.mcaplog.reader import summary
from tests.support.paths import ROOT

TMUX = shutil.which("tmux")
pytestmark = [
    pytest.mark.e2e,  # the whole program in tmux
    pytest.mark.slow,
    pytest.mark.skipif(
        TMUX is None, reason="tmux is not installed (apt-get install -y tmux); CI must install it"
    ),
]
WIDTH, HEIGHT = 150, 46
NUM = r"(-?\d+\.\d+)"


class Tmux:
    def __init__(self, socket: str) -> None:
        self.socket = socket

    def __call__(self, *args: str) -> str:
        assert TMUX is not None
        out = subprocess.run(
            [TMUX, "-L", self.socket, *args], capture_output=True, text=True, timeout=10
        )
        return out.stdout

    def screen(self) -> str:
        return self("capture-pane", "-p", "-t", "gs")

    def keys(self, *keys: str) -> None:
        self("send-keys", "-t", "gs", *keys)

    def until(self, what: str, pred: Callable[[str], bool], timeout: float) -> str:
        end = time.monotonic() + timeout
        screen = ""
        while time.monotonic() < end:
            screen = self.screen()
            if pred(screen):
                return screen
            time.sleep(0.2)
        raise AssertionError(f"timed out waiting for {what}; the screen:\n{screen}")


def left(screen: str) -> str:
    """The left vehicle column (quad1) of a side-by-side screen."""
    return "\n".join(line[: WIDTH // 2] for line in screen.splitlines())


def right(screen: str) -> str:
    return "\n".join(line[WIDTH // 2 :] for line in screen.splitlines())


def position(column: str) -> tuple[float, float, float] | None:
    m = re.search(rf"position\s+{NUM}\s+{NUM}\s+{NUM}", column)
    return None if m is None else (float(m[1]), float(m[2]), float(m[3]))


@pytest.mark.timeout(120)
def test_groundstation_emulate_in_tmux(tmp_path: Path) -> None:
    tmux = Tmux(f"quadlink-test-{os.getpid()}")
    log = tmp_path / "gs.mcap"
    rc = tmp_path / "rc"
    exe = Path(sys.executable).parent / "groundstation"
    # the pane's shell exports COLUMNS=80 LINES=24 (the size before -x/-y apply), and Textual,
    # through shutil.get_terminal_size, believes them over the pty: unset them
    cmd = (
        f"unset COLUMNS LINES; cd {ROOT} && "
        f"{exe} --emulate --vehicles 2 --calibration-s 1 --log {log}; echo $? > {rc}; sleep 60"
    )
    tmux("-f", "/dev/null", "new-session", "-d", "-s", "gs", "-x", str(WIDTH), "-y", str(HEIGHT),
         cmd)  # fmt: skip
    try:
        # both vehicles side by side, calibrated
        s = tmux.until(
            "both vehicles calibrated",
            lambda s: left(s).count("DISARMED") == 1 and right(s).count("DISARMED") == 1,
            45,
        )
        assert "▶ quad1 ◀" in s and "quad2" in s and "● connected" in s
        assert "KILL ALL" in s and "Update set points" in s  # header buttons and footer

        # arm quad1, stage z = 1.0 with ten nudges, apply
        tmux.keys("a")
        tmux.until("quad1 armed", lambda s: " ARMED " in left(s), 10)
        for _ in range(10):  # paced like a person: a burst can overtake Textual's key queue
            tmux.keys("+")
            time.sleep(0.1)
        s = tmux.until(
            "the staged set point", lambda s: re.search(r"z 1\.00", left(s)) is not None, 10
        )
        s = tmux.until("the staged set point", lambda s: "staged: u" in left(s), 5)
        assert re.search(r"z 1\.00", left(s))
        tmux.keys("u")
        tmux.until("the set point applied", lambda s: "✓ applied" in left(s), 10)
        s = tmux.until(
            "quad1 at 1 m",
            lambda s: (p := position(left(s))) is not None and abs(p[2] - 1.0) < 0.15,
            25,
        )
        assert "station goto" in left(s)
        p2 = position(right(s))
        assert p2 is not None and abs(p2[2]) < 0.1  # quad2 stayed on the ground

        # a bad set point, typed (z: into the z field), refused by the runtime with its reason
        tmux.keys("z", "-", "1", "Enter")
        s = tmux.until("the refusal", lambda s: "refused by runtime" in left(s), 10)
        p1 = position(left(s))
        assert p1 is not None and abs(p1[2] - 1.0) < 0.2  # still flying where it was

        # kill: motors off at once, disarmed
        tmux.keys("C-k")
        s = tmux.until(
            "motors off",
            lambda s: "1000  1000  1000  1000" in left(s) and "DISARMED" in left(s),
            5,
        )
        assert "KILL ALL" in s

        tmux.keys("C-q")  # quit: stops the runtime and the emulator, logs complete
        end = time.monotonic() + 30
        while not rc.exists() and time.monotonic() < end:
            time.sleep(0.2)
        assert rc.exists(), tmux.screen()
        assert rc.read_text().strip() == "0", tmux.screen()
    finally:
        tmux("kill-server")
    assert summary(log).complete
    emu_log = log.with_name(log.stem + "-emu.mcap")
    assert emu_log.exists() and summary(emu_log).complete
