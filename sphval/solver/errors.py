"""The solver's error for a bad configuration (one line, exit status 2 on the command line)."""


class ConfigError(ValueError):
    """A configuration value is unknown or out of its allowed range."""
