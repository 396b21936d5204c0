"""The tools' command line (swarmlab/tools/cli.py): console scripts, `key=value` parsing, one error line."""
import subprocess
import sys
from pathlib import Path

import pytest

from swarmlab.core.errors import ConfigError
from swarmlab.tools import cli

TOOLS = ("evaluate", "animate", "viewer", "report", "plots", "archive")


def script(name: str) -> Path:
    """A console script of the installed package, next to the interpreter running the tests."""
    path = Path(sys.executable).parent / name
    if not path.is_file():
        pytest.skip(f"{name} not installed (pip install -e .)")
    return path


@pytest.mark.parametrize("tool", TOOLS)
def test_console_script_help_exits_zero(tool):
    r = subprocess.run([str(script(f"swarmlab-{tool}")), "--help"], capture_output=True, text=True, timeout=120,
                       check=False)
    assert r.returncode == 0, r.stderr
    assert f"swarmlab-{tool}" in r.stdout and not r.stderr.strip(), (r.stdout, r.stderr)


@pytest.mark.parametrize("tool", TOOLS)
def test_module_form_and_the_script_fail_alike(tool, tmp_path):
    """`python -m swarmlab.tools.<tool>` still runs; a bad flag is one line, exit 2, from either form."""
    for command in ([sys.executable, "-m", f"swarmlab.tools.{tool}"], [str(script(f"swarmlab-{tool}"))]):
        r = subprocess.run([*command, "--no-such-flag"], capture_output=True, text=True, timeout=120, cwd=tmp_path,
                           check=False)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.returncode == 2 and len(lines) == 1, r.stderr
        assert lines[0].startswith(f"swarmlab-{tool}: error: --no-such-flag: unknown flag; usage: "), lines[0]
    assert not list(tmp_path.iterdir())


KEYS = (cli.Key("genome", required=True), cli.Key("seeds", cli.integer(1), 100), cli.Key("out"),
        cli.Key("mlflow", cli.boolean, True))


def test_parse_splits_own_keys_dirs_and_overrides():
    args = cli.parse(["genome=a.json", "world.n_agents=20", "seeds=3", "controller=snn", "mlflow=no"], KEYS,
                     "usage: t", None)
    assert args.own == {"genome": "a.json", "seeds": 3, "out": None, "mlflow": False}
    assert args.overrides == ["world.n_agents=20", "controller=snn"] and args.dirs == []
    args = cli.parse(["runs/a", "genome=x", "runs/b"], KEYS, "usage: t", None, dirs=True, overrides=False)
    assert args.dirs == ["runs/a", "runs/b"] and args.own["seeds"] == 100


@pytest.mark.parametrize("argv,kw,message", [
    (["seeds=3"], {}, "genome: missing; usage: t"),
    (["genome=a", "seeds=0"], {}, "seeds: expected an integer >= 1, got '0'"),
    (["genome=a", "seeds=x"], {}, "seeds: expected an integer >= 1, got 'x'"),
    (["genome=a", "mlflow=maybe"], {}, "mlflow: expected true or false, got 'maybe'"),
    (["genome=a", "stray"], {}, "argument 'stray': expected key=value; usage: t"),
    (["genome=a", "-x"], {"dirs": True}, "-x: unknown flag; usage: t"),
    (["genome=a", "colour=red"], {"overrides": False}, "colour: unknown option; usage: t"),
])
def test_parse_refusals_name_the_argument(argv, kw, message):
    with pytest.raises(ConfigError) as info:
        cli.parse(argv, KEYS, "usage: t", None, **kw)
    assert str(info.value) == message


def test_help_prints_the_docstring(capsys):
    with pytest.raises(SystemExit) as e:
        cli.parse(["genome=a", "-h"], KEYS, "usage: t", "The tool.\n\n    t genome=PATH\n")
    assert e.value.code == 0 and capsys.readouterr().out == "The tool.\n\n    t genome=PATH\n"


def test_errors_is_one_line_and_exit_two(capsys):
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from omegaconf import OmegaConf

    for raise_it in (lambda: cli.parse([], KEYS, "usage: t", None),
                     lambda: OverridesParser.create().parse_overrides(["a=[1"]),  # Hydra's, several lines
                     lambda: OmegaConf.create({"a": 1}).b.c,  # OmegaConf's
                     lambda: Path("/no/such/dir/file").read_text()):
        with pytest.raises(SystemExit) as e, cli.errors("swarmlab-t"):
            raise_it()
        err = capsys.readouterr().err
        assert e.value.code == 2 and err.startswith("swarmlab-t: error: ") and err.count("\n") == 1, err
    with pytest.raises(KeyError), cli.errors("swarmlab-t"):  # a bug is not a bad argument: its traceback stays
        raise KeyError("a bug")
