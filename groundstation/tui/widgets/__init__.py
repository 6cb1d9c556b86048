"""The TUI's widgets, one module per panel: the top bar (status line, buttons), the vehicle
columns and each column's panel, set point entry, plots, scenario panel, event log, replay bar,
help.
"""

from groundstation.tui.widgets.column import VehicleColumn, column_id
from groundstation.tui.widgets.event_log import EventLog
from groundstation.tui.widgets.fleet import VehicleColumns
from groundstation.tui.widgets.fmt import deg, num
from groundstation.tui.widgets.help_screen import HelpScreen
from groundstation.tui.widgets.plots import BrailleChart
from groundstation.tui.widgets.replay_bar import ReplayBar
from groundstation.tui.widgets.scenario_panel import ScenarioPanel
from groundstation.tui.widgets.setpoint import SetpointEntry
from groundstation.tui.widgets.topbar import StatusBar, TopBar
from groundstation.tui.widgets.vehicle_panel import flight_text, truth_text, vehicle_text

__all__ = [
    "BrailleChart",
    "EventLog",
    "HelpScreen",
    "ReplayBar",
    "ScenarioPanel",
    "SetpointEntry",
    "StatusBar",
    "TopBar",
    "VehicleColumn",
    "VehicleColumns",
    "column_id",
    "deg",
    "flight_text",
    "num",
    "truth_text",
    "vehicle_text",
]
