"""What flows between the ground station's runtime (the high-level loop) and its UI.

The runtime runs in its own process so that drawing never disturbs the 20 Hz loop. It sends
`Snapshot`s (state down, ~10 Hz), `EventRecord`s and, last, a `RunSummary`; the UI sends
`UiRequest`s (messages up).
Everything here is a frozen, picklable dataclass with SI units inside and the unit in the name
where it is not SI; the UI converts to degrees for display.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


# --------------------------------------------------------------------------- state down
@dataclass(frozen=True)
class LinkView:
    """One vehicle's serial link as the station sees it."""

    url: str  # what serial_for_url was given (/dev/pts/3, socket://…, loop://)
    state: str  # "connected" | "connecting" | "lost"
    protocol: str  # "v1" | "v2"
    rx_frames_per_s: float
    tx_frames_per_s: float
    bad_frames: int  # frames the station's decoder rejected
    vehicle_bad_frames: int | None  # what the vehicle reports (telemetry), None for v1
    latency_p50_s: float | None  # set point sent → applied (seq echoed in telemetry)
    latency_p99_s: float | None
    rx_bytes_per_s: float
    tx_bytes_per_s: float
    budget_bytes_per_s: float  # baud / 10
    reconnects: int = 0
    rx_silent_s: float | None = None  # since the last byte received (None: nothing yet) [s]
    dropped_bytes: int = 0  # bytes the port would not take (or written while it was down)
    last_error: str = ""  # why the link was lost, while it is


@dataclass(frozen=True)
class ScheduleView:
    """Where a station's gain schedule is (interception, joint controller)."""

    schedule: str  # its name ("intercept", "joint")
    stage: str
    stage_index: int
    stages: tuple[str, ...]
    in_stage_s: float  # [s]
    kp: tuple[float, float, float]  # the gains in force [1/s²]
    kd: tuple[float, float, float]  # [1/s]
    next_when: str  # what leaves this stage ("" in the last one)


@dataclass(frozen=True)
class TruthCheck:
    """Replay only: the station's estimate against the emulator's truth (`replay_truth`)."""

    position_error_m: float | None  # |p_est − p_true| at the newest estimate [m]
    velocity_error_m_s: float | None  # |v_est − v_true| at it [m/s]
    lag_s: float | None  # delay of p_est behind p_true over the window (None: no motion) [s]
    window_s: float  # the window the lag and RMS are taken over [s]
    rms_position_m: float | None = None  # RMS of p_est − p_true(t − lag) over it [m]
    rms_velocity_m_s: float | None = None  # RMS of v_est − v_true(t − its lag) [m/s]
    velocity_lag_s: float | None = None  # delay of v_est behind v_true [s]
    clock_offset_s: float = 0.0  # added to the emulator log's times to meet the station's [s]


@dataclass(frozen=True)
class VehicleView:
    """Everything the operator sees of one vehicle."""

    name: str
    station_mode: str  # idle | hold | goto | land | intercept | coupled
    link: LinkView
    # from telemetry (None until the first frame, or with protocol v1)
    vehicle_mode: str | None  # CALIBRATING | DISARMED | ARMED
    led_on: bool | None
    calibration_remaining_s: float | None
    armed: bool | None
    failsafe: str | None  # NONE | LEVEL_DESCEND | MOTORS_OFF
    attitude_reported: tuple[float, float, float] | None  # IMU frame [rad]
    pulses_us: tuple[float, ...] | None
    telemetry_age_s: float | None
    # from motion capture and the controller
    position: tuple[float, float, float] | None  # [m]
    velocity: tuple[float, float, float] | None  # [m/s]
    yaw: float | None  # [rad]
    position_sp: tuple[float, float, float]  # applied set point [m]
    yaw_sp: float  # [rad]
    attitude_cmd: tuple[float, float, float] | None  # IMU frame [rad], last sent
    thrust_cmd_n: float | None
    thrust_cmd_us: float | None
    saturated: bool = False
    mocap_age_s: float | None = None
    mocap_rate_hz: float | None = None  # frames/s over the last second (None: never seen)
    reference_position: tuple[float, float, float] | None = None  # tracked this tick [m]
    #   (the landing ramp, the docking aim: differs from position_sp outside goto/hold)
    setpoints_sent: bool = True  # False while the link is down or motion capture is stale
    schedule: ScheduleView | None = None  # its gain schedule, while one runs
    truth_check: TruthCheck | None = None  # replay with an emulator log: estimate vs truth
    reset_cause: str | None = None  # POWER_ON | EXTERNAL | BROWN_OUT | WATCHDOG (telemetry)


