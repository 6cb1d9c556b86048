"""quadlink's ground station: the operator's program.

Motion capture in, a 10–20 Hz high-level position controller per vehicle, set points out over
serial links to the autopilots, MCAP logs of everything, and the operator's terminal UI. The
packages (docs/ARCHITECTURE.md): `protocol`, `control`, `station` (pure decisions), `mocap`,
`mcaplog`, `scenarios`, `runtime` (the real-time shell), `replay`, `headless`, `figures`,
`tui`, `cli`; `bus` is what flows between the runtime and a UI. It imports nothing from
`firmware_emu`.
"""

__all__: list[str] = []
