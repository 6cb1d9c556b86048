"""Bad input gets a clear refusal before anything starts (issue 15).

Each case runs the real command as a subprocess in a scratch folder and checks the exit code
(2: a usage error, as argparse's), that the message says what is wrong (and what to do), and
that nothing was started or written: no new file anywhere in the folder (no log, no recovered
file, no figure, no symlink), no emulator ("starting firmware-emu serve" never printed) and no
TUI (nothing on stdout).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from groundstation.mcaplog.writer import LogWriter

pytestmark = pytest.mark.slow  # ~60 subprocesses, ~0.5 s of CPU each (~30 s in all)
BIN = Path(sys.executable).parent
GS, EMU = str(BIN / "groundstation"), str(BIN / "firmware-emu")


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("refusals")
    (d / "NOTES.txt").write_text("my notes about the flight\n")
    (d / "random.bin").write_bytes(bytes((i * 193 + 7) % 256 for i in range(5000)))
    with LogWriter(d / "real.mcap", chunk_size=2048) as w:
        for k in range(300):
            w.write("/quad1/imu", k * 10_000_000, {"t": k * 0.01, "roll": 0.0, "pitch": 0.0,
                    "yaw": 0.0, "p": 0.0, "q": 0.0, "r": float(k)})  # fmt: skip
    data = (d / "real.mcap").read_bytes()
    (d / "cut-early.mcap").write_bytes(data[:60])  # the magic and the header: no message
    (d / "a-file").write_text("")
    (d / "gone").symlink_to(d / "no-such-pty")
    (d / "other.flight").write_text("wait ready quad7 timeout=5\n")
    (d / "out").mkdir()
    return d


def _files(d: Path) -> set[str]:
    return {str(p.relative_to(d)) for p in d.rglob("*")}


def _refused(work: Path, argv: list[str], message: str, rc: int = 2) -> subprocess.CompletedProcess:
    before = _files(work)
    p = subprocess.run(argv, cwd=work, capture_output=True, text=True, timeout=60,
                       stdin=subprocess.DEVNULL)  # fmt: skip
    assert p.returncode == rc, (p.returncode, p.stdout, p.stderr)
    assert message in p.stderr, p.stderr
    assert "Traceback" not in p.stderr, p.stderr
    assert "starting firmware-emu serve" not in p.stdout, "the emulator was started"
    assert p.stdout == "", p.stdout  # no table, no TUI, nothing started
    assert _files(work) == before, sorted(_files(work) ^ before)  # nothing written
    return p


# -- logs: a file that is not MCAP, nothing recoverable ----------------------------------------
@pytest.mark.parametrize(
    ("argv", "message"),
    [
        ([GS, "replay", "NOTES.txt"], "NOTES.txt is not an MCAP log"),
        ([GS, "log", "info", "random.bin"], "random.bin is not an MCAP log"),
        ([GS, "log", "info", "real.mcap", "--truth", "NOTES.txt"], "not an MCAP log"),
        ([GS, "log", "recover", "random.bin", "-o", "fixed.mcap"], "not an MCAP log"),
        ([GS, "log", "recover", "cut-early.mcap"], "nothing to recover"),
        ([GS, "log", "recover", "no-such.mcap"], "no such log file"),
        ([GS, "plot", "NOTES.txt", "--out", "fig.png"], "not an MCAP log"),
        ([GS, "plot", "real.mcap", "--out", "fig.txt"], "must end in .png"),
        ([GS, "plot", "real.mcap", "--out", "fig.png", "--vehicle", "quad9"], "not in the logs"),
        ([GS, "replay", "real.mcap", "--speed", "500"], "--speed must be in [0.1, 50]"),
        ([GS, "replay", "real.mcap", "--start", "100"], "past the end of the logs (3.0 s long)"),
        ([GS, "log", "layout", "-o", "out"], "is a directory"),
        ([EMU, "replay", "NOTES.txt"], "not an MCAP log"),
        ([EMU, "compare", "NOTES.txt", "random.bin"], "not an MCAP log"),
    ],
    ids=lambda v: " ".join(Path(a).name for a in v) if isinstance(v, list) else "",
)
def test_log_commands_refuse_what_is_not_a_log(work: Path, argv: list[str], message: str) -> None:
    _refused(work, argv, message)


def test_a_truncated_mcap_is_still_recovered(work: Path, tmp_path: Path) -> None:
    """The control: a log cut mid-chunk is MCAP, so it is recovered, not refused."""
    data = (work / "real.mcap").read_bytes()
    src = tmp_path / "cut.mcap"
    src.write_bytes(data[: len(data) * 2 // 3])
    p = subprocess.run([GS, "log", "recover", str(src)], capture_output=True, text=True,
                       timeout=60)  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "cut.recovered.mcap").is_file()
    assert "recovered: " in p.stdout and " 0 messages" not in p.stdout


# -- flying: every option checked before the emulator or the runtime starts --------------------
@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--emulate", "--geofence", "1,2,3"], "geofence needs six numbers"),
        (["--port", "quad1=/dev/ttyQL-none"], "--port quad1=/dev/ttyQL-none: no such device"),
        (["--port", "quad1=gone"], "which does not exist (is the emulator"),
        (["--port", "quad1=a-file"], "not a serial port"),
        (["--port", "quad1=loop://", "--port", "quad1=loop://"], "names quad1 twice"),
        (["--port", "quad1=loop://", "--vehicles", "3"], "--vehicles needs --emulate"),
        (["--port", "quad1=loop://", "--seed", "3"], "--seed needs --emulate"),
        (["--port", "quad1=loop://", "--mocap", "vicn://10.0.0.5"], "--mocap vicn://10.0.0.5"),
        (["--emulate", "--vehicles", "0"], "--vehicles must be 1 or more"),
        (["--emulate", "--calibration-s", "-1"], "--calibration-s must be >= 0"),
        (["--emulate", "--seed", "-1"], "--seed must be 0 or more"),
        (["--emulate", "--link", "radio"], "invalid choice: 'radio'"),
        (["--emulate", "--rate", "0"], "--rate [Hz] must be in [1, 200]"),
        (["--emulate", "--baud", "0"], "--baud must be a positive bit rate"),
        (["--emulate", "--mocap", "udp://0.0.0.0:14560"], "--emulate brings its own"),
        (["--emulate", "--mocap-id", "quad7=3"], "no vehicle quad7"),
        (["--emulate", "--mavlink", "udp:bogus"], "--mavlink must look like"),
        (["--emulate", "--log", "real.mcap"], "--log real.mcap already exists"),
        (["--emulate", "--pair-data", "pair.json"], "--pair-data needs --pair"),
        (["--emulate", "--pair", "quad1:quad5"], "quad5"),
        (["--emulate", "--headless", "other.flight"], "unknown vehicles: quad7"),
        (["--emulate", "--firmware", "none.elf"], "--firmware none.elf: no such file"),
        (["--emulate", "--firmware", "NOTES.txt"], "NOTES.txt"),
        (["--emulate", "--fault", "outage@30s+3s:quad3"], "at character 15: no vehicle 'quad3'"),
        (["--emulate", "--fault", "loss=5"], "did you mean 5%?"),
        (["--port", "quad1=loop://", "--fault", "loss=5%"], "--fault needs --emulate"),
    ],
    ids=lambda v: " ".join(v) if isinstance(v, list) else "",
)
def test_flying_refuses_bad_options_before_anything_starts(
    work: Path, argv: list[str], message: str
) -> None:
    _refused(work, [GS, *argv], message)


# -- the emulator and the lockstep runner -------------------------------------------------------
@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["serve", "--vehicles", "0"], "--vehicles must be 1 or more"),
        (["serve", "--seed", "-1"], "--seed must be 0 or more"),
        (["serve", "--mocap-port", "70000"], "--mocap-port must be a UDP port"),
        (["serve", "--device", "/dev/ttyQL-none"], "--device /dev/ttyQL-none: no such device"),
        (["serve", "--duration", "0"], "--duration must be > 0"),
        (["serve", "--log", "real.mcap"], "--log real.mcap already exists"),
        (["sim", "hover", "--seed", "-1", "--out", "s.mcap"], "--seed must be 0 or more"),
        (["sim", "hover", "--duration", "0", "--out", "s.mcap"], "--duration must be > 0"),
        (["serve", "--fault", "outage@3s"], "at character 10: expected +DURATION"),
        (["serve", "--fault", "loss=5%", "--fault", "loss=1%"], "given twice"),
        (["sim", "hover", "--fault", "restart@5s", "--out", "s.mcap"], "no emulator process"),
        (["sim", "two-vehicles", "--fault", "loss=1%:quad9", "--out", "s.mcap"], "quad9"),
    ],
    ids=lambda v: " ".join(v) if isinstance(v, list) else "",
)
def test_the_emulator_refuses_bad_options_before_anything_starts(
    work: Path, argv: list[str], message: str
) -> None:
    link_dir = work / "links"
    extra = ["--link-dir", str(link_dir)] if argv[0] == "serve" else []
    _refused(work, [EMU, *argv, *extra], message)
    assert not link_dir.exists()


def test_the_link_presets_offered_are_the_emulators() -> None:
    from firmware_emu.link.params import PRESETS
    from groundstation.cli.choices import LINK_PRESETS

    assert tuple(PRESETS) == LINK_PRESETS


def test_no_emulator_process_is_left_behind(work: Path) -> None:
    """The refusals above start nothing: no `firmware_emu serve` has this folder's paths."""
    mine = []
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ")
            except OSError:
                continue
            if b"firmware_emu" in cmd and str(work).encode() in cmd:
                mine.append(cmd)
    assert not mine


