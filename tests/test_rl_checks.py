"""The RL settings are checked before anything runs (issue 25): every field of the train schema
has a rule or a stated reason why any value means something (a parity test, so a new field
cannot be forgotten), bad values are one-line config errors within seconds, whichever RL command
reads them, and a command with nothing to do is an error, not a success."""

from __future__ import annotations

import dataclasses
import signal
import time
import typing

import numpy as np
import pytest

from conftest import cassie_xml, run_cli
from srbm.app import execute
from srbm.checks import TRAIN, TRAIN_ANY_VALUE, TRAIN_REGISTRIES
from srbm.rl.schema import TrainConfig


def leaf_fields(cls, prefix: str = "") -> list[str]:
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        kind = hints[f.name]
        if dataclasses.is_dataclass(kind):
            out += leaf_fields(kind, f"{prefix}{f.name}.")
        else:
            out.append(prefix + f.name)
    return out


def test_every_train_field_has_a_rule_or_a_reason():
    covered = set(TRAIN) | set(TRAIN_ANY_VALUE) | {field for field, _, _ in TRAIN_REGISTRIES}
    fields = leaf_fields(TrainConfig)
    assert len(fields) > 40
    missing = [f for f in fields if f not in covered]
    assert missing == [], f"train fields without a rule in srbm/checks.py (TRAIN) or a reason (TRAIN_ANY_VALUE): {missing}"
    stale = sorted(covered - set(fields))
    assert stale == [], f"rules for fields the schema no longer has: {stale}"


@pytest.mark.parametrize("override, words", [
    ("train.sgd.epochs=0", "train.sgd.epochs=0"),
    ("train.model.std=-0.1", "train.model.std=-0.1"),
])
def test_the_issues_two_commands_exit_2_in_one_line_within_seconds(tmp_path, override, words):
    start = time.perf_counter()
    proc = run_cli("task=train", override, f"robot.mjcf={cassie_xml()}", f"hydra.run.dir={tmp_path}", timeout=60)
    took = time.perf_counter() - start
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and words in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr and took < 10, took     # the issue: within 10 s


class TimeLimit(Exception):
    pass


def _alarm(signum, frame):
    raise TimeLimit


TINY_TRAIN = ["train.total_frames=32", "train.frames_per_iteration=32", "train.collector.kind=single",
              "train.collector.workers=1", "train.collector.envs_per_worker=2", "train.sgd.seq_len=16",
              "train.eval.every=-1", "train.eval.steps=5", "train.eval.episodes=1", "train.eval.speeds=[1.0]",
              "train.eval.record=false", "env.episode_steps=5", "train.rerun=false", "train.progress=false"]
FUZZ_VALUES = ["0", "-1", "nan", "-0.1", "[]", "[nan]", "1.5", "abc", "null"]


def test_fuzz_rl_fields_are_refused_in_seconds_or_run_tiny(tmp_path, compose, capsys, tiny_rl_library, monkeypatch):
    """Random train fields x bad values on task=train, rollout, eval and publish: a one-line error
    within 20 s, Hydra's refusal, or (a value that means something) a tiny run that succeeds."""
    monkeypatch.chdir(tmp_path)
    rng = np.random.default_rng(25)
    fields = [f for f in TRAIN]
    tasks = {"train": TINY_TRAIN, "rollout": ["env.episode_steps=3"], "eval": [*TINY_TRAIN, "checkpoint=missing.pt"],
             "publish": ["checkpoint=missing.pt", "out=published.pt"]}
    outcomes = {}
    previous = signal.signal(signal.SIGALRM, _alarm)
    try:
        for case in range(30):
            field = fields[rng.integers(len(fields))]
            value = FUZZ_VALUES[rng.integers(len(FUZZ_VALUES))]
            task = list(tasks)[rng.integers(len(tasks))]
            overrides = [f"task={task}", *(o for o in tasks[task] if o.split("=")[0] != f"train.{field}"),
                         f"train.{field}={value}", f"reference.dir={tiny_rl_library}", f"robot.mjcf={cassie_xml()}"]
            try:
                cfg = compose(*overrides)
            except Exception as exc:   # Hydra refuses the value's type while composing
                assert "Traceback" not in str(exc)
                outcomes[f"{task} {field}={value}"] = "hydra"
                continue
            signal.alarm(60)
            start = time.perf_counter()
            try:
                code, _ = execute(cfg, tmp_path / f"job{case}")
            except TimeLimit:
                pytest.fail(f"{overrides}: neither refused nor finished within 60 s")
            finally:
                signal.alarm(0)
            took = time.perf_counter() - start
            err = capsys.readouterr().err
            assert code in (0, 2, 5), (overrides, code, err)
            if code != 0:
                lines = [line for line in err.splitlines() if line.startswith("srbm: ") and "error" in line]
                assert len(lines) == 1 and "Traceback" not in err, (overrides, err)
                assert took < 20, (overrides, took)
            outcomes[f"{task} {field}={value}"] = code
    finally:
        signal.signal(signal.SIGALRM, previous)
    assert 2 in outcomes.values(), outcomes


@pytest.mark.parametrize("override", ["train.compare.seeds=[]", "train.compare.baseline=nope",
                                      "train.compare.stable.fraction=0", "train.compare.stable.consecutive=0",
                                      "train.eval.speeds=[]", "train.eval.episodes=0"])
def test_a_compare_with_nothing_to_do_is_a_config_error(tmp_path, compose, capsys, tiny_rl_library, override):
    cfg = compose("task=compare", override, f"reference.dir={tiny_rl_library}", f"robot.mjcf={cassie_xml()}")
    code, _ = execute(cfg, tmp_path / "job")
    err = capsys.readouterr().err
    assert code == 2 and override.split("=")[0] in err and len(err.strip().splitlines()) == 1, err


def test_an_empty_library_value_list_is_a_config_error(tmp_path):
    proc = run_cli("library=run_speeds", "library.values=[]", f"library.dir={tmp_path / 'lib'}",
                   f"hydra.run.dir={tmp_path / 'job'}", "output.recording=false", timeout=60)
    assert proc.returncode == 2 and "library.values" in proc.stderr, proc.stderr
    assert not (tmp_path / "lib" / "index.json").exists()


@pytest.fixture(scope="module")
def tiny_rl_library(tmp_path_factory):
    root = tmp_path_factory.mktemp("rl_checks")
    proc = run_cli("library=run_speeds", "library.values=[1.0,1.2]", "maneuver.knots=6", "output.recording=false",
                   "output.plots=false", f"library.dir={root / 'lib'}", f"hydra.run.dir={root / 'job'}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    return root / "lib"
