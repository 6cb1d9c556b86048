"""Live position-against-set-point plots: a cheap braille line chart, redrawn at most 10 Hz.

Each `BrailleChart` keeps a bounded ring of (t, value, set point) samples and draws the last
`window_s` seconds as braille dots (2×4 dots per cell): the measured value in the axis colour,
the set point in yellow. `render_chart` is pure (lists in, `Text` out) and costs well under a
millisecond for a 60×4 chart; the widget refreshes from a 10 Hz timer only when new samples
arrived, so a burst of snapshots never costs more than one redraw per 0.1 s.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from collections import deque
from collections.abc import Sequence

from rich.text import Text
from textual.app import ComposeResult
from textual.containers import Vertical
from textual.widget import Widget

from groundstation.bus import VehicleView

# dot bit of (column 0..1, row 0..3) inside one braille cell (Unicode 0x2800 block)
_DOT = ((0x01, 0x02, 0x04, 0x40), (0x08, 0x10, 0x20, 0x80))
LABEL_W = 8
REDRAW_PERIOD_S = 0.1
GAP_S = 1.0  # samples further apart than this are not joined (link or runtime silent)


def _y_range(values: Sequence[float], min_span: float) -> tuple[float, float]:
    lo, hi = min(values), max(values)
    span = max(hi - lo, min_span) * 1.1
    mid = 0.5 * (hi + lo)
    return mid - span / 2, mid + span / 2


def render_chart(
    ts: Sequence[float],
    values: Sequence[float | None],
    sps: Sequence[float | None],
    width: int,
    height: int,
    *,
    label: str = "",
    window_s: float = 30.0,
    min_span: float = 0.2,
    style: str = "bold cyan",
    sp_style: str = "yellow",
) -> Text:
    """The last `window_s` of samples as `height` lines of `width` cells (labels included)."""
    plot_w = width - LABEL_W
    if plot_w < 2 or height < 1:
        return Text("")
    empty = Text("\n".join(label[:1] if r == 0 else "" for r in range(height)), "dim")
    if not ts:
        return empty
    t_start = max(ts[0], ts[-1] - window_s)  # grows from the left until the window is full
    dots_w, dots_h = 2 * plot_w, 4 * height
    # only samples inside the window decide the range
    i0 = bisect_left(ts, t_start)
    window = [x for x in (*values[i0:], *sps[i0:]) if x is not None and math.isfinite(x)]
    if not window:
        return empty
    lo, hi = _y_range(window, min_span)
    scale_y = (dots_h - 1) / (hi - lo)
    scale_x = (dots_w - 1) / window_s
    meas = [0] * (plot_w * height)
    setp = [0] * (plot_w * height)

    def trace(grid: list[int], ys: Sequence[float | None]) -> None:
        """Plot `ys` as a connected line; a gap longer than `GAP_S` (or a None) breaks it."""
        prev_x, prev_r, prev_t = -1, -1, -math.inf
        for k in range(i0, len(ts)):
            y = ys[k]
            if y is None or not math.isfinite(y):
                prev_x = -1
                continue
            x = min(int((ts[k] - t_start) * scale_x), dots_w - 1)
            r = min(max(round((hi - y) * scale_y), 0), dots_h - 1)
            if prev_x < 0 or ts[k] - prev_t > GAP_S or x < prev_x:
                segs = [(x, r, r)]
            elif x == prev_x:
                segs = [(x, min(prev_r, r), max(prev_r, r))]
            else:  # one vertical run per dot column from the last point to this one
                segs = []
                last = prev_r
                for cx in range(prev_x + 1, x + 1):
                    cr = round(prev_r + (r - prev_r) * (cx - prev_x) / (x - prev_x))
                    segs.append((cx, min(last, cr), max(last, cr)))
                    last = cr
            for cx, a, b in segs:
                cell_x, sub_x = divmod(cx, 2)
                for rr in range(a, b + 1):
                    cell_y, sub_y = divmod(rr, 4)
                    grid[cell_y * plot_w + cell_x] |= _DOT[sub_x][sub_y]
            prev_x, prev_r, prev_t = x, r, ts[k]

    trace(setp, sps)
    trace(meas, values)
    out = Text(no_wrap=True, overflow="crop")
    for row in range(height):
        if row == 0:  # the axis name and the top of the range: "x  1.25 "
            out.append(label[:1], "bold")
            out.append(f"{hi:6.2f} ", "dim")
        elif row == height - 1:
            out.append(f" {lo:6.2f} ", "dim")
        else:
            out.append(" " * LABEL_W)
        run: list[str] = []
        run_style = ""
        base = row * plot_w
        for c in range(plot_w):
            m, s = meas[base + c], setp[base + c]
            if m:
                ch, st = chr(0x2800 | m | s), style
            elif s:
                ch, st = chr(0x2800 | s), sp_style
            else:
                ch, st = " ", ""
            if st != run_style and run:
                out.append("".join(run), run_style)
                run = []
            run_style = st
            run.append(ch)
        if run:
            out.append("".join(run), run_style)
        if row < height - 1:
            out.append("\n")
    return out


class BrailleChart(Widget):
    """One axis against time, with its set point; bounded samples, ≤ 10 redraws a second."""

    DEFAULT_CSS = """
    BrailleChart { height: 1fr; min-height: 2; }
    """

    def __init__(
        self,
        label: str,
        *,
        window_s: float = 30.0,
        max_points: int = 600,
        min_span: float = 0.2,
        style: str = "bold cyan",
        id: str | None = None,
        classes: str | None = None,
    ) -> None:
        super().__init__(id=id, classes=classes)
        self.label = label
        self.window_s = window_s
        self.min_span = min_span
        self.style = style
        self.ts: deque[float] = deque(maxlen=max_points)
        self.values: deque[float | None] = deque(maxlen=max_points)
        self.sps: deque[float | None] = deque(maxlen=max_points)
        self._dirty = False
        self.redraws = 0

    def on_mount(self) -> None:
        self.set_interval(REDRAW_PERIOD_S, self._maybe_refresh)

    def push(self, t: float, value: float | None, sp: float | None) -> None:
        if self.ts and t < self.ts[-1]:  # the runtime restarted: start the plot again
            self.clear()
        self.ts.append(t)
        self.values.append(value)
        self.sps.append(sp)
        self._dirty = True

    def clear(self) -> None:
        self.ts.clear()
        self.values.clear()
        self.sps.clear()
        self._dirty = True

    def _maybe_refresh(self) -> None:
        if self._dirty:
            self._dirty = False
            self.refresh()

    def render(self) -> Text:
        self.redraws += 1
        return render_chart(
            list(self.ts),
            list(self.values),
            list(self.sps),
            self.size.width,
            self.size.height,
            label=self.label,
            window_s=self.window_s,
            min_span=self.min_span,
            style=self.style,
        )


class PositionPlots(Vertical):
    """x, y and z of one vehicle against time, each with its set point."""

    AXES = (("x m", "bold cyan"), ("y m", "bold green"), ("z m", "bold magenta"))

    def __init__(self, *, id: str | None = None, classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes)

    def compose(self) -> ComposeResult:
        for i, (label, style) in enumerate(self.AXES):
            yield BrailleChart(label, style=style, classes=f"axis-{'xyz'[i]}")

    def push(self, t: float, v: VehicleView) -> None:
        for i, chart in enumerate(self.query(BrailleChart)):
            value = None if v.position is None else v.position[i]
            chart.push(t, value, v.position_sp[i])
