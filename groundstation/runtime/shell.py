"""The real-time shell around `StationCore`: clock, ports, motion capture, log file, UI pipe.

Split by concept: this file is the loop (`Runtime`) and its options. `Runtime` owns the core,
the links, the motion capture source, the log writer, the UI outbox, the period statistics,
the loop trace, its clock origin and its `Lifecycle` (stop, shutdown); the input and output
between ticks (ports, motion capture, the UI pipe, the guard before a tick) is its `io`, a
`RuntimeIO` (`groundstation.runtime.io`) handed those pieces. The process boundary
(`RuntimeProcess`) is `groundstation.runtime.process`, the UI outbox `runtime.outbox`; the
thread's scheduling class and the late-tick trace are `groundstation.runtime.loop`.

It decides nothing. One loop, in its own process (`RuntimeProcess`) so that drawing the UI
never disturbs it:

    wait (select on ports, motion capture, UI pipe) until the next tick is due
      ├─ bytes from a port      → core.on_rx          (timestamped on arrival)
      ├─ mocap datagrams        → core.on_mocap
      ├─ UI requests            → core.handle → urgent bytes (kill) written at once
      └─ MAVLink clients        → bridge (groundstation.mavlink) → core.handle, after the UI's
    tick: core.tick(t) → set point frames → ports; resend/expire commands; reopen lost ports
    every 1/snapshot_hz: Snapshot → UI (and the bridge);  always: events and answers → UI
    (the bridge's answers → its clients as COMMAND_ACK/STATUSTEXT), records → MCAP

Timing: input is handled until a guard before a tick (`io.INPUT_GUARD_S`, or 1.5 × the
longest recent handling); then the loop only sleeps (and spins the last `io.SPIN_S`), and the
tick takes what arrived meanwhile first, so handling input does not delay the tick; only a kill
(`is_urgent`) is handled in the guard too, at once (`groundstation.runtime.io` says how). The
process runs in a session of its own (its own autogroup: the drawing UI does not share its CPU
share).
`LoopTrace` blames each late tick on a cause (`RunSummary.trace`). The log file's
chunk flush (zstd, 0.15 s of data) is triggered only right after a tick, never just before
one, and the file itself is written by a background thread (`bgfile`), so a disk that stalls
never stalls the loop. The pipe to the UI is written by a sender thread from a bounded
outbox, so a UI that stops reading costs snapshots, never the loop's timing. Period error is
|Δt_tick − 1/rate|; its statistics leave out the first `WARMUP_S` (first-use costs).
"""

from __future__ import annotations

import contextlib
import gc
import os
import resource
import time
import traceback
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from pathlib import Path
from typing import IO, Any, cast

from groundstation.bus import EventRecord, RunSummary, Shutdown, Snapshot
from groundstation.mavlink.endpoint import MavlinkEndpoint
from groundstation.mcaplog.bgfile import BackgroundFile
from groundstation.mcaplog.payloads import log_time_ns
from groundstation.mcaplog.scene import BodyGeometry
from groundstation.mcaplog.writer import REALTIME_FLUSH_INTERVAL_S, LogWriter
from groundstation.mocap.udp import MocapSource, open_mocap
from groundstation.runtime.core import StationCore
from groundstation.runtime.io import RuntimeIO
from groundstation.runtime.lifecycle import Lifecycle
from groundstation.runtime.links import Link
from groundstation.runtime.loop import LoopTrace, apply_scheduling
from groundstation.runtime.outbox import Outbox
from groundstation.runtime.settings import RuntimeSettings
from groundstation.runtime.stats import PeriodStats
from groundstation.runtime.vehicle import VehiclePort
from groundstation.scenarios.pair import PairConfig
from groundstation.station.config import VehicleConfig

SHUTDOWN_GRACE_S = 0.6  # after Shutdown, wait this long at most for disarm acks
WARMUP_S = 1.0  # period statistics start after this long
LATE_WARN_S = 0.005  # a period error above this (or a quarter period) is an event


