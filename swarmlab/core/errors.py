"""Errors a user can cause. Each carries a one-line message naming the field or file."""


class ConfigError(ValueError):
    """A config value, component name or input file is not what was expected."""


def check(condition: bool, field: str, expected: str, got: object) -> None:
    """Raise a ConfigError naming `field` unless `condition` holds."""
    if not condition:
        raise ConfigError(f"{field}: expected {expected}, got {got!r}")


def is_number(v: object) -> bool:
    """A real number (not a bool)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def check_finite(field: str, value: object, expected: str, low: float | None = None, high: float | None = None,
                 low_open: bool = False) -> None:
    """`value` is a finite number in [low, high] (or (low, high] with low_open); else a ConfigError naming `field`."""
    import math

    ok = is_number(value) and math.isfinite(value)
    if ok and low is not None:
        ok = value > low if low_open else value >= low
    if ok and high is not None:
        ok = value <= high
    check(ok, field, expected, value)


def one_line(exc: BaseException) -> str:
    """Hydra / OmegaConf errors span several lines; keep the message and the key it names."""
    if exc.__cause__ is not None and "full_key" in str(exc.__cause__):
        exc = exc.__cause__
    lines = [ln.strip() for ln in str(exc).strip().splitlines() if ln.strip()]
    if not lines:
        return type(exc).__name__
    for i, ln in enumerate(lines):
        if ln.startswith("full_key:") and i > 0:
            return f"{ln.split(':', 1)[1].strip()}: {lines[i - 1]}"
    return lines[0]
