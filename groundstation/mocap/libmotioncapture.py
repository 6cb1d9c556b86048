"""Motion capture systems through libmotioncapture (PyPI `motioncapture`, as in Crazyswarm2):
Vicon, OptiTrack, Qualisys, VRPN (and libmotioncapture's own `mock`) behind `MocapSource`.

URLs: `vicon://HOST`, `optitrack://HOST`, `qualisys://HOST`, `vrpn://HOST`, `mock://`; a
query adds libmotioncapture's own options as strings (`qualisys://HOST?port=22223`,
`mock://?rigid_bodies=quad1(0,0,0.1,1,0,0,0)&frequency=100`) and quadlink's `up=z|y`.
Rigid bodies are named in the tracker; `bodies` maps a body's name to a vehicle (default: the
vehicle's own name; `--mocap-id quad1=cf_body_1`). Bodies of no vehicle are counted in
`unknown_bodies` and ignored.

Frames and units (`to_world`, tested): libmotioncapture hands out positions in metres (its
Vicon backend divides the SDK's millimetres by 1000) and rotations as Eigen quaternions with
named parts w, x, y, z (its mock's configuration string orders them x, y, z, qw, qx, qy, qz;
Vicon's SDK gives x, y, z, w and libmotioncapture reorders them). quadlink's world is x forward,
y left, z up: a z-up tracker (Vicon, Qualisys; OptiTrack and VRPN set to z up, as Crazyswarm
requires) maps unchanged, and the yaw ψ is the Z-Y-X Euler angle about z of the body's
quaternion. `up=y` (OptiTrack's default, y up) rotates the world by +90° about x first:
(x, y, z)_tracker → (x, −z, y) ours, the quaternion conjugated by the same rotation.

Threads: libmotioncapture blocks in `connect` and `waitForNextFrame`, so a thread of its own
runs them, stamps each frame with the monotonic clock as it returns (the Python bindings carry
no capture time) and queues the poses; `poll(now)` never blocks, drains the queue and maps the
stamps onto the runtime's clock by the lower envelope of (poll time − stamp) (`ClockMapper`),
as the UDP source does. A byte on a pipe per frame (`fileno()`) wakes the runtime's select. A
body the tracker stops seeing simply sends no frames (libmotioncapture leaves occluded bodies
out): the station's dropout policy (`groundstation.station.dropout`) decides what to do.
"""

from __future__ import annotations

import contextlib
import math
import os
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from typing import Any
from urllib.parse import parse_qsl, urlparse

from groundstation.mocap.clock import ClockMapper
from groundstation.mocap.errors import MocapError
from groundstation.mocap.frame import MocapFrame

SCHEMES = ("vicon", "optitrack", "qualisys", "vrpn", "mock")
CONNECT_WAIT_S = 5.0  # how long the constructor waits for the tracker before going on
QUEUE_MAX = 4096  # poses kept for the loop (the oldest are dropped beyond)
MONOTONIC_STEP_S = 1e-6  # a held frame's time after its body's last [s]

Pose = tuple[float, str, tuple[float, float, float], tuple[float, float, float, float]]
Quat = tuple[float, float, float, float]  # (w, x, y, z)

_S = math.sqrt(0.5)
_Y_UP_TO_Z_UP: Quat = (_S, _S, 0.0, 0.0)  # +90° about x


def _qmul(a: Quat, b: Quat) -> Quat:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def yaw_of(q: Quat) -> float:
    """Yaw ψ [rad] of a body whose rotation is q = (w, x, y, z) (Z-Y-X Euler angles, z up)."""
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def to_world(
    position: Sequence[float], q: Quat, up: str = "z"
) -> tuple[tuple[float, float, float], float]:
    """A tracker's pose (metres; quaternion w, x, y, z) → quadlink's (position [m], yaw [rad])."""
    x, y, z = (float(v) for v in position)
    if up == "z":
        return (x, y, z), yaw_of(q)
    if up == "y":
        r = _Y_UP_TO_Z_UP
        rq = _qmul(_qmul(r, q), (r[0], -r[1], -r[2], -r[3]))
        return (x, -z, y), yaw_of(rq)
    raise MocapError(f"up must be z or y, got {up!r}")


def parse_tracker_url(url: str) -> tuple[str, dict[str, str], str]:
    """(libmotioncapture type, its configuration, up axis) from a URL (module docstring)."""
    u = urlparse(url)
    if u.scheme not in SCHEMES:
        raise MocapError(
            f"motion capture URL must be one of {', '.join(s + '://' for s in SCHEMES)}, "
            f"got {url!r}"
        )
    cfg = dict(parse_qsl(u.query, keep_blank_values=True))
    up = cfg.pop("up", "z")
    if up not in ("z", "y"):
        raise MocapError(f"{url}: up must be z or y, got {up!r}")
    if u.scheme != "mock":
        if not u.netloc:
            raise MocapError(f"{url}: give the tracker's host, e.g. {u.scheme}://192.168.1.10")
        cfg.setdefault("hostname", u.netloc)
    return u.scheme, cfg, up


