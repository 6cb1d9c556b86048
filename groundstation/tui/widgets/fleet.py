"""The vehicles side by side: a `VehicleColumn` each, remounted when the vehicles change."""

from __future__ import annotations

from collections.abc import Container

from textual.containers import Horizontal

from groundstation.bus import Snapshot
from groundstation.tui.widgets.column import VehicleColumn, column_id


class VehicleColumns(Horizontal):
    """The columns, in the snapshot's order of vehicles. The app owns which vehicles there are
    and which one is selected; this box mounts, finds and feeds their columns."""

    def columns(self) -> list[VehicleColumn]:
        return list(self.query_children(VehicleColumn))

    def column(self, vehicle: str) -> VehicleColumn:
        return self.query_one(f"#{column_id(vehicle)}", VehicleColumn)

    async def ensure(self, names: list[str]) -> bool:
        """A column per name, in that order; False (nothing remounted) if they are there."""
        if [c.vehicle for c in self.columns()] == names:
            return False
        await self.remove_children()
        await self.mount_all(VehicleColumn(n) for n in names)
        return True

    def show(self, snap: Snapshot) -> None:
        """Every vehicle's panel, set point and plots from `snap` (the newest)."""
        for view in snap.vehicles:
            self.column(view.name).show(snap.t, view)

    def plot(self, snap: Snapshot, vehicles: Container[str]) -> None:
        """A backlog snapshot: the plots of `vehicles` take its sample, the panels do not."""
        for view in snap.vehicles:
            if view.name in vehicles:
                self.column(view.name).plots.push(snap.t, view)

    def mark_selected(self, selected: str | None) -> None:
        for col in self.columns():
            col.set_selected(col.vehicle == selected)
