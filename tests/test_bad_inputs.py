"""A corpus of bad inputs over every entry point.

Each one must end with exit code 2 and exactly one line on stderr naming the field or file,
with no traceback, no hang and nothing written. Most cases run in-process (the entry
point's `main(argv)`, SystemExit and stderr captured): for `python -m swarmlab` Hydra's
app is replaced by a stub, so a case also proves it was refused before Hydra made any
directory. Every command-line case is also checked against `validate.preflight` directly
on its composed config. A handful run as real subprocesses (plugins, which load once per
process, and refusals that happen inside a run).
"""
from __future__ import annotations

import inspect
import json
import pickle
import shlex
import sys
from pathlib import Path

import pytest

import swarmlab.__main__ as cli_main
from conftest import DATA, run_cli
from swarmlab.run import checkpoints, validate
from swarmlab.core.errors import ConfigError

# the command line calls validate.preflight once the CLI is wired to it; until then the cases
# only preflight catches are expected to reach Hydra (strict: one that passes anyway fails)
WIRED = "preflight" in inspect.getsource(cli_main)
needs_preflight = pytest.mark.xfail(not WIRED, reason="needs validate.preflight called by the CLI", strict=True)

SEVEN = DATA / "networks" / "authors_mill_7node.json"


# ------------------------------------------------------------------------------------------ fixtures on disk
def _setup(tmp: Path, kind: str | None) -> None:
    if kind is None:
        return
    if kind == "file":
        (tmp / "file").write_text("a file where a directory should be")
    elif kind == "corrupt_db":
        (tmp / "bad.db").write_bytes(b"this is not a database" * 10)
    elif kind == "dir_db":
        (tmp / "dbdir").mkdir()
    elif kind == "finished":
        d = tmp / "done"
        d.mkdir()
        (d / "history.jsonl").write_text('{"epoch": 1}\n')
        (d / "summary.json").write_text("{}\n")
        (d / "checkpoint.npz").write_bytes(checkpoints.dumps({"epoch": 1, "optimizer": {}}))
    elif kind == "corrupt_ckpt":
        d = tmp / "run"
        d.mkdir()
        (d / "checkpoint.npz").write_bytes(b"not a checkpoint")
    elif kind == "empty_ckpt":
        d = tmp / "run"
        d.mkdir()
        (d / "checkpoint.npz").write_bytes(b"")
    elif kind == "list_ckpt":
        d = tmp / "run"
        d.mkdir()
        (d / "checkpoint.npz").write_bytes(checkpoints.dumps([1, 2, 3]))
    elif kind == "negative_ckpt":
        d = tmp / "run"
        d.mkdir()
        (d / "checkpoint.npz").write_bytes(checkpoints.dumps({"epoch": -3, "optimizer": {}}))
    elif kind == "pickle_ckpt":
        d = tmp / "run"
        d.mkdir()
        (d / "checkpoint.pkl").write_bytes(pickle.dumps({"epoch": 1, "optimizer": {}}))
    elif kind == "no_ckpt":
        (tmp / "run").mkdir()
    else:
        raise AssertionError(kind)


def _listing(tmp: Path) -> dict[str, bytes | None]:
    return {str(p.relative_to(tmp)): (p.read_bytes() if p.is_file() else None) for p in sorted(tmp.rglob("*"))}


