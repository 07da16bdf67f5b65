"""Errors of the core algorithms."""


class CoreError(Exception):
    """Base of the errors raised by lidar_fhwa.core."""


class CalibrationError(CoreError):
    """The road frame could not be set up from the given extrinsics or points."""


class ConfigError(CoreError):
    """A configuration value is out of range or inconsistent with another."""


class ReconstructionError(CoreError):
    """A pass held too little to build a vehicle model from."""


class RegistrationError(CoreError):
    """Two clouds could not be registered: too few points, or a malformed input."""


class ProfileError(CoreError):
    """A model too small or too flat to take a lower profile of."""


class AxleError(CoreError):
    """A model that axles cannot be read from."""


class RuleTableError(CoreError):
    """A class rule table that is malformed or contradicts itself."""


class ModelFileError(CoreError):
    """A classifier file that cannot be read, or features it was not trained on."""


class InspectionError(CoreError, ValueError):
    """A vehicle model with no carriage to measure: empty, not finite, or a car."""