def _connect_motioncapture(kind: str, cfg: Mapping[str, str]) -> Any:
    import motioncapture  # the C++ library's bindings load only with this source

    return motioncapture.connect(kind, dict(cfg))


class TrackerSource:
    """A `MocapSource` reading a libmotioncapture tracker in a thread of its own.

    Owns the tracker's thread, the queue of poses it fills, the wake-up pipe, one `ClockMapper`
    per body and the counters (`frames`, `tracker_frames`, `unknown_bodies`, `error`).
    `connect` and `clock` are libmotioncapture's `connect` and `time.monotonic` unless given
    (tests hand in fakes).
    """

    def __init__(
        self,
        url: str,
        bodies: Mapping[str, str],
        connect: Callable[[str, Mapping[str, str]], Any] | None = None,
        clock: Callable[[], float] = time.monotonic,
        connect_wait_s: float = CONNECT_WAIT_S,
    ) -> None:
        self.url = url
        self.kind, self.cfg, self.up = parse_tracker_url(url)
        self.bodies = dict(bodies)
        self._connect = connect or _connect_motioncapture
        self._clock = clock
        self._queue: deque[Pose] = deque(maxlen=QUEUE_MAX)
        self._rfd, self._wfd = os.pipe()
        os.set_blocking(self._rfd, False)
        os.set_blocking(self._wfd, False)
        self._stop = threading.Event()
        self._connected = threading.Event()
        self.error: str | None = None
        self.clocks: dict[str, ClockMapper] = {}
        self.unknown_bodies: set[str] = set()
        self.frames = 0  # poses handed out
        self.tracker_frames = 0  # frames the tracker delivered
        self.clock_resets = 0
        self.held_frames = 0  # frames whose mapped time was held after the body's last
        self._last_t: dict[str, float] = {}
        self._thread = threading.Thread(target=self._run, name=f"mocap {self.kind}", daemon=True)
        self._thread.start()
        self._connected.wait(connect_wait_s)
        if self.error is not None:
            self.close()
            raise MocapError(f"cannot connect to {url}: {self.error}")

    # ----------------------------------------------------------------- the thread
    def _run(self) -> None:
        try:
            mc = self._connect(self.kind, self.cfg)
        except Exception as e:  # libmotioncapture raises RuntimeError; report whatever it is
            self.error = f"{type(e).__name__}: {e}"
            self._connected.set()
            return
        self._connected.set()
        while not self._stop.is_set():
            try:
                mc.waitForNextFrame()
                stamp = self._clock()
                bodies = mc.rigidBodies
            except Exception as e:
                self.error = f"{type(e).__name__}: {e}"
                return
            self.tracker_frames += 1
            got = False
            for name, rb in bodies.items():
                p = rb.position
                r = rb.rotation
                pos = (float(p[0]), float(p[1]), float(p[2]))
                q = (float(r.w), float(r.x), float(r.y), float(r.z))
                if not all(math.isfinite(v) for v in pos + q):
                    continue  # a body the tracker could not solve this frame
                self._queue.append((stamp, str(name), pos, q))
                got = True
            if got:
                with contextlib.suppress(BlockingIOError, OSError):
                    os.write(self._wfd, b"\0")

    # ----------------------------------------------------------------- MocapSource
    def fileno(self) -> int | None:
        return self._rfd

    def poll(self, now: float) -> list[tuple[str, MocapFrame]]:
        with contextlib.suppress(BlockingIOError, OSError):
            while os.read(self._rfd, 4096):
                pass
        out: list[tuple[str, MocapFrame]] = []
        while self._queue:
            stamp, body, pos, q = self._queue.popleft()
            name = self.bodies.get(body)
            if name is None:
                self.unknown_bodies.add(body)
                continue
            clock = self.clocks.setdefault(name, ClockMapper(window_s=5.0))
            if clock.observe(now, stamp):
                self.clock_resets += 1
            position, yaw = to_world(pos, q, self.up)
            # a body's times never go back: when the envelope drops (a poll came sooner after
            # its frame than any before), the frames already handed out were late by the drop,
            # and the next ones are held just after the last until their own times pass it
            t = clock.to_local(stamp)
            last = self._last_t.get(name)
            if last is not None and t <= last:
                t = last + MONOTONIC_STEP_S
                self.held_frames += 1
            self._last_t[name] = t
            out.append((name, MocapFrame(t, position, yaw)))
            self.frames += 1
        return out

    @property
    def connected(self) -> bool:
        return self._connected.is_set() and self.error is None

    def close(self) -> None:
        """Stop the thread (it may sit in `waitForNextFrame` until the next frame: daemon)."""
        self._stop.set()
        self._thread.join(timeout=0.5)
        if self._thread.is_alive():  # it may still write: closing would free the fd for reuse
            return
        for fd in (self._rfd, self._wfd):
            with contextlib.suppress(OSError):
                os.close(fd)
