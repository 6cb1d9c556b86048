"""quadlink ground station: high-level control, protocol, logging and the operator TUI."""
