"""Every YAML under conf/ states only what differs from its schema (issue 12), so each default
lives in one place: the dataclass field in srbm/config.py, srbm/env/schema.py, srbm/rl/schema.py,
srbm/fullbody/config.py or a maneuver's / constraint term's settings. And the docs' table of the
training defaults (docs/experiment.md, "The training") still says what the composed config holds.
"""

from __future__ import annotations

import dataclasses
import re
import types
import typing
from pathlib import Path

import pytest
import yaml
from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from srbm.config import register_configs
from srbm.env.schema import CommandConfig, EnvConfig, SimConfig

REPO = Path(__file__).resolve().parents[1]
CONF = REPO / "conf"
YAMLS = sorted(CONF.rglob("*.yaml"))

# YAMLs that are typed without a `/schema/...` entry of their own: the group's package is a typed
# field of another schema (conf/env/sim/<name>.yaml is merged into env.sim, an EnvConfig.sim;
# conf/env/command/<name>.yaml into env.command).
TYPED_BY_PACKAGE = {"env/sim": SimConfig, "env/command": CommandConfig}
assert typing.get_type_hints(EnvConfig)["sim"] is SimConfig
assert typing.get_type_hints(EnvConfig)["command"] is CommandConfig
# ... unless its `# @package` header puts it elsewhere (conf/env/sim/jiminy.yaml: the whole env)
TYPED_BY_HEADER = {"env": EnvConfig}

# Keys Hydra reads from the primary config itself, not from the schema.
HYDRA_KEYS = {"config.yaml": {"defaults", "hydra"}}

# Keys kept although they equal the schema default, each with its reason.
EXCEPTIONS: dict[tuple[str, str], str] = {}   # (file, key) -> why a default must be restated there


# ---------------------------------------------------------------------- schema lookup
def _schema_entries(doc: dict) -> list[tuple[str, str]]:
    """``(schema config path, target)`` for each ``/schema/<group>/<name>@<target>`` default."""
    out = []
    for entry in doc.get("defaults") or []:
        if isinstance(entry, str) and entry.startswith("/schema/"):
            path, _, target = entry[1:].partition("@")
            out.append((path, target or "_here_"))
    return out


def _schema_class(path: str) -> type:
    register_configs()
    node = ConfigStore.instance().load(f"{path}.yaml").node
    cls = OmegaConf.get_type(node)
    assert dataclasses.is_dataclass(cls), f"{path}: not a dataclass schema"
    return cls


def _unwrap_optional(hint):
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        return args[0] if len(args) == 1 else hint
    return hint


def _struct_of(hint):
    """The dataclass a field holds (also through Optional), else None."""
    hint = _unwrap_optional(hint)
    return hint if dataclasses.is_dataclass(hint) else None


def _dict_value_struct(hint):
    """The dataclass of the values of a ``dict[str, <dataclass>]`` field, else None."""
    hint = _unwrap_optional(hint)
    if typing.get_origin(hint) is dict:
        args = typing.get_args(hint)
        return args[1] if len(args) == 2 and dataclasses.is_dataclass(args[1]) else None
    return None


def _defaults(cls) -> dict:
    """The schema's defaults as plain data, MISSING left missing (as '???', equal to no value)."""
    return OmegaConf.to_container(OmegaConf.structured(cls), throw_on_missing=False)


def _same(value, default) -> bool:
    """``value`` restates ``default``: equal, a MISSING ('???') never, and true is not 1."""
    if default == "???" or isinstance(value, bool) != isinstance(default, bool):
        return False
    return value == default


def restated(cls, data: dict, prefix: str = "") -> list[str]:
    """Dotted keys of ``data`` whose value equals ``cls``'s default. A nested schema (a dataclass
    field, or the values of a ``dict[str, <dataclass>]`` field such as reward terms) is walked
    leaf by leaf; a free-form field (``params``, ``ipopt``, lists) is compared as a whole."""
    hints = typing.get_type_hints(cls)
    defaults = _defaults(cls)
    found = []
    for key, value in data.items():
        if key not in hints:      # an unknown key is Hydra's to reject while composing
            continue
        path = f"{prefix}{key}"
        sub, per_entry = _struct_of(hints[key]), _dict_value_struct(hints[key])
        if sub is not None and isinstance(value, dict):
            found += restated(sub, value, f"{path}.")
        elif per_entry is not None and isinstance(value, dict) and value:
            for name, entry in value.items():
                if isinstance(entry, dict):
                    found += restated(per_entry, entry, f"{path}.{name}.")
        elif _same(value, defaults[key]):
            found.append(path)
    return found


def _targets(rel: str, doc: dict) -> list[tuple[type, dict, str]]:
    """``(schema class, the part of the YAML it types, its label)`` for one YAML."""
    body = {k: v for k, v in doc.items() if k not in HYDRA_KEYS.get(rel, {"defaults"})}
    group = str(Path(rel).parent)
    header = re.match(r"#\s*@package\s+(\S+)", (CONF / rel).read_text())
    if group in TYPED_BY_PACKAGE and header and header.group(1) in TYPED_BY_HEADER:
        return [(TYPED_BY_HEADER[header.group(1)], body, "")]
    if group in TYPED_BY_PACKAGE:
        return [(TYPED_BY_PACKAGE[group], body, "")]
    out = []
    for path, target in _schema_entries(doc):
        part = body if target == "_here_" else body.get(target) or {}
        out.append((_schema_class(path), part, "" if target == "_here_" else f"{target}."))
    return out


def _rel(path: Path) -> str:
    return path.relative_to(CONF).as_posix()


