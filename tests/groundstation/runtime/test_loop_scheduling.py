"""The loop's scheduling class (`apply_scheduling`, used by the runtime and `firmware-emu serve`)
falls back where privileges do not allow it."""

from __future__ import annotations

import pytest

import groundstation.runtime.loop as serve_mod
from groundstation.runtime.loop import apply_scheduling


def test_scheduling_falls_back_where_privileges_do_not_allow(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    calls: list[str] = []

    def refuse(*_a: object) -> None:
        calls.append("refused")
        raise PermissionError("not permitted")

    monkeypatch.setattr(serve_mod.os, "sched_setscheduler", refuse)
    monkeypatch.setattr(serve_mod.os, "setpriority", refuse)
    assert apply_scheduling("normal") == "normal" and calls == []  # normal touches nothing
    assert apply_scheduling("fifo") == "normal" and calls == ["refused", "refused"]
    assert apply_scheduling("nice") == "normal"
    monkeypatch.setattr(serve_mod.os, "setpriority", lambda *_a: None)
    assert apply_scheduling("fifo") == "nice -10"
    with pytest.raises(ValueError):
        apply_scheduling("realtime")