@dataclass(frozen=True)
class RuntimeOptions:
    """Everything a runtime process needs (picklable: it crosses to the child process)."""

    vehicles: tuple[VehicleConfig, ...]
    links: tuple[VehiclePort, ...]
    mocap_url: str | None = None  # udp://HOST:PORT, or None for no motion capture
    mocap_ids: tuple[tuple[int, str], ...] = ()  # MAVLink system id → vehicle; default 1, 2, …
    mocap_bodies: tuple[tuple[str, str], ...] = ()  # rigid body → vehicle (libmotioncapture)
    mavlink_url: str | None = None  # the MAVLink bridge: udpout:HOST:PORT, udpin:…, tcpin:…
    settings: RuntimeSettings = field(default_factory=RuntimeSettings)
    log_path: str | None = None  # default: logs/gs-YYYYmmdd-HHMMSS.mcap
    duration_s: float | None = None  # stop by itself after this long (benchmarks)
    pair: PairConfig | None = None  # the coupling pair (scenarios), if the vehicles carry one
    # more of the log's "quadlink" metadata (the emulator's --fault specs, say)
    log_metadata: tuple[tuple[str, str], ...] = ()

    def ids(self) -> dict[int, str]:
        if self.mocap_ids:
            return dict(self.mocap_ids)
        return {i + 1: v.name for i, v in enumerate(self.vehicles)}

    def resolved_log_path(self) -> Path:
        if self.log_path is not None:
            return Path(self.log_path)
        return Path("logs") / time.strftime("gs-%Y%m%d-%H%M%S.mcap")


def radio_encoders(links: tuple[VehiclePort, ...]) -> dict[str, Any]:
    """Per link with a radio key file: the `AuthEncoder` sealing its uplink, its counter from
    the key's age on the wall clock (so above every frame an earlier run sent)."""
    out: dict[str, Any] = {}
    for lk in links:
        if lk.radio_key is not None:
            from groundstation.keys import key_path, load_key
            from groundstation.keys.provision import radio_encoder

            out[lk.name] = radio_encoder(load_key(key_path(lk.radio_key)), lk.name, time.time())
    return out


