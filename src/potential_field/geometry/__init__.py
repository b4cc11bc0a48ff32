"""Coordinate frames: world meters, agent-frame patch cells."""