@dataclass(frozen=True)
class Snapshot:
    t: float  # runtime clock [s] since it started
    vehicles: tuple[VehicleView, ...]
    hl_rate_hz: float
    hl_period_error_p50_s: float | None = None
    hl_period_error_p99_s: float | None = None
    scenario: str | None = None
    gains: dict[str, dict[str, tuple[float, float, float]]] = field(default_factory=dict)
    hl_overruns: int = 0  # periods longer than twice nominal since start
    log_path: str | None = None  # the MCAP file the runtime writes
    scenario_status: str = ""  # one line: the running (or last) scenario's state
    scenarios: tuple[str, ...] = ()  # what StartScenario accepts now (empty: no coupling pair)
    pair: tuple[str, str] | None = None  # (upper, lower) of the coupling pair


@dataclass(frozen=True)
class EventRecord:
    t: float
    level: str  # "info" | "warning" | "error"
    message: str


# --------------------------------------------------------------------------- requests up
@dataclass(frozen=True)
class SetTarget:
    """Apply a set point (the "Update set points" button): validated by the runtime."""

    vehicle: str
    position: tuple[float, float, float]  # [m]
    yaw: float = 0.0  # [rad]


@dataclass(frozen=True)
class VehicleAction:
    vehicle: str  # or "*" for every vehicle
    action: str  # "arm" | "disarm" | "hold" | "land" | "kill" | "idle" | "calibrate"


@dataclass(frozen=True)
class SetGains:
    vehicle: str
    kp: tuple[float, float, float]
    kd: tuple[float, float, float]


@dataclass(frozen=True)
class StartScenario:
    """Start a coupling scenario on the station's pair (`groundstation.scenarios`)."""

    name: str  # "static-coupling" | "intercept"


@dataclass(frozen=True)
class Shutdown:
    pass


UiRequest = SetTarget | VehicleAction | SetGains | StartScenario | Shutdown


@dataclass(frozen=True)
class RequestResult:
    """The runtime's answer to a request: refused requests say why."""

    request: UiRequest
    ok: bool
    message: str = ""


# --------------------------------------------------------------------------- the handle
class RuntimeClient:
    """What the UI holds: a handle on a runtime (usually in another process).

    Implementations: `groundstation.runtime.shell.RuntimeProcess` (live, a child process joined by a
    multiprocessing pipe) and, later, a log replayer. `poll()` never blocks.
    """

    def send(self, request: UiRequest) -> None:
        raise NotImplementedError

    def poll(self) -> list[Snapshot | EventRecord | RequestResult]:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError


@dataclass(frozen=True)
class RunSummary:
    """What a finished run measured (sent up the pipe last)."""

    duration_s: float
    ticks: int
    rate_hz: float
    period_error_p50_s: float | None
    period_error_p99_s: float | None
    period_error_max_s: float
    overruns: int
    cpu_user_s: float
    cpu_system_s: float
    log_path: str
    latency: dict[str, tuple[float | None, float | None]]  # vehicle → (p50, p99) [s]
    reconnects: dict[str, int]
    error: str | None = None
    scheduling: str = "normal"
    trace: dict[str, Any] = field(default_factory=dict)  # LoopTrace.summary(): late ticks, why
