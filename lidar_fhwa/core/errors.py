"""Errors of the core algorithms."""


class CoreError(Exception):
    """Base of the errors raised by lidar_fhwa.core."""


class CalibrationError(CoreError):
    """The road frame could not be set up from the given extrinsics or points."""


class ConfigError(CoreError):
    """A configuration value is out of range or inconsistent with another."""