def test_a_corrupt_message_is_named_and_log_recover_drops_it(tmp_path: Path) -> None:
    """A payload damaged inside an intact record (here: not JSON): `plot` (any command that
    decodes the messages) names it and the fix, exit 2 and no figure; `log recover` writes the
    log without it."""
    from mcap.writer import CompressionType, Writer

    src = tmp_path / "corrupt.mcap"
    with src.open("wb") as f:
        w = Writer(f, compression=CompressionType.NONE)
        w.start(profile="quadlink", library="test")
        sid = w.register_schema("quadlink.ImuSample", "jsonschema", b"{}")
        cid = w.register_channel("/quad1/imu", "json", sid)
        for k, data in enumerate([b'{"t": 0.0}', b'{"t": \xff\x00', b'{"t": 0.02}']):
            w.add_message(cid, log_time=k * 10_000_000, data=data, publish_time=0)
        w.finish()
    fig = tmp_path / "fig.png"
    p = subprocess.run([GS, "plot", str(src), "--out", str(fig)], capture_output=True, text=True,
                       timeout=60)  # fmt: skip
    assert p.returncode == 2 and p.stdout == "" and not fig.exists()
    assert "corrupt message on /quad1/imu at log time 0.010 s" in p.stderr
    assert f"groundstation log recover {src}" in p.stderr
    p = subprocess.run([GS, "log", "recover", str(src)], capture_output=True, text=True,
                       timeout=60)  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert "recovered: 2 messages" in p.stdout and "corrupt messages dropped: 1" in p.stdout
    p = subprocess.run([GS, "log", "info", str(tmp_path / "corrupt.recovered.mcap")],
                       capture_output=True, text=True, timeout=60)  # fmt: skip
    assert p.returncode == 0 and "/quad1/imu" in p.stdout
