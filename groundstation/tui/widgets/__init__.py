"""Widgets of the operator's TUI, one module per panel."""
