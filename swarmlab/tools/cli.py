"""The tools' command line: `key=value` arguments and one way to fail.

Every tool (`swarmlab-evaluate`, `-animate`, `-viewer`, `-report`, `-plots`, each also
`python -m swarmlab.tools.<tool>`) takes its own keys as `key=value`, run or sweep
directories as plain arguments where it reads runs, and hands every other `key=value` on
as a config override (`world.n_agents=20`, `controller=snn`). `-h` / `--help` prints the
tool's docstring. A bad argument, config or input file ends the tool with one line on
stderr, `swarmlab-<tool>: error: <what, naming the key or file>`, and exit status 2.
"""
from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass

from swarmlab.core.errors import ConfigError, one_line

HELP = ("-h", "--help")


@dataclass(frozen=True)
class Key:
    """One of a tool's own keys: how its text becomes a value, and the value when it is not given."""

    name: str
    type: Callable[[str, str], object] | None = None  # (text, key) -> value; None: the text itself
    default: object = None
    required: bool = False

    def value(self, text: str) -> object:
        return text if self.type is None else self.type(text, self.name)


MAX_SEED = 2**63 - 1  # spawn seeds are int64 in the compiled episode (spawns.*: [0, 2**63))
MAX_SPAWNS = 100_000  # spawns one command scores (1000x the paper's held-out 100)
MAX_COUNT = 10**7  # ticks, agents, trail lengths, frame steps


def integer(minimum: int, expected: str | None = None, maximum: int | None = None) -> Callable[[str, str], int]:
    """An integer in [minimum, maximum]; `expected` words the refusal (default: 'an integer >= minimum'
    or 'an integer in [minimum, maximum]'). The maximum keeps a typo (`width=128000`) from
    overflowing or allocating before any work."""
    if expected is None:
        expected = f"an integer >= {minimum}" if maximum is None else f"an integer in [{minimum}, {maximum}]"
    elif maximum is not None:
        expected = f"{expected}, at most {maximum}"

    def parse(text: str, key: str) -> int:
        try:
            number = int(text) if len(text) <= 40 else None  # int() of a huge string is slow and never in range
        except ValueError:
            number = None
        if number is None or number < minimum or (maximum is not None and number > maximum):
            raise ConfigError(f"{key}: expected {expected}, got {text!r}")
        return number

    return parse


def boolean(text: str, key: str) -> bool:
    if text.lower() in ("true", "1", "yes"):
        return True
    if text.lower() in ("false", "0", "no"):
        return False
    raise ConfigError(f"{key}: expected true or false, got {text!r}")


@dataclass
class Arguments:
    own: dict  # every own key: its value, its default, or None
    dirs: list[str]  # plain arguments (a tool that takes none refuses them)
    overrides: list[str]  # config overrides, in order


def parse(argv: list[str], keys: tuple[Key, ...], usage: str, doc: str | None, dirs: bool = False,
          overrides: bool = True) -> Arguments:
    """Split `argv` into the tool's own keys (typed, defaults filled in), plain arguments
    (`dirs`) and config overrides (`overrides`); `-h` / `--help` prints `doc` and exits 0."""
    by_name = {k.name: k for k in keys}
    own, plain, rest = {}, [], []
    for arg in argv:
        if arg in HELP:
            print((doc or usage).strip())
            sys.exit(0)
        key, eq, text = arg.partition("=")
        if eq and key in by_name:
            own[key] = by_name[key].value(text)
        elif eq and overrides:
            rest.append(arg)
        elif eq:
            raise ConfigError(f"{key}: unknown option; {usage}")
        elif arg.startswith("-"):
            raise ConfigError(f"{arg}: unknown flag; {usage}")
        elif dirs:
            plain.append(arg)
        else:
            raise ConfigError(f"argument {arg!r}: expected key=value; {usage}")
    for k in keys:
        if k.name not in own:
            if k.required:
                raise ConfigError(f"{k.name}: missing; {usage}")
            own[k.name] = k.default
    return Arguments(own, plain, rest)


def _caught() -> tuple[type[BaseException], ...]:
    """What a bad argument, config or input file raises: ours, Hydra's, OmegaConf's, the system's."""
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    return ConfigError, HydraException, OmegaConfBaseException, OSError, subprocess.SubprocessError


def fail(prog: str, message: str) -> None:
    print(f"{prog}: error: {message}", file=sys.stderr)
    sys.exit(2)


@contextmanager
def errors(prog: str, also: tuple[type[BaseException], ...] = ()):
    """Run the body; a bad argument, config or input file (or one of the tool's own `also`)
    becomes `prog: error: <one line>`, exit 2."""
    try:
        yield
    except (*_caught(), *also) as exc:
        fail(prog, str(exc) if isinstance(exc, ConfigError) else one_line(exc))
