"""Exception types. Each message names what was wrong: a file and field, a joint, a packet."""


class ConductorError(Exception):
    """Base class of every error Conductor raises on purpose."""


class ConfigError(ConductorError):
    """A config file or ``--set`` override is malformed; the message names file and field."""


class PluginError(ConductorError):
    """An unknown or broken platform, driver or algorithm plugin."""


class StateError(ConductorError):
    """A state variable is missing or misused; the message names the variable and platform."""


class SafetyError(ConductorError):
    """A command was rejected (NaN, inf) or a limit tripped; the robot went to its safe state."""


class FallDetected(ConductorError):
    """Trunk tilt or base height left the allowed range; the run stopped cleanly."""


class DriverError(ConductorError):
    """Hardware or simulator fault; the message names the device (servo, board) and joints."""