def _parents(rel: str, doc: dict) -> list[str]:
    """Sibling options a YAML extends (``defaults: [ipopt, _self_]`` in conf/solver/ipopt_fast.yaml)."""
    group = Path(rel).parent
    return [(group / f"{e}.yaml").as_posix() for e in doc.get("defaults") or []
            if isinstance(e, str) and not e.startswith("/") and e != "_self_"]


def _composed_body(rel: str) -> dict:
    """A YAML's own keys over its sibling parents' (what it extends), without ``defaults``."""
    doc = yaml.safe_load((CONF / rel).read_text()) or {}
    merged = OmegaConf.create({})
    for parent in _parents(rel, doc):
        merged = OmegaConf.merge(merged, _composed_body(parent))
    body = {k: v for k, v in doc.items() if k != "defaults"}
    return OmegaConf.to_container(OmegaConf.merge(merged, body))


def restated_over(parent: dict, data: dict, prefix: str = "") -> list[str]:
    """Dotted keys of ``data`` whose value equals what the parent YAML already gives."""
    found = []
    for key, value in data.items():
        if key not in parent:
            continue
        if isinstance(value, dict) and isinstance(parent[key], dict):
            found += restated_over(parent[key], value, f"{prefix}{key}.")
        elif _same(value, parent[key]):
            found.append(f"{prefix}{key}")
    return found


# ---------------------------------------------------------------------- tests
def test_every_yaml_is_typed_by_a_schema():
    """No YAML escapes the check: each extends a schema or sits in a typed package."""
    untyped = [_rel(p) for p in YAMLS if not _targets(_rel(p), yaml.safe_load(p.read_text()) or {})
               and not _parents(_rel(p), yaml.safe_load(p.read_text()) or {})]
    assert not untyped, f"YAMLs with no schema: {untyped}"


@pytest.mark.parametrize("path", YAMLS, ids=_rel)
def test_yaml_states_only_what_differs_from_its_schema(path):
    rel = _rel(path)
    doc = yaml.safe_load(path.read_text()) or {}
    same = []
    for cls, part, label in _targets(rel, doc):
        same += [f"{label}{key}" for key in restated(cls, part)]
    for parent in _parents(rel, doc):      # a sibling it extends: nothing that one already says
        same += restated_over(_composed_body(parent), {k: v for k, v in doc.items() if k != "defaults"})
    same = [key for key in same if (rel, key) not in EXCEPTIONS]
    assert not same, (f"conf/{rel}: {', '.join(same)} restate(s) the schema default; delete them "
                      "(move a comment onto the schema's field)")


def test_restated_finds_a_default_and_passes_a_difference():
    """The checker itself: a default is caught at every depth, a difference and a MISSING are not."""
    from srbm.env.schema import RewardConfig
    from srbm.rl.schema import TrainConfig

    data = {"name": "ppo", "total_frames": 1, "loss": {"gamma": 0.95, "lmbda": 0.9},
            "compare": {"stable": {"fraction": 0.98}, "seeds": [0], "baseline": "reference"}}
    assert restated(TrainConfig, data) == ["name", "loss.gamma", "compare.stable.fraction", "compare.seeds"]
    reward = {"name": "x", "normalize": False,
              "terms": {"a": {"func": "clock", "weight": 0.0, "params": {}}, "b": {"func": "clock", "weight": 1.0}}}
    assert restated(RewardConfig, reward) == ["terms.a.weight", "terms.a.params"]
    assert restated(EnvConfig, {"pd": {"kp": [1.0]}, "sim": {"solver": "PGS", "timestep": 0.001}}) == ["sim.solver"]


def test_exceptions_are_still_needed():
    """An exception whose key is gone from its YAML (or no longer equals the default) is stale."""
    for (rel, key), why in EXCEPTIONS.items():
        doc = yaml.safe_load((CONF / rel).read_text()) or {}
        same = [k for cls, part, label in _targets(rel, doc) for k in (f"{label}{x}" for x in restated(cls, part))]
        assert key in same, f"conf/{rel}: exception {key!r} ({why}) is stale; remove it from EXCEPTIONS"


# ---------------------------------------------------------------------- the docs' table
def _training_table() -> dict[str, str]:
    text = (REPO / "docs/experiment.md").read_text()
    section = text.split("## The training", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and len(cells) >= 2 and not set(cells[0]) <= {"-", " "}:
            rows[cells[0]] = cells[1]
    return rows


def _number(text: str) -> float:
    return float(text.replace(" ", "").replace("\u202f", ""))


def test_docs_training_table_matches_the_composed_config(compose):
    rows = _training_table()
    t = compose("task=train").train
    assert _number(rows["γ"]) == t.loss.gamma
    assert _number(rows["GAE λ"]) == t.loss.lmbda
    assert _number(rows["Adam ε"]) == t.optim.eps
    actor_lr, critic_lr = (_number(x) for x in rows["actor / critic learning rate"].split("/"))
    assert (actor_lr, critic_lr) == (t.optim.actor_lr, t.optim.critic_lr)
    assert _number(rows["gradient clipping"]) == t.optim.max_grad_norm
    assert _number(rows["batch size"]) == t.sgd.batch_size
    assert _number(rows["epochs"]) == t.sgd.epochs
    assert _number(rows["sample size"]) == t.frames_per_iteration
    layers, units = (int(x) for x in re.search(r"(\d+) layers × (\d+)", rows["policy"]).groups())
    assert rows["policy"].startswith("LSTM") and t.model.actor.kind == "lstm"
    assert (layers, units) == (t.model.actor.num_layers, t.model.actor.hidden_size)
    robots = int(re.search(r"worker process per core \(\d+ here\) × (\d+) robots", rows["collector"]).group(1))
    assert t.collector.workers is None and robots == t.collector.envs_per_worker
