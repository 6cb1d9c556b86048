"""`groundstation` command line: usage errors say what to do; --headless over --port loop://
(no emulator: the link echoes our own frames) runs the same runtime and exits with the
script's verdict."""

from __future__ import annotations

from pathlib import Path

import pytest

from groundstation.cli.main import main


def test_usage_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 2
    assert "give --emulate, or --port NAME=URL" in capsys.readouterr().err
    assert main(["--emulate", "--port", "quad1=loop://"]) == 2
    assert "exclude each other" in capsys.readouterr().err
    assert main(["--port", "quad1"]) == 2
    assert "NAME=VALUE" in capsys.readouterr().err
    bad = tmp_path / "bad.flight"
    bad.write_text("arm quad1\nfly quad1\n")
    assert main(["--headless", str(bad), "--port", "quad1=loop://"]) == 2
    assert "line 2: unknown step 'fly'" in capsys.readouterr().err
    other = tmp_path / "other.flight"
    other.write_text("arm quad7\n")
    assert main(["--headless", str(other), "--port", "quad1=loop://"]) == 2
    assert "unknown vehicles: quad7" in capsys.readouterr().err
    assert main(["--port", "quad1=loop://", "--protocol", "v3"]) == 2
    assert "v1 or v2" in capsys.readouterr().err


@pytest.mark.slow  # the runtime flies its scripts in real time
@pytest.mark.timeout(60)
def test_headless_over_a_loop_url_passes_and_fails_as_the_script_says(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ok = tmp_path / "ok.flight"
    ok.write_text(
        "wait link quad1 connected timeout=5\n"
        "check mode quad1 idle\n"
        "goto quad1 0 0 1 expect=refused   # no telemetry, no motion capture\n"
        "arm quad1 expect=refused          # the echo never acknowledges\n"
    )
    log = tmp_path / "gs.mcap"
    status = main(["--headless", str(ok), "--port", "quad1=loop://", "--log", str(log),
                   "--on-fail", "none"])  # fmt: skip
    out = capsys.readouterr().out
    assert status == 0, out
    assert "PASSED (4/4 steps passed)" in out and "no acknowledgement of ARM" in out
    assert "HL loop 20 Hz" in out and str(log) in out
    assert main(["log", "info", str(log)]) == 0
    assert "/quad1/serial/tx" in capsys.readouterr().out
    bad = tmp_path / "bad.flight"
    bad.write_text("wait armed quad1 timeout=0.5\ncheck mode quad1 idle\n")
    status = main(["--headless", str(bad), "--port", "quad1=loop://", "--log",
                   str(tmp_path / "b.mcap"), "--on-fail", "none"])  # fmt: skip
    out = capsys.readouterr().out
    assert status == 1 and "FAILED (0/2 steps passed, 1 skipped)" in out
    assert "timed out after 0.5 s" in out
