"""The operator's keys, with ids (for keymaps and the help screen) and what each one does.

Letters act on the selected vehicle and only while no field has focus (a focused field takes
printable keys as text: Textual drops printable bindings while an Input is focused, priority or
not). `ctrl+k` and `ctrl+q` work from anywhere, including inside a field.

Only `ctrl+k`, `ctrl+q` and the field keys (x or e, y, z, r) are priority bindings. Textual
handles a priority key the moment it arrives, a plain one only after the key's round trip
through the focused widget; the field keys move the keyboard into a field, so they must not be
overtaken by the keys typed right after them in a burst (a paste, tmux send-keys, "z-1⏎").
The rest stay plain so that they keep their order among themselves ("+ + + u" applies all
three nudges). `minus` and `plus` must stay plain: Textual cannot map those key names to a
character, so as priority bindings they would steal "-" and "+" from a focused field. A burst
that mixes Tab with typing can still land in the wrong field (Textual routes each key to the
widget focused when it arrives); the field keys avoid needing Tab. The footer shows the `show`
ones, in this order; KILL comes first.
"""

from __future__ import annotations

from textual.binding import Binding

NUDGE_M = 0.1  # arrow / page / +- keys move the staged set point by this much [m]
NUDGE_YAW_DEG = 5.0  # [ and ] [deg]

# key, action, footer label, id, shown in footer, what it does (help screen); the footer shows
# the four field keys as one group, "xyzr Edit"
# fmt: off
_TABLE: tuple[tuple[str, str, str, str, bool, str], ...] = (
    ("ctrl+k", "kill", "KILL ALL", "kill", True, "KILL every motor now, no confirmation"),
    ("k", "kill", "KILL ALL", "kill-k", False, "KILL every motor (when no field has focus)"),
    ("a", "vehicle('arm')", "Arm", "arm", True, "arm the selected vehicle"),
    ("d", "vehicle('disarm')", "Disarm", "disarm", True, "disarm the selected vehicle"),
    ("h", "vehicle('hold')", "Hold", "hold", True, "hold the selected vehicle where it is"),
    ("l", "vehicle('land')", "Land", "land", True, "land the selected vehicle"),
    ("L", "land_all", "Land all", "land-all", False, "land every vehicle"),
    ("c", "vehicle('calibrate')", "Calibrate", "calibrate", False,
     "recalibrate the selected vehicle's IMU"),
    ("i", "vehicle('idle')", "Idle", "idle", False,
     "station idle for the selected vehicle (no set points sent)"),
    ("x,e", "edit('x')", "Edit x", "edit-x", True,
     "type the selected vehicle's x (e too): Enter applies, Esc leaves, Tab next field"),
    ("y", "edit('y')", "Edit y", "edit-y", True, "type the selected vehicle's y"),
    ("z", "edit('z')", "Edit z", "edit-z", True, "type the selected vehicle's z"),
    ("r", "edit('yaw')", "Edit yaw", "edit-yaw", True, "type the selected vehicle's yaw [deg]"),
    ("u", "update_setpoints", "Update set points", "update-setpoints", True,
     "apply every vehicle's staged set point (the thesis GUI's button)"),
    ("v", "next_vehicle", "Vehicle", "switch-vehicle", True, "select the next vehicle"),
    ("1", "select(0)", "Vehicle 1", "select-1", False, "select vehicle 1"),
    ("2", "select(1)", "Vehicle 2", "select-2", False, "select vehicle 2"),
    ("s", "scenarios", "Scenarios", "scenarios", True,
     "start a scenario, see its gain schedule, edit gains live"),
    ("left", "nudge('x', -1)", "x −", "nudge-x-minus", False, f"staged x − {NUDGE_M} m"),
    ("right", "nudge('x', 1)", "x +", "nudge-x-plus", False, f"staged x + {NUDGE_M} m"),
    ("up", "nudge('y', 1)", "y +", "nudge-y-plus", False, f"staged y + {NUDGE_M} m"),
    ("down", "nudge('y', -1)", "y −", "nudge-y-minus", False, f"staged y − {NUDGE_M} m"),
    ("pageup,plus", "nudge('z', 1)", "z +", "nudge-z-plus", False, f"staged z + {NUDGE_M} m"),
    ("pagedown,minus", "nudge('z', -1)", "z −", "nudge-z-minus", False,
     f"staged z − {NUDGE_M} m (not below 0)"),
    ("left_square_bracket", "nudge('yaw', -1)", "yaw −", "nudge-yaw-minus", False,
     f"staged yaw − {NUDGE_YAW_DEG:g}°"),
    ("right_square_bracket", "nudge('yaw', 1)", "yaw +", "nudge-yaw-plus", False,
     f"staged yaw + {NUDGE_YAW_DEG:g}°"),
    ("escape", "unfocus", "Leave field", "unfocus", False,
     "leave a field (letters become commands again)"),
    ("question_mark,f1", "help", "Help", "help", True, "this help"),
    ("ctrl+p", "command_palette", "Palette", "palette", False,
     "command palette: scenarios, replay seek, theme, screenshot (never arming or flying)"),
    ("ctrl+q", "quit", "Quit", "quit", True, "quit: sends Shutdown to the runtime, then closes"),
)
# fmt: on
PRIORITY = {"kill", "quit", "edit-x", "edit-y", "edit-z", "edit-yaw", "palette"}
ALWAYS = {"kill", "kill-k", "quit", "help"}  # also while the help screen is up
# what a replay cannot do: these keys are hidden in replay and say why when pressed
LIVE_ONLY = {
    "kill", "kill-k", "arm", "disarm", "hold", "land", "land-all", "calibrate", "idle",
    "edit-x", "edit-y", "edit-z", "edit-yaw", "update-setpoints", "scenarios",
    "nudge-x-minus", "nudge-x-plus", "nudge-y-plus", "nudge-y-minus", "nudge-z-plus",
    "nudge-z-minus", "nudge-yaw-minus", "nudge-yaw-plus",
}  # fmt: skip