def _one_line(code, err: str, needle: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, f"exit {code!r}, stderr: {err}"
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert needle in lines[0], lines[0]
    return lines[0]


def _call(main, argv, capsys):
    try:
        main(argv)
        code = 0
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


# ------------------------------------------------------------------------------------------ python -m swarmlab
# (argv, the field / file the line must name, fixture, caught only by preflight)
CLI = [
    # top level
    ("epochs=0", "epochs", None, False),
    ("patience=-1", "patience", None, False),
    ("objective=test", "objective", None, False),
    ("objective=best", "objective", None, False),
    # the spawn sets
    ("spawns.validate_top=0", "spawns.validate_top", None, False),
    ("spawns.validate_top=-1", "spawns.validate_top", None, False),
    ("spawns.race=maybe", "spawns.race", None, False),
    ("spawns.race=true", "spawns.race", None, False),  # no validation set to race on
    ("spawns.validate_min=nan", "spawns.validate_min", None, False),
    ("spawns.per_epoch=-2", "spawns.per_epoch", None, False),
    ("spawns.per_epoch=1001", "spawns.per_epoch", None, False),  # more than the pool holds
    ("spawns.per_epoch=4 spawns.train_pool=[0,1,2,3]", "spawns.per_epoch", None, False),  # the pool outside train
    ("spawns.train=[]", "spawns.train", None, False),
    ("spawns.train=[-1]", "spawns.train", None, False),
    ("spawns.train=[a]", "spawns.train", None, False),
    ("spawns.train=[1,1]", "spawns.train", None, False),
    ("spawns.train=5..2", "spawns.train", None, False),
    ("spawns.train=0...2", "spawns.train", None, False),
    ("spawns.validation=abc", "spawns.validation", None, False),
    ("spawns.test=0..2000000", "spawns.test", None, False),
    ("spawns.validation=0..3", "spawns.train and spawns.validation overlap", None, False),
    ("spawns.test=[0]", "spawns.train and spawns.test overlap", None, False),
    ("spawns.validation=100..200", "spawns.validation and spawns.test overlap", None, False),
    ("spawns.per_epoch=1 spawns.validation=1500..1501", "spawns.train_pool and spawns.validation overlap", None,
     False),
    ("+spawns.race_top=2", "spawns.race_top", None, False),
    # settings of an earlier version: refused, naming where they live now
    ("race_top=2", "(now spawns.validate_top", None, False),
    ("race_fixed=true", "(now spawns.validation", None, False),
    ("race_min=0.5", "(now spawns.validate_min)", None, False),
    ("race_spawns=2", "(now spawns.validation", None, False),
    ("spawns_per_epoch=2", "(now spawns.per_epoch)", None, False),
    ("eval_seeds=6", "(now spawns.test", None, False),
    ("world.spawn_seeds=[0,1]", "(now spawns.train)", None, False),
    ("epochs=-3", "epochs", None, False),
    ("epochs=abc", "epochs", None, False),
    ("epochs=1.5", "epochs", None, False),
    ("seed=-1", "seed", None, False),
    ("seed=abc", "seed", None, False),
    ("checkpoint_every=-1", "checkpoint_every", None, False),
    ("progress=maybe", "progress", None, False),
    ("figures=often", "figures", None, False),
    ("+foo=1", "foo", None, True),
    ("+world.foo=1", "world.foo", None, True),
    ("+sensor.fovv=1", "sensor.fovv", None, True),
    ("+optimizer.bogus=1", "optimizer.bogus", None, True),
    ("+dynamics.mass=2", "dynamics.mass", None, True),
    ("sensor.fovv=1", "fovv", None, False),
    ("world.nagents=3", "nagents", None, False),
    ("~world", "world", None, True),
    ("~optimizer", "optimizer", None, True),
    ("world.n_agents=", "world.n_agents", None, False),
    ("experiment=nope", "experiment", None, False),
    ("hydra/launcher=nope", "launcher", None, False),
    # component names
    ("controller=nope", "controller=nope", None, False),
    ("optimizer=nope", "optimizer=nope", None, False),
    ("fitness=nope", "fitness=nope", None, False),
    ("sensor=nope", "sensor=nope", None, False),
    ("world=nope", "world=nope", None, False),
    ("dynamics=nope", "dynamics=nope", None, False),
    ("evaluator=nope", "evaluator=nope", None, False),
    ("+reporter=nope", "reporter=nope", None, False),
    ("decoder=nope", "decoder=nope", None, False),
    ("encoder=nope", "encoder=nope", None, False),
    ("optimizer=eons", "optimizer=eons", None, False),
    ("controller=snn", "optimizer=cmaes", None, False),
    # world
    ("world.n_agents=0", "world.n_agents", None, False),
    ("world.n_agents=1", "world.n_agents", None, False),
    ("world.n_agents=-4", "world.n_agents", None, False),
    ("world.n_agents=many", "world.n_agents", None, False),
    ("world.n_agents=2.5", "world.n_agents", None, False),
    ("world.n_agents=500", "world.arena_size", None, True),
    ("world.arena_size=0", "world.arena_size", None, False),
    ("world.arena_size=-1", "world.arena_size", None, False),
    ("world.arena_size=inf", "world.arena_size", None, False),
    ("world.arena_size=nan", "world.arena_size", None, False),
    ("world.arena_size=-inf", "world.arena_size", None, False),
    ("world.arena_size=0.3", "world.arena_size", None, True),
    ("world.agent_radius=-0.1", "world.agent_radius", None, False),
    ("world.agent_radius=inf", "world.agent_radius", None, False),
    ("world.agent_radius=nan", "world.agent_radius", None, False),
    ("world.agent_radius=2", "world.agent_radius", None, False),
    ("world.ticks=0", "world.ticks", None, False),
    ("world.ticks=-5", "world.ticks", None, False),
    ("world.ticks=100", "fitness.window", None, True),
    ("world.ticks=2000000000", "world.ticks", None, True),
    ("world.collision_passes=-1", "world.collision_passes", None, False),
    ("world.spawn_max_tries=0", "world.spawn_max_tries", None, False),
    # dynamics
    ("dynamics.v_max=0", "dynamics.v_max", None, False),
    ("dynamics.v_max=-1", "dynamics.v_max", None, False),
    ("dynamics.v_max=inf", "dynamics.v_max", None, False),
    ("dynamics.v_max=nan", "dynamics.v_max", None, False),
    ("dynamics.w_max=0", "dynamics.w_max", None, False),
    ("dynamics.w_max=-2", "dynamics.w_max", None, False),
    ("dynamics.w_max=inf", "dynamics.w_max", None, False),
    ("dynamics.w_max=nan", "dynamics.w_max", None, False),
    ("dynamics.dt=0", "dynamics.dt", None, False),
    ("dynamics.dt=-0.1", "dynamics.dt", None, False),
    ("dynamics.dt=inf", "dynamics.dt", None, False),
    ("dynamics.dt=nan", "dynamics.dt", None, False),
    ("dynamics.dt=1e300", "dynamics.dt", None, False),
    ("dynamics.dt=1e98", "dynamics.dt", None, True),
    ("dynamics.dt=fast", "dynamics.dt", None, False),
    # sensor
    ("sensor.range=0", "sensor.range", None, False),
    ("sensor.range=-1", "sensor.range", None, False),
    ("sensor.range=inf", "sensor.range", None, False),
    ("sensor.range=nan", "sensor.range", None, False),
    ("sensor.fov=0", "sensor.fov", None, False),
    ("sensor.fov=7", "sensor.fov", None, False),
    ("sensor.fov=-1", "sensor.fov", None, False),
    ("sensor.fov=nan", "sensor.fov", None, False),
    ("sensor.fov=inf", "sensor.fov", None, False),
    ("sensor.mode=eyes", "sensor.mode", None, False),
    ("sensor.p_false_positive=-0.1", "sensor.p_false_positive", None, False),
    ("sensor.p_false_positive=1.5", "sensor.p_false_positive", None, False),
    ("sensor.p_false_positive=nan", "sensor.p_false_positive", None, False),
    ("sensor.p_false_negative=2", "sensor.p_false_negative", None, False),
    ("sensor.p_false_negative=nan", "sensor.p_false_negative", None, False),
    ("sensor.noise_seed=-1", "sensor.noise_seed", None, False),
    ("sensor.noise_seed=x", "sensor.noise_seed", None, False),
    # controllers, encoder, decoder
    ("controller.rounding=-0.1", "controller.rounding", None, False),
    ("controller.rounding=2", "controller.rounding", None, False),
    ("controller.rounding=nan", "controller.rounding", None, False),
    ("controller=snn optimizer=eons controller.pre=-1", "controller.pre", None, False),
    ("controller=snn optimizer=eons controller.pre=abc", "controller.pre", None, False),
    ("controller=snn optimizer=eons controller.pre=100000000", "controller.pre", None, False),
    ("controller=snn optimizer=eons encoder.cycles=0", "encoder.cycles", None, False),
    ("controller=snn optimizer=eons encoder.cycles=1000", "encoder.cycles", None, False),
    ("controller=snn optimizer=eons encoder.value=2", "encoder.value", None, False),
    ("controller=snn optimizer=eons encoder.value=nan", "encoder.value", None, False),
    ("controller=snn optimizer=eons decoder.cycles=0", "decoder.cycles", None, False),
    ("controller=snn optimizer=eons decoder.v_pair=[0,0]", "decoder.v_pair", None, False),
    ("controller=snn optimizer=eons decoder.v_pair=[0]", "decoder.v_pair", None, False),
    ("controller=snn optimizer=eons decoder.w_pair=[-1,2]", "decoder.w_pair", None, False),
    ("controller=snn optimizer=eons decoder.sign_v=0", "decoder.sign_v", None, False),
    ("controller=snn optimizer=eons decoder.sign_w=2", "decoder.sign_w", None, False),
    ("controller=snn optimizer=eons decoder.levels=1", "decoder.levels", None, False),
    # fitness
    ("fitness.window=0", "fitness.window", None, False),
    ("fitness.window=-1", "fitness.window", None, False),
    ("fitness.window=2000", "fitness.window", None, True),
    ("fitness.window=half", "fitness.window", None, False),
    # CMA-ES
    ("optimizer.x0=5", "optimizer.x0", None, False),
    ("optimizer.x0=-1", "optimizer.x0", None, False),
    ("optimizer.x0=nan", "optimizer.x0", None, False),
    ("optimizer.sigma0=0", "optimizer.sigma0", None, False),
    ("optimizer.sigma0=-1", "optimizer.sigma0", None, False),
    ("optimizer.sigma0=inf", "optimizer.sigma0", None, False),
    ("optimizer.sigma0=5", "optimizer.sigma0", None, False),
    ("optimizer.lower=-inf", "optimizer.lower", None, False),
    ("optimizer.upper=inf", "optimizer.upper", None, False),
    ("optimizer.upper=nan", "optimizer.upper", None, False),
    ("optimizer.lower=2", "optimizer.lower", None, False),
    ("optimizer.popsize=1", "optimizer.popsize", None, False),
    ("optimizer.popsize=0", "optimizer.popsize", None, False),
    ("optimizer.popsize=100000000", "optimizer.popsize", None, True),
    ("optimizer.popsize=2000000 spawns.train=0..9 spawns.test=[]", "optimizer.popsize", None, True),
    ("optimizer.popsize=200000 spawns.train=[0] spawns.per_epoch=9", "optimizer.popsize", None, True),
    # EONS
    ("controller=snn optimizer=eons optimizer.population_size=0", "optimizer.population_size", None, False),
    ("controller=snn optimizer=eons optimizer.population_size=100000000", "optimizer.population_size", None, True),
    ("controller=snn optimizer=eons optimizer.crossover_rate=2", "optimizer.crossover_rate", None, False),
    ("controller=snn optimizer=eons optimizer.mutation_rate=-1", "optimizer.mutation_rate", None, False),
    ("controller=snn optimizer=eons optimizer.merge_rate=0.5", "optimizer.merge_rate", None, False),
    ("controller=snn optimizer=eons optimizer.selection_type=roulette", "optimizer.selection_type", None, False),
    ("controller=snn optimizer=eons optimizer.crossover=blend", "optimizer.crossover", None, False),
    ("controller=snn optimizer=eons optimizer.num_best=1000", "optimizer.num_best", None, False),
    ("controller=snn optimizer=eons optimizer.penalty=[1]", "optimizer.penalty", None, False),
    ("controller=snn optimizer=eons optimizer.tournament_size_factor=nan", "optimizer.tournament_size_factor",
     None, False),
    ("controller=snn optimizer=eons optimizer.add_node_rate=-1", "optimizer.add_node_rate", None, False),
    ("controller=snn optimizer=eons optimizer.node_mutations={Foo:1}", "optimizer.node_mutations", None, False),
    # evaluators
    ("evaluator.threads=-1", "evaluator.threads", None, False),
    ("evaluator=joblib evaluator.n_jobs=0", "evaluator.n_jobs", None, False),
    ("evaluator=joblib evaluator.backend=nope", "evaluator.backend", None, False),
    ("evaluator=joblib evaluator.threads_per_job=0", "evaluator.threads_per_job", None, False),
    # tracking store
    ("reporter.mlflow.timeout_seconds=-1", "reporter.mlflow.timeout_seconds", None, False),
    ("reporter.mlflow.timeout_seconds=0", "reporter.mlflow.timeout_seconds", None, False),
    ("reporter.mlflow.lock_seconds=nan", "reporter.mlflow.lock_seconds", None, False),
    ("reporter.mlflow.experiment_name=", "reporter.mlflow.experiment_name", None, False),
    ("reporter.mlflow.tracking_uri=bogus://x", "reporter.mlflow.tracking_uri", None, True),
    ("reporter.mlflow.tracking_uri=sqlite://nothree", "reporter.mlflow.tracking_uri", None, True),
    ("reporter.mlflow.tracking_uri=http://127.0.0.1:9", "reporter.mlflow.tracking_uri", None, True),
    ("reporter.mlflow.tracking_uri=sqlite:///{tmp}/bad.db", "bad.db", "corrupt_db", True),
    ("reporter.mlflow.tracking_uri=sqlite:///{tmp}/dbdir", "dbdir", "dir_db", True),
    ("reporter.mlflow.tracking_uri=sqlite:///{tmp}/file/sub/mlflow.db", "reporter.mlflow.tracking_uri", "file", True),
    ("reporter.mlflow.artifact_location={tmp}/file/art", "reporter.mlflow.artifact_location", "file", True),
    # output and run directories, resume
    ("hydra.run.dir={tmp}/file/run", "hydra.run.dir", "file", False),
    ("hydra.run.dir={tmp}/done", "hydra.run.dir", "finished", True),
    ("resume={tmp}/nowhere", "resume", None, True),
    ("resume={tmp}/run", "resume", "no_ckpt", True),
    ("resume={tmp}/run", "resume", "corrupt_ckpt", True),
    ("resume={tmp}/run/checkpoint.npz", "resume", "empty_ckpt", True),
    ("resume={tmp}/run", "resume", "pickle_ckpt", True),
    ("resume={tmp}/run/checkpoint.pkl", "resume", "pickle_ckpt", True),
    ("resume={tmp}/run", "resume", "list_ckpt", True),
    ("resume={tmp}/run", "resume", "negative_ckpt", True),
    ("resume={tmp}/done", "resume", "finished", True),
]


def _argv(template: str, tmp: Path) -> list[str]:
    return [a.replace("{tmp}", str(tmp)) for a in shlex.split(template)]


# refusals that do not yet name their field (strict: a fixed one fails until it moves out of here)
KNOWN: dict[str, str] = {}  # argv -> why it still fails (an xfail that flags when it is fixed)


def _known(argv):
    return [pytest.mark.xfail(reason=KNOWN[argv], strict=True)] if argv in KNOWN else []


def _cli_params():
    seen = set()
    for argv, needle, fixture, later in CLI:
        key = (argv, fixture)
        assert key not in seen, key
        seen.add(key)
        marks = ([needs_preflight] if later else []) + _known(argv)
        yield pytest.param(argv, needle, fixture, id=f"{argv}|{fixture or ''}", marks=marks)


@pytest.fixture
def stub_hydra(monkeypatch):
    """Replace Hydra's app: reaching it means the input was not refused before Hydra ran."""
    import hydra

    reached = []
    monkeypatch.setattr(hydra, "main", lambda **kw: (lambda task: (lambda: reached.append(True))))
    monkeypatch.setattr(sys, "argv", [sys.argv[0]])
    return reached


@pytest.mark.parametrize("argv,needle,fixture", list(_cli_params()))
def test_command_line(argv, needle, fixture, tmp_path, monkeypatch, capsys, stub_hydra):
    monkeypatch.chdir(tmp_path)
    _setup(tmp_path, fixture)
    before = _listing(tmp_path)
    code, err = _call(cli_main.main, _argv(argv, tmp_path), capsys)
    assert not stub_hydra, f"reached Hydra: {argv!r} was not refused before it ran"
    line = _one_line(code, err, needle)
    assert line.startswith("swarmlab: error: ")
    assert _listing(tmp_path) == before, "something was written"


def _compose(overrides):
    from hydra import compose, initialize_config_dir

    from swarmlab.core.paths import conf_dir

    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        return compose("config", overrides=overrides, return_hydra_config=True)


@pytest.mark.parametrize("argv,needle,fixture", [pytest.param(*c[:3], id=f"{c[0]}|{c[2] or ''}", marks=_known(c[0]))
                                                 for c in CLI])
def test_preflight_directly(argv, needle, fixture, tmp_path, monkeypatch):
    """The same corpus against `validate.preflight` on each composed config (what the CLI calls per job)."""
    from swarmlab.__main__ import check_choices

    monkeypatch.chdir(tmp_path)
    _setup(tmp_path, fixture)
    before = _listing(tmp_path)
    args = _argv(argv, tmp_path)
    with pytest.raises(Exception) as info:
        check_choices(args)
        cfg = _compose(args)
        validate.preflight(cfg)
    if info.type is ConfigError:  # preflight's own refusals: one line naming the field
        msg = str(info.value)
        assert "\n" not in msg and needle.split("=")[0] in msg, msg
    else:  # Hydra's grammar / type errors at composition (the CLI turns them into one line, above)
        assert "Composition" in info.type.__name__ or "Config" in info.type.__name__ or "Missing" in info.type.__name__
    assert _listing(tmp_path) == before


# ------------------------------------------------------------------------------------------ swarmlab.tools.evaluate
def _write(tmp: Path, name: str, data) -> Path:
    p = tmp / name
    p.write_text(data if isinstance(data, str) else json.dumps(data))
    return p


def _network(**changes):
    d = json.loads(SEVEN.read_text())
    for k, f in changes.items():
        f(d)
    return d


def _set(path, value):
    def f(d):
        obj = d
        for p in path[:-1]:
            obj = obj[p]
        obj[path[-1]] = value
    return f


def _symbolic(genome):
    return {"controller": "symbolic", "genome": genome}


EVAL_FILES = {
    # symbolic genomes
    "genes_above_one": (_symbolic([2.0, 0.5, 0.5, 0.5]), "genome[0]"),
    "genes_below_zero": (_symbolic([0.5, -0.1, 0.5, 0.5]), "genome[1]"),
    "genes_nan": ('{"controller": "symbolic", "genome": [0.5, NaN, 0.5, 0.5]}', "genome[1]"),
    "genes_infinity": ('{"controller": "symbolic", "genome": [0.5, 0.5, Infinity, 0.5]}', "genome[2]"),
    "genes_bool": (_symbolic([True, 0.5, 0.5, 0.5]), "genome[0]"),
    "genes_string": (_symbolic(["0.5", 0.5, 0.5, 0.5]), "genome[0]"),
    "genes_null": (_symbolic([None, 0.5, 0.5, 0.5]), "genome[0]"),
    "genes_three": (_symbolic([0.5, 0.5, 0.5]), "genes_three.json"),
    "genes_five": (_symbolic([0.5] * 5), "genes_five.json"),
    "genes_not_list": (_symbolic(0.5), "genes_not_list.json"),
    "no_genome_key": ({"controller": "symbolic"}, "no_genome_key.json"),
    "json_list": ([0.5, 0.5, 0.5, 0.5], "json_list.json"),
    "json_number": ("3", "json_number.json"),
    "not_json": ("{not json", "not_json.json"),
    "empty_file": ("", "empty_file.json"),
    "binary": ("\x00\x01\x02", "binary.json"),
    # networks
    "edge_to_unknown_node": (_network(e=lambda d: d["Edges"][0].__setitem__("to", 99)), "99"),
    "threshold_above_range": (_network(e=lambda d: d["Nodes"][0]["values"].__setitem__(0, 5000.0)), "Threshold"),
    "threshold_nan": (None, "Threshold"),
    "weight_below_range": (_network(e=lambda d: d["Edges"][0]["values"].__setitem__(0, -9999.0)), "Weight"),
    "delay_above_range": (_network(e=lambda d: d["Edges"][0]["values"].__setitem__(1, 100000.0)), "Delay"),
    "property_range_huge": (_network(e=lambda d: [p.__setitem__("max_value", 1e9) for p in
                                                  d["Properties"]["node_properties"] if p["name"] == "Threshold"]),
                            "Threshold"),
    "processor_range_huge": (_network(e=_set(["Associated_Data", "processor", "Max_Threshold"], 100000)),
                             "Associated_Data.processor"),
    "processor_not_integer": (_network(e=_set(["Associated_Data", "processor", "Max_Weight"], "big")),
                              "Associated_Data.processor"),
    "missing_nodes": (_network(e=lambda d: d.pop("Nodes")), "missing_nodes.json"),  # then it is no network
    "nodes_not_list": (_network(e=_set(["Nodes"], {})), "Nodes"),
    "duplicate_node": (_network(e=lambda d: d["Nodes"].append(dict(d["Nodes"][0]))), "duplicate node"),
    "input_not_node": (_network(e=lambda d: d["Inputs"].__setitem__(0, 77)), "Inputs"),
    "three_inputs": (_network(e=lambda d: d["Inputs"].append(d["Outputs"][0])), "inputs"),
    "node_value_bool": (_network(e=lambda d: d["Nodes"][0]["values"].__setitem__(0, True)), "Threshold"),
    "properties_missing": (_network(e=lambda d: d.pop("Properties")), "Properties"),
}


def _eval_file(tmp: Path, name: str) -> Path:
    data, _ = EVAL_FILES[name]
    if name == "threshold_nan":
        text = SEVEN.read_text()
        d = json.loads(text)
        d["Nodes"][0]["values"][0] = float("nan")
        return _write(tmp, f"{name}.json", json.dumps(d))
    return _write(tmp, f"{name}.json", data)


EVAL_ARGS = [
    ([], "genome"),
    (["spawns=1..3"], "genome"),
    (["genome={tmp}/nope.json"], "nope.json"),
    (["genome={tmp}"], "genome"),
    (["genome=no_such_network"], "no_such_network"),
    (["genome={seven}", "spawns=abc"], "spawns"),
    (["genome={seven}", "spawns=5..2"], "spawns"),
    (["genome={seven}", "spawns=-1..3"], "spawns"),
    (["genome={seven}", "spawns=1..x"], "spawns"),
    (["genome={seven}", "spawns=[]"], "spawns"),
    (["genome={seven}", "spawns=[1,a]"], "spawns"),
    (["genome={seven}", "spawns=[-1]"], "spawns"),
    (["genome={seven}", "spawns=[2,2]"], "spawns"),
    (["genome={seven}", "spawns=0..200000"], "spawns"),
    (["genome={seven}", "spawns="], "spawns"),
    (["genome={seven}", "spawns=validation"], "spawns.validation"),  # the default config has none
    (["genome={seven}", "spawns=test", "spawns.test=[]"], "spawns.test"),
    (["genome={seven}", "seeds=3"], "seeds"),  # a key of an earlier version: not a setting
    (["genome={seven}", "first_seed=0"], "first_seed"),
    (["genome={seven}", "stray"], "stray"),
    (["genome={seven}", "controller=nope"], "controller"),
    (["genome={seven}", "world.n_agents=0"], "world.n_agents"),
    (["genome={seven}", "world.nagents=3"], "nagents"),
    (["genome={seven}", "dynamics.dt=nan"], "dynamics.dt"),
    (["genome={seven}", "controller.pre=-1"], "controller.pre"),
    (["genome={seven}", "decoder.v_pair=[0,9]"], "outputs"),
]


@pytest.mark.parametrize("name", sorted(EVAL_FILES))
def test_evaluate_genome_files(name, tmp_path, capsys):
    from swarmlab.tools import evaluate

    path = _eval_file(tmp_path, name)
    before = _listing(tmp_path)
    code, err = _call(evaluate.main, [f"genome={path}", "spawns=1..2", "world.ticks=60", "fitness.window=30"], capsys)
    line = _one_line(code, err, EVAL_FILES[name][1])
    assert path.name in line or str(path) in line, line
    assert _listing(tmp_path) == before, "something was written"


@pytest.mark.parametrize("args,needle", EVAL_ARGS, ids=lambda x: " ".join(x) if isinstance(x, list) else x)
def test_evaluate_arguments(args, needle, tmp_path, capsys, monkeypatch):
    from swarmlab.tools import evaluate

    monkeypatch.chdir(tmp_path)
    before = _listing(tmp_path)
    argv = [a.replace("{tmp}", str(tmp_path)).replace("{seven}", str(SEVEN)) for a in args]
    code, err = _call(evaluate.main, argv, capsys)
    _one_line(code, err, needle)
    assert _listing(tmp_path) == before


# ------------------------------------------------------------------------------------------ swarmlab.tools.plots
def _run_dir(tmp: Path, history: str | bytes | None, config: str | None = None, genome: str | None = None) -> Path:
    d = tmp / "run"
    d.mkdir()
    if history is not None:
        (d / "history.jsonl").write_bytes(history if isinstance(history, bytes) else history.encode())
    if config is not None:
        (d / ".hydra").mkdir()
        (d / ".hydra" / "config.yaml").write_text(config)
    if genome is not None:
        (d / "best_genome.json").write_text(genome)
    return d


GOOD = json.dumps({"epoch": 1, "train/best": 0.5, "train/mean": 0.4, "train/min": 0.1, "train/max": 0.5,
                   "train/best_so_far": 0.5, "train/fitness": [0.1, 0.5]}) + "\n"
PLOTS = {
    "no_history": (None, None, None, "history.jsonl"),
    "not_json": ("{broken\n", None, None, "history.jsonl"),
    "partial_line": (GOOD + '{"epoch": 2, "be', None, None, "line 2"),
    "empty": ("", None, None, "history.jsonl"),
    "list_line": ("[1, 2]\n", None, None, "line 1"),
    "missing_best": ('{"epoch": 1, "train/mean": 0.4, "train/best_so_far": 0.5}\n', None, None, "train/best"),
    "nan_best": (GOOD.replace('"train/best": 0.5', '"train/best": NaN'), None, None, "train/best"),
    "string_mean": (GOOD.replace('"train/mean": 0.4', '"train/mean": "x"'), None, None, "train/mean"),
    "fitness_not_list": (GOOD.replace('"train/fitness": [0.1, 0.5]', '"train/fitness": 3'), None, None,
                         "train/fitness"),
    "old_keys": (json.dumps({"epoch": 1, "best": 0.5, "mean": 0.4, "best_so_far": 0.5, "fitness": [0.5]}) + "\n",
                 None, None, "train/best"),
    "binary": (b"\xff\xfe\x00garbage", None, None, "history.jsonl"),
    "sizes_on_some_lines": (GOOD.replace('"epoch": 1,', '"epoch": 1, "best_neurons": 6, "best_synapses": 3,')
                            + GOOD.replace('"epoch": 1', '"epoch": 2'), None, None, "best_neurons"),
    "config_not_yaml": (GOOD, "a: [unclosed\n", None, "config.yaml"),
    "config_not_mapping": (GOOD, "- 1\n- 2\n", None, "config.yaml"),
    "genome_not_json": (GOOD, None, "{nope", "best_genome.json"),
}


@pytest.mark.parametrize("name", sorted(PLOTS))
def test_plots_on_corrupt_run_directories(name, tmp_path, capsys):
    from swarmlab.tools import plots

    history, config, genome, needle = PLOTS[name]
    d = _run_dir(tmp_path, history, config, genome)
    if genome is not None and config is None:  # a genome only matters with the run's config beside it
        from omegaconf import OmegaConf

        from swarmlab.core.assembly import compose

        (d / ".hydra").mkdir()
        OmegaConf.save(compose(["world.ticks=60", "fitness.window=30"]), d / ".hydra" / "config.yaml")
    before = _listing(tmp_path)
    code, err = _call(plots.main, [str(d)], capsys)
    _one_line(code, err, needle)
    assert _listing(tmp_path) == before, "something was written"


@pytest.mark.parametrize("argv", [[], ["a", "b"], ["--help-me"]], ids=["none", "two", "flag"])
def test_plots_usage(argv, capsys):
    from swarmlab.tools import plots

    code, err = _call(plots.main, argv, capsys)
    _one_line(code, err, "RUN_DIR")


# ------------------------------------------------------------------------------------------ real processes
PLUGINS = {
    "missing_folder": (None, "$SWARMLAB_PLUGINS"),
    "syntax_error": ("def broken(:\n", "bad_plugin.py"),
    "raises_on_import": ("raise RuntimeError('boom')\n", "bad_plugin.py"),
    "taken_name": ("from dataclasses import dataclass\nfrom swarmlab.core.registry import fitnesses\n"
                   "@dataclass\nclass C:\n    name: str = 'circliness'\n"
                   "@fitnesses.register('circliness', C)\nclass F:\n    kernel_module = __name__\n"
                   "    n_features = 1\n", "circliness"),
    "missing_kernel": ("from dataclasses import dataclass\nfrom swarmlab.core.registry import fitnesses\n"
                       "@dataclass\nclass C:\n    name: str = 'nokernel'\n"
                       "@fitnesses.register('nokernel', C)\nclass F:\n    kernel_module = __name__\n"
                       "    n_features = 1\n    def reduce(self, s):\n        return s\n", "tick"),
}


@pytest.mark.parametrize("name", sorted(PLUGINS))
def test_bad_plugins_in_a_real_process(name, tmp_path):
    source, needle = PLUGINS[name]
    plugins = tmp_path / "myplugins"
    if source is not None:
        plugins.mkdir()
        (plugins / "bad_plugin.py").write_text(source)
    before = _listing(tmp_path)
    r = run_cli(["epochs=1", "~reporter.mlflow"], cwd=tmp_path, env={"SWARMLAB_PLUGINS": str(plugins)}, timeout=120)
    _one_line(r.returncode, r.stderr, needle)
    assert {k for k in _listing(tmp_path) if "__pycache__" not in k} == set(before)


def test_a_handful_of_command_lines_in_real_processes(tmp_path):
    """The in-process harness above agrees with real processes (exit code, one line, nothing written)."""
    (tmp_path / "file").write_text("x")
    cases = [(["world.n_agents=0"], "world.n_agents"), (["controller=nope"], "controller=nope"),
             (["sensor.fovv=1"], "fovv"), ([f"hydra.run.dir={tmp_path / 'file' / 'run'}"], "hydra.run.dir")]
    if WIRED:
        cases += [(["optimizer.popsize=100000000"], "optimizer.popsize"), (["+sensor.fovv=1"], "sensor.fovv")]
    for args, needle in cases:
        r = run_cli(args, cwd=tmp_path, timeout=120)
        _one_line(r.returncode, r.stderr, needle)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_corpus_size():
    n = len(CLI) + len(EVAL_FILES) + len(EVAL_ARGS) + len(PLOTS) + 3 + len(PLUGINS)
    assert n >= 150, n
