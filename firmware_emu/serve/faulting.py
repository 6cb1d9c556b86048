"""The `--fault`s of a serve run as its loop applies them: each vehicle's faulted link
parameters, whether its body is hidden from motion capture now, when the emulator restarts,
and the events to log as windows open and close. Pure (time is an argument).
"""

from __future__ import annotations

import json

from firmware_emu.faults.link import faulted_link
from firmware_emu.faults.spec import FaultPlan, WindowClock
from firmware_emu.link.params import LinkParams

HORIZON_S = 24 * 3600.0  # random windows are drawn this far ahead when the run has no end


class ServeFaults:
    def __init__(self, plan: FaultPlan, names: list[str], horizon_s: float | None) -> None:
        self.plan = plan
        self.names = names
        self.horizon_s = horizon_s if horizon_s is not None else HORIZON_S
        self._clocks = {
            (kind, n): WindowClock(plan.windows(kind, n, self.horizon_s))
            for kind in ("outage", "mocap-dropout")
            for n in names
        }
        self._on: dict[tuple[str, str], bool] = dict.fromkeys(self._clocks, False)
        self._restarts = plan.restarts()

    def link(self, params: LinkParams, name: str) -> LinkParams:
        """`params` with the faults on `name` (both directions get the same outages)."""
        return faulted_link(params, self.plan, name, self.horizon_s)

    def mocap_hidden(self, name: str, t: float) -> bool:
        return self._clocks[("mocap-dropout", name)].active(t)

    def restart_due(self, t: float) -> bool:
        return bool(self._restarts) and t >= self._restarts[0]

    def events(self, t: float) -> list[str]:
        """What started or ended since the last call ("fault: quad1 outage begins")."""
        out = []
        for key, clock in self._clocks.items():
            on = clock.active(t)
            if on != self._on[key]:
                self._on[key] = on
                kind, name = key
                what = "mocap dropout" if kind == "mocap-dropout" else kind
                out.append(f"fault: {name} {what} {'begins' if on else 'ends'}")
        return out

    def metadata(self) -> dict[str, str]:
        """The plan's metadata and, as JSON, each vehicle's faults described (what a replay of
        the log shows in its link panels, `fault_lines`)."""
        if not self.plan:
            return {}
        lines = {n: d for n, d in self.plan.lines(self.names).items() if d}
        return {**self.plan.metadata(), "fault_lines": json.dumps(lines)}

    def lines(self) -> list[str]:
        """What serve prints before "ready" (the ground station shows them): one per fault and
        vehicle, "fault quad1: outage 30+3 s"."""
        return [f"fault {n}: {d}" for n, ds in self.plan.lines(self.names).items() for d in ds]
