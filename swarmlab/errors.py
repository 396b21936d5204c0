"""Errors a user can cause. Each carries a one-line message naming the field or file."""


class ConfigError(ValueError):
    """A config value, component name or input file is not what was expected."""


def check(condition: bool, field: str, expected: str, got: object) -> None:
    """Raise a ConfigError naming `field` unless `condition` holds."""
    if not condition:
        raise ConfigError(f"{field}: expected {expected}, got {got!r}")