EDIT = Binding.Group("Edit", compact=True)

BINDINGS: tuple[Binding, ...] = (
    *(
        Binding(
            key,
            action,
            label,
            show=show,
            id=bid,
            tooltip=does,
            priority=bid in PRIORITY,
            group=EDIT if bid.startswith("edit-") else None,
        )
        for key, action, label, bid, show, does in _TABLE
    ),
    Binding("ctrl+c", "help_quit", show=False, system=True),
)

# replay mode (`groundstation replay`): keys free of the live table's, so no live key changes
# meaning; [ and ] stay the (refused) yaw nudges, the arrows the (refused) x/y nudges
SEEK_S = 10.0  # , and . [s]
SEEK_FINE_S = 1.0  # shift+left / shift+right [s]
# fmt: off
_REPLAY_TABLE: tuple[tuple[str, str, str, str, bool, str], ...] = (
    ("space", "replay_toggle", "Play/pause", "replay-play-pause", True, "play / pause the replay"),
    ("less_than_sign", "replay_speed(0.5)", "Slower", "replay-slower", True,
     "replay speed ÷ 2 (not below 0.1×)"),
    ("greater_than_sign", "replay_speed(2.0)", "Faster", "replay-faster", True,
     "replay speed × 2 (not above 50×)"),
    ("comma", f"replay_seek({-SEEK_S})", f"−{SEEK_S:g} s", "replay-back", True,
     f"seek back {SEEK_S:g} s"),
    ("full_stop", f"replay_seek({SEEK_S})", f"+{SEEK_S:g} s", "replay-forward", True,
     f"seek forward {SEEK_S:g} s"),
    ("shift+left", f"replay_seek({-SEEK_FINE_S})", f"−{SEEK_FINE_S:g} s", "replay-back-fine",
     False, f"seek back {SEEK_FINE_S:g} s"),
    ("shift+right", f"replay_seek({SEEK_FINE_S})", f"+{SEEK_FINE_S:g} s", "replay-forward-fine",
     False, f"seek forward {SEEK_FINE_S:g} s"),
    ("n", "replay_next_event", "Next event", "replay-next-event", True,
     "jump to the next logged event (coupling, failsafe, mode change, …)"),
)
# fmt: on


def replay_bindings() -> tuple[Binding, ...]:
    """The replay keys first, then the live table: live-only keys hidden, and they refuse."""
    replay = tuple(
        Binding(key, action, label, show=show, id=bid, tooltip=does)
        for key, action, label, bid, show, does in _REPLAY_TABLE
    )
    live = tuple(
        Binding(
            b.key,
            f"refuse_live({b.id!r})",
            b.description,
            show=False,
            id=b.id,
            tooltip=f"live only, refused in replay: {b.tooltip}",
            priority=b.id in {"kill"},
        )
        if b.id in LIVE_ONLY
        else b
        for b in BINDINGS
    )
    return (*replay, *live)