class Runtime:
    """The shell. `run()` returns when asked to stop (Shutdown, SIGTERM, pipe closed, duration).

    Owns the core, the links, the mocap source, the UI's end of the pipe and its outbox, the log
    writer, the period statistics, the loop trace, the clock origin and the lifecycle; `io`
    (a `RuntimeIO`) moves input and output between ticks with those it is handed.
    """

    def __init__(self, opts: RuntimeOptions, conn: Connection | None = None) -> None:
        self.opts = opts
        self.settings = opts.settings
        self.conn = conn
        self.core = StationCore(
            opts.vehicles, opts.links, opts.settings, opts.pair, radio_encoders(opts.links)
        )
        self.core.journal.scene.geometry = {  # the bodies the log's 3D scene draws
            c.name: BodyGeometry.plus(c.arm_length_m, c.rotor_radius_m, c.geometry_source)
            for c in opts.vehicles
        }
        fence = opts.settings.geofence  # drawn in world; the pair's stack when it couples
        self.core.journal.scene.geofence = (fence.x, fence.y, fence.z)
        if opts.pair is not None:
            self.core.journal.scene.pairs = ((opts.pair.upper, opts.pair.lower),)
        self.links = {
            lk.name: Link(lk.url, opts.settings.baud, opts.settings.reconnect_s)
            for lk in opts.links
        }
        self.mocap: MocapSource | None = open_mocap(
            opts.mocap_url, opts.ids(), dict(opts.mocap_bodies) or None
        )
        self.mavlink: MavlinkEndpoint | None = None
        if opts.mavlink_url is not None:
            names = [v.name for v in opts.vehicles]
            self.mavlink = MavlinkEndpoint(opts.mavlink_url, names, opts.settings.mavlink)
        self.log_path = opts.resolved_log_path()
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self._flush_clock = 0.0
        self.writer = LogWriter(
            self.log_path,
            opener=lambda p: cast(IO[bytes], BackgroundFile(p)),  # disk stalls stay off the loop
            clock=lambda: self._flush_clock,
            flush_interval_s=REALTIME_FLUSH_INTERVAL_S,  # a crash costs <= 0.25 s of it
            metadata={
                "source": "groundstation runtime",
                "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                "rate_hz": str(opts.settings.rate_hz),
                "links": ", ".join(f"{lk.name}={lk.url} ({lk.protocol})" for lk in opts.links),
                "mocap": opts.mocap_url or "",
                "mavlink": opts.mavlink_url or "",
                **dict(opts.log_metadata),
            },
        )
        self.outbox = Outbox(conn)
        self.period = PeriodStats(opts.settings.dt)
        self.lifecycle = Lifecycle()
        self._t0 = time.monotonic()
        self.scheduling = "normal"
        self.trace = LoopTrace()
        self.io = RuntimeIO(
            self.core,
            self.links,
            self.mocap,
            conn,
            self.settings,
            self.trace,
            self.lifecycle,
            self.now,
            self.mavlink,
        )

    def now(self) -> float:
        """The runtime clock: seconds since the loop started (since construction before)."""
        return time.monotonic() - self._t0

    def stop(self, reason: str = "") -> None:
        """Stop the loop (it returns before its next tick), saying why."""
        self.lifecycle.stop(reason)

    # the input side's steps, by their former names (tests drive them one by one)
    def _service_links(self, t: float) -> None:
        self.io.service_links(t)

    def _guard_sleep(self, seconds: float) -> None:
        self.io.guard_sleep(seconds)

    def _handle_input(self, timeout: float) -> bool:
        return self.io.handle_input(timeout)

    def _publish(self) -> None:
        mav = self.mavlink
        if mav is not None:
            t = self.now()
            for note in mav.take_notes():
                self.core.event(t, "info", note)
        events, results, records = self.core.drain()
        for rec in records:
            self.writer.write(rec.topic, log_time_ns(rec.t), rec.payload)
        if mav is not None:  # the bridge's answers go to its clients, not to the UI
            results = mav.publish(self.now(), events, results)
        for ev in events:
            self.outbox.put(ev)
        for r in results:
            self.outbox.put(r)

    # ----------------------------------------------------------------- the loop
    def run(self) -> RunSummary:
        s = self.settings
        dt = s.dt
        self.scheduling = apply_scheduling(s.scheduling)  # this thread only; the outbox's stays
        if os.getsid(0) == os.getpid():
            self.scheduling += ", own session"
        self._t0 = time.monotonic()
        self.writer.clock_origin(self._t0)  # so that replay can merge the emulator's log
        self.io.service_links(0.0)
        self.core.event(0.0, "info", f"runtime: {s.rate_hz:g} Hz, scheduling {self.scheduling}")
        self._publish()
        gc.collect()
        gc.freeze()  # long-lived setup objects out of the collector's way
        self.trace.install_gc_hook()
        k = 0
        next_snapshot = 0.0
        next_loop_rec = 1.0
        next_late = 0.0
        error: str | None = None
        io, life = self.io, self.lifecycle
        try:
            while not life.stopped:
                due = self._t0 + k * dt
                io.wait_until(due)
                if life.stopped:
                    break
                now = time.monotonic()
                t = now - self._t0
                if t >= WARMUP_S:  # first-use costs (imports, schemas, first frames) excluded
                    self.trace.tick(due, now)
                    err = self.period.tick(now)
                    if err is not None and err > max(LATE_WARN_S, 0.25 * dt) and t >= next_late:
                        next_late = t + 1.0  # at most one such warning a second
                        msg = f"HL loop: a period off by {err * 1e3:.1f} ms"
                        self.core.event(t, "warning", msg)
                io.handle_input(0.0)  # what arrived during the guard, before the tick
                self.core.tick(t)
                io.write_links(t)
                self.core.service(t)
                io.service_links(t)
                if t >= next_snapshot:
                    next_snapshot = t + 1.0 / s.snapshot_hz
                    snap = self._snapshot(t)
                    self.outbox.put(snap)
                    if self.mavlink is not None:
                        self.mavlink.snapshot(t, snap)
                if t >= next_loop_rec:
                    next_loop_rec = t + 1.0
                    self.core.loop_record(t, *self._pcts(), self._loop_extra())
                self._publish()
                if self.mavlink is not None:
                    self.mavlink.flush(t)  # answers, texts and the streams due
                self._flush_clock = t  # the log's chunk flush may happen now, after the tick
                self.writer.maybe_flush()
                self.trace.done(time.monotonic())
                if self.opts.duration_s is not None and t >= self.opts.duration_s:
                    life.begin_shutdown(t)
                    self.core.handle(t, Shutdown())
                if life.shutdown_t is not None and (
                    not self.core.commands_pending() or t - life.shutdown_t > SHUTDOWN_GRACE_S
                ):
                    self.stop(life.reason or "shutdown")
                k += 1
                behind = time.monotonic() - (self._t0 + k * dt)
                if behind > dt:  # a stall: skip the missed ticks rather than burst
                    k += int(behind / dt)
        except Exception as e:  # report, then close everything properly
            error = f"{type(e).__name__}: {e}"
            self.core.event(self.now(), "error", f"runtime error: {error}")
            self.outbox.put(EventRecord(self.now(), "error", traceback.format_exc(limit=8)))
        return self._finish(error)

    def _pcts(self) -> tuple[float | None, float | None]:
        return self.period.percentile(50), self.period.percentile(99)

    def _loop_extra(self) -> dict[str, Any]:
        ru = resource.getrusage(resource.RUSAGE_SELF)
        return {
            "period_error_max_s": self.period.max_s,
            "period_error_max_at_s": (
                None if self.period.max_t is None else self.period.max_t - self._t0
            ),
            "overruns": self.period.overruns,
            "cpu_s": ru.ru_utime + ru.ru_stime,
            "outbox_dropped": self.outbox.dropped,
            "scheduling": self.scheduling,
        }

    def _snapshot(self, t: float) -> Snapshot:
        p50, p99 = self._pcts()
        return self.core.snapshot(
            t, p50, p99, hl_overruns=self.period.overruns, log_path=str(self.log_path)
        )

    def _finish(self, error: str | None) -> RunSummary:
        t = self.now()
        self.trace.remove_gc_hook()
        with contextlib.suppress(Exception):
            self.core.loop_record(t, *self._pcts(), self._loop_extra())
            self.core.event(t, "info", f"runtime stopped ({self.lifecycle.reason or 'error'})")
            self._publish()
            self.outbox.put(self._snapshot(t))
        for link in self.links.values():
            link.close()
        if self.mocap is not None:
            self.mocap.close()
        if self.mavlink is not None:
            with contextlib.suppress(Exception):
                self.mavlink.flush(t)
            self.mavlink.close()
        self.writer.close()
        ru = resource.getrusage(resource.RUSAGE_SELF)
        p50, p99 = self._pcts()
        summary = RunSummary(
            duration_s=t,
            ticks=self.core.ticks,
            rate_hz=self.settings.rate_hz,
            period_error_p50_s=p50,
            period_error_p99_s=p99,
            period_error_max_s=self.period.max_s,
            overruns=self.period.overruns,
            cpu_user_s=ru.ru_utime,
            cpu_system_s=ru.ru_stime,
            log_path=str(self.log_path),
            latency={n: v.latency.percentiles() for n, v in self.core.v.items()},
            reconnects={n: lk.reconnects for n, lk in self.links.items()},
            error=error,
            scheduling=self.scheduling,
            trace=self.trace.summary(),
        )
        self.outbox.put(summary)
        self.outbox.close()
        return summary
