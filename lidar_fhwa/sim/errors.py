"""Errors raised by the simulator."""

from __future__ import annotations


class SimError(Exception):
    """Base of every error raised by :mod:`lidar_fhwa.sim`."""


class SimConfigError(SimError):
    """A simulator configuration value is invalid."""
