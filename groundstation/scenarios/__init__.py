"""Coupling scenarios the ground station runs live: pair data, the catalogue, the runner."""
