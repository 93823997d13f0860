"""PPO with an LSTM policy (srbm.rl): configs, builders, the recurrent/GAE wiring, a short
training run on a fixed seed (learning, resume, Ctrl-C), evaluation and the fig. 7 aggregation."""

from __future__ import annotations

import dataclasses
import inspect
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from env_fixtures import SYNTHETIC
from conftest import REPO, cassie_xml, run_cli

from srbm.rl import schema
from srbm.rl.collector import COLLECTORS
from srbm.rl.loss import LOSSES, make_optimizer
from srbm.rl.metrics import FIRST_COLUMNS, read_csv
from srbm.rl.models import NETWORKS, RunningNorm


def _default_groups() -> set[str]:
    defaults = OmegaConf.load(REPO / "conf/config.yaml").get("defaults", [])
    return {next(iter(d)) for d in defaults if hasattr(d, "keys")}


def _group(name: str, option: str) -> str:
    """``name=option``, or ``+name=option`` while conf/config.yaml has no default for it."""
    return f"{'' if name in _default_groups() else '+'}{name}={option}"


REFERENCE_DIR: list[Path] = []


@pytest.fixture(autouse=True, scope="module")
def _reference_library(reference_library):
    REFERENCE_DIR[:] = [reference_library]


def tiny(*extra: str) -> list[str]:
    """A training of 256 steps per iteration: 2 workers x 2 robots x 64 steps, minibatches of 4
    whole trajectories, 2 epochs (an Adam step per minibatch and epoch). The
    critic's learning rate is 10x the paper's: with 4 steps per iteration, 3e-4 moves it too
    little to see a trend over three iterations."""
    return ["task=train", _group("train", "ppo"), f"robot.mjcf={cassie_xml()}", "seed=0",
            "train.optim.critic_lr=3e-3",
            "train.frames_per_iteration=256", "train.collector.workers=2", "train.collector.envs_per_worker=2",
            "train.sgd.seq_len=32", "train.sgd.batch_size=4", "train.sgd.epochs=2", "train.progress=false",
            "train.eval.every=0", "train.eval.speeds=[1.0]", "train.eval.steps=30",
            *(f"reference.dir={d}" for d in REFERENCE_DIR), *extra]




# ---------------------------------------------------------------------- configs and builders
def _kwargs(fn, skip: int) -> set[str]:
    params = list(inspect.signature(fn).parameters.values())[skip:]
    return {p.name for p in params}


def test_schemas_match_builder_arguments():
    """Every builder takes exactly its schema's fields (besides ``kind``), as in TorchRL's
    TestConfigClassParity: a field the builder ignores, or an argument no config can set, fails."""
    def fields(cls):
        return {f.name for f in dataclasses.fields(cls)} - {"kind"}

    for name, fn in NETWORKS.items():
        assert _kwargs(fn, 3) == fields(schema.NetworkConfig), name
    for name, fn in LOSSES.items():
        assert _kwargs(fn, 2) == fields(schema.LossConfig), name
    for name, fn in COLLECTORS.items():
        assert _kwargs(fn, 4) == fields(schema.CollectorConfig), name
    assert _kwargs(make_optimizer, 2) == fields(schema.OptimConfig)


def test_default_config_is_the_papers(compose):
    cfg = compose("task=train", _group("train", "ppo"))
    t = cfg.train
    assert t.loss.gamma == 0.95 and t.optim.eps == 1e-6                       # table I
    assert t.optim.actor_lr == 3e-4 and t.optim.critic_lr == 3e-4
    assert t.optim.max_grad_norm == 0.05                                       # "gradient update clipping"
    assert t.sgd.batch_size == 64 and t.sgd.epochs == 5 and t.frames_per_iteration == 50_000
    assert t.model.actor.kind == "lstm" and t.model.actor.num_layers == 2 and t.model.actor.hidden_size == 128
    assert cfg.reward.name == "reference"
    with pytest.raises(Exception, match="epoch"):
        compose("task=train", _group("train", "ppo"), "train.sgd.epoch=3")    # a typo fails on composing


def test_ablate_zeroes_weights_and_rejects_unknown_terms(compose):
    from srbm.errors import ConfigError
    from srbm.rl.ablation import ablate

    reward = OmegaConf.to_container(compose("task=train", _group("train", "ppo")).reward, resolve=True)
    out = ablate(reward, ["clock", "foot_x"])
    assert out["terms"]["clock"]["weight"] == 0.0 and out["terms"]["foot_x"]["weight"] == 0.0
    assert out["terms"]["velocity_x"]["weight"] == reward["terms"]["velocity_x"]["weight"] != 0.0
    assert reward["terms"]["clock"]["weight"] != 0.0                  # the input is left alone
    with pytest.raises(ConfigError, match="no term 'clok'"):
        ablate(reward, ["clok"])
    with pytest.raises(ConfigError, match="removes every reward term"):
        ablate(reward, list(reward["terms"]))


def test_exploration_std_fixed_or_learned(compose):
    """Default (roadrunner): a Gaussian with a fixed std 0.13, no squashing, the mean as the
    deterministic action; learn_std makes the std a parameter Adam moves; tanh_normal squashes."""
    from tensordict import TensorDict
    from torchrl.envs.utils import ExplorationType, set_exploration_type
    from torchrl.modules import IndependentNormal, TanhNormal

    from srbm.rl.models import make_models

    cfg = compose("task=train", "train.model.actor.kind=mlp", "train.model.critic.kind=mlp")
    spec = __import__("torchrl.data", fromlist=["Bounded"]).Bounded(-1.0, 1.0, shape=(10,))
    td = TensorDict({"observation": torch.randn(64, 44) * 3}, batch_size=[64])
    models = make_models(cfg.train.model, 44, spec)
    dist = models.actor.get_dist(td.clone())
    assert isinstance(dist, IndependentNormal) and torch.allclose(dist.stddev, torch.tensor(0.13))
    assert not any(name.endswith("log_std") for name, _ in models.actor.named_parameters())     # fixed
    assert any(k.endswith("log_std") for k in models.actor.state_dict())       # saved all the same
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        out = models.actor(td.clone())
    torch.testing.assert_close(out["action"], out["loc"])
    learned = make_models(OmegaConf.merge(cfg.train.model, {"learn_std": True, "std": 0.3}), 44, spec)
    log_std = learned.action_scale.log_std
    assert isinstance(log_std, torch.nn.Parameter) and torch.allclose(log_std.exp(), torch.tensor(0.3))
    opt = torch.optim.Adam(learned.actor.parameters(), lr=0.1)
    learned.actor.get_dist(td.clone()).log_prob(torch.zeros(64, 10)).mean().neg().backward()
    opt.step()
    assert not torch.allclose(log_std.exp(), torch.tensor(0.3))
    squashed = make_models(OmegaConf.merge(cfg.train.model, {"distribution": "tanh_normal"}), 44, spec)
    assert isinstance(squashed.actor.get_dist(td.clone()), TanhNormal)
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        a = squashed.actor(td.clone())["action"]
    assert a.abs().max() < 1.0


def test_running_norm_matches_batch_statistics():
    norm = RunningNorm(3)
    rng = np.random.default_rng(0)
    batches = [rng.normal([1.0, -2.0, 5.0], [0.5, 2.0, 0.1], size=(n, 3)) for n in (7, 100, 33)]
    for b in batches:
        norm.update(torch.tensor(b, dtype=torch.float32))
    allx = np.concatenate(batches)
    assert np.allclose(norm.mean.numpy(), allx.mean(0), atol=1e-5)
    assert np.allclose(norm.var.numpy(), allx.var(0), rtol=1e-4)
    z = norm(torch.tensor(allx, dtype=torch.float32)).numpy()
    assert np.allclose(z.mean(0), 0.0, atol=1e-4) and np.allclose(z.std(0), 1.0, atol=1e-3)


def test_recurrent_log_probs_and_gae_values_match_the_collected_steps(compose):
    """Across episode resets inside a batch: log-probs and values recomputed over sequences
    under recurrent mode equal the step-by-step ones, and GAE's next-step values equal the
    values of the following steps."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from srbm.bench.synthetic_reference import SyntheticProvider
    from srbm.rl.collector import env_factory
    from srbm.rl.loss import make_loss
    from srbm.rl.models import make_models
    from srbm.rl.ppo_update import recurrent

    torch.manual_seed(0)
    cfg = compose("task=train", _group("train", "ppo"), *SYNTHETIC)
    factory = env_factory(cfg.env, cfg.reward, cfg.randomization, SyntheticProvider(), str(cassie_xml()),
                          cfg.train.model)
    env = factory(num_envs=3, seed=1, seed_torch=False)
    models = make_models(cfg.train.model, 44, env.action_spec_unbatched)
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        data = env.rollout(60, models.collect_policy, break_when_any_done=False)
    env.close()
    assert int(data["is_init"][:, 1:].sum()) > 0, "the test needs resets inside the batch"
    logp, value = data["action_log_prob"].clone(), data["state_value"].clone()
    chunk = data[:, 20:50].clone()                # sequences that start mid-episode
    with torch.no_grad(), recurrent():
        recomputed = models.actor.get_dist(chunk).log_prob(chunk["action"])
        models.critic(chunk)
    assert torch.allclose(recomputed.unsqueeze(-1) if recomputed.dim() < logp.dim() else recomputed,
                          logp[:, 20:50], atol=1e-4)
    assert torch.allclose(chunk["state_value"], value[:, 20:50], atol=1e-5)

    loss = make_loss(cfg.train.loss, models.actor, models.critic)
    del data["state_value"]
    with torch.no_grad(), recurrent():
        loss.advantage(data)
    assert torch.allclose(data["state_value"], value, atol=1e-5)
    done = data["next", "done"][:, :-1]
    nxt = data["next", "state_value"][:, :-1]
    assert torch.allclose(nxt[~done], value[:, 1:][~done], atol=1e-5)


# ---------------------------------------------------------------------- short training runs
@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """Two iterations (512 steps) on seed 0 through the CLI; a final evaluation is recorded."""
    run = tmp_path_factory.mktemp("train") / "run"
    t0 = time.perf_counter()
    proc = run_cli(*tiny("train.total_frames=512", f"hydra.run.dir={run}", *STABILITY))
    assert proc.returncode == 0, proc.stderr[-3000:]
    return run, time.perf_counter() - t0


# the stability criterion's evaluation every iteration, small (srbm/rl/stability.py)
STABILITY = ("train.stability.every_env_steps=256", "train.stability.count=2", "train.stability.episodes=2",
             "train.stability.steps=15")


@pytest.mark.training
def test_stability_evaluations_are_logged_with_their_policies(trained):
    from srbm.rl.stability import read_rows

    run, _ = trained
    rows = read_rows(run)
    assert [r["env_steps"] for r in rows] == [256, 512] and [r["iteration"] for r in rows] == [1, 2]
    for r in rows:
        assert r["episodes"] == 4 and len(r["speeds"]) == 2 and 0 <= r["survival"] <= 1
        assert r["survival"] == pytest.approx(np.mean(r["survival_per_speed"]))
        assert 1 <= r["mean_episode_length"] <= 15
        state = torch.load(run / "stability" / f"env_steps_{r['env_steps']:010d}.pt", weights_only=True)
        assert state["env_steps"] == r["env_steps"] and "optimizer" not in state and "models" in state
    metrics = read_csv(run / "metrics.csv")
    assert [m["stability_survival"] for m in metrics] == pytest.approx([r["survival"] for r in rows])


def test_steps_to_stable_eval_is_the_first_of_the_consecutive_evaluations():
    from srbm.rl.stability import due, stability_speeds, steps_to_stable_eval

    rows = [{"env_steps": s, "survival": v} for s, v in
            ((1e6, 0.5), (2e6, 0.96), (3e6, 0.9), (4e6, 0.95), (5e6, 1.0), (6e6, 0.99))]
    assert steps_to_stable_eval(rows) == 4e6
    assert steps_to_stable_eval(rows, consecutive=3) == 4e6
    assert steps_to_stable_eval(rows, survival=0.999) is None
    assert steps_to_stable_eval(rows[::-1], consecutive=1) == 2e6     # order of the rows does not matter
    assert due(999_999, 1_000_000, 1_000_000) and not due(1_000_000, 1_051_200, 1_000_000)
    assert due(980_000, 1_031_200, 1_000_000) and not due(0, 10, 0)
    assert stability_speeds(None, 8, (0.1, 3.5)) == pytest.approx([0.1 + k * 3.4 / 7 for k in range(8)], abs=1e-4)
    assert stability_speeds([1.0, 2.0], 8, (0.1, 3.5)) == [1.0, 2.0]


def test_a_stability_evaluation_pools_the_turns_and_its_row_reads_back(monkeypatch, tmp_path):
    """Turn success pooled over speeds (judged turns only), kept in stability.csv beside the
    survival; a run without turns leaves both turn columns empty."""
    import srbm.rl.eval_episodes as eval_episodes
    from srbm.rl.stability import append_row, evaluate_stability, read_rows

    turns = {1.0: {"judged": 3, "succeeded": 2}, 2.0: {"judged": 1, "succeeded": 1}, 3.0: None}

    def fake(models, factory, speed, episodes, steps, seed=0, recover_after=None):
        out = {"episodes": 2, "survived_fraction": 0.5, "episode_lengths": [10, 20]}
        return {**out, "turns": turns[speed]} if turns[speed] else out

    monkeypatch.setattr(eval_episodes, "evaluate_episodes", fake)
    result = evaluate_stability(None, lambda v: v, [1.0, 2.0, 3.0], 2, 20, seed=0)
    assert result["turns_judged"] == 4 and result["turn_success"] == pytest.approx(0.75)
    plain = evaluate_stability(None, lambda v: v, [3.0], 2, 20, seed=0)
    assert plain["turns_judged"] is None and plain["turn_success"] is None
    append_row(tmp_path, {"env_steps": 1, "iteration": 1, **result})
    append_row(tmp_path, {"env_steps": 2, "iteration": 2, **plain})
    rows = read_rows(tmp_path)
    assert [(r["turns_judged"], r["turn_success"]) for r in rows] == [(4, 0.75), (None, None)]


def test_stability_csv_keeps_one_timeline_when_a_run_resumes_from_an_older_checkpoint(tmp_path):
    """A run resumed from a checkpoint older than its last evaluations drops them (the resumed
    run makes them again), and a new evaluation replaces any row at or past its env steps."""
    from srbm.rl.stability import append_row, drop_rows_after, read_rows

    def row(steps, survival):
        return {"env_steps": steps, "iteration": steps // 100, "survival": survival, "episodes": 2,
                "mean_episode_length": 10.0, "speeds": [1.0], "survival_per_speed": [survival]}

    for steps in (100, 200, 300):
        append_row(tmp_path, row(steps, 0.5))
    assert drop_rows_after(tmp_path, 250) == [300] and drop_rows_after(tmp_path, 250) == []
    assert [r["env_steps"] for r in read_rows(tmp_path)] == [100, 200]
    append_row(tmp_path, row(200, 1.0))                 # the same point evaluated again
    assert [(r["env_steps"], r["survival"]) for r in read_rows(tmp_path)] == [(100, 0.5), (200, 1.0)]
    assert drop_rows_after(tmp_path / "none", 0) == []  # no stability.csv: nothing to drop


@pytest.mark.training
def test_short_training_learns_and_resumes(trained, tmp_path):
    run, _ = trained
    rows = read_csv(run / "metrics.csv")
    assert [int(r["iteration"]) for r in rows] == [1, 2]
    assert [int(r["env_steps"]) for r in rows] == [256, 512]
    for col in (*FIRST_COLUMNS, "loss_objective", "loss_critic", "kl_approx", "steps_per_s", "reward_clock",
                "reward_velocity_x"):
        assert col in rows[0], col
    assert all(math.isfinite(r["mean_episode_length"]) and r["steps_per_s"] > 0 for r in rows)
    assert (run / "metrics.rrd").stat().st_size > 0 and (run / "checkpoint.pt").is_file()
    assert list((run / "eval").glob("final_speed_1.00.rrd"))

    resumed = tmp_path / "resumed"
    proc = run_cli(*tiny("train.total_frames=768", f"train.resume={run}", f"hydra.run.dir={resumed}"))
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows3 = read_csv(resumed / "metrics.csv")
    assert [int(r["iteration"]) for r in rows3] == [1, 2, 3]
    assert rows3[:2] == rows                                        # the history is carried over
    state = torch.load(resumed / "checkpoint.pt", weights_only=True)
    assert state["iteration"] == 3 and state["env_steps"] == 768
    steps = {int(s["step"]) for s in state["optimizer"]["state"].values()}
    assert steps == {int(sum(r["adam_steps"] for r in rows3))}       # Adam continued, not restarted
    for r in rows3:    # whole trajectories: an Adam step per minibatch of 4 and epoch (2)
        assert r["adam_steps"] == 2 * math.ceil(r["sgd_units"] / 4) and r["epochs"] == 2
        assert 0 <= r["clip_fraction"] <= 1 and r["kl_approx"] >= 0 and math.isfinite(r["explained_variance"])
        assert sum(r[f"terminated_{k}"] for k in ("truncated", "diverged", "fallen", "pelvis_low", "tilted",
                                                   "low_reward")) == pytest.approx(1.0, abs=1e-6)

    # learning on the fixed seed: the critic fits within every iteration, and its loss at the
    # end of the third iteration is well below its loss at the start of the first; the policy's
    # clipped surrogate improves within every iteration (last epoch, on data the earlier epoch
    # trained on, below the first) and ends below its value at the collection policy (0)
    for r in rows3:
        assert r["loss_critic_last_epoch"] < r["loss_critic_first_epoch"], r["iteration"]
        assert r["loss_objective_last_epoch"] < r["loss_objective_first_epoch"], r["iteration"]
    assert np.mean([r["loss_objective_last_epoch"] for r in rows3]) < 0
    assert rows3[-1]["loss_critic_last_epoch"] < 0.8 * rows3[0]["loss_critic_first_epoch"]


def _with(args: list[str], **values) -> list[str]:
    """``args`` with ``key=value`` items replaced (``a__b`` is ``a.b``; Hydra refuses a key given twice)."""
    dotted = {k.replace("__", "."): v for k, v in values.items()}
    return [a for a in args if a.split("=", 1)[0] not in dotted] + [f"{k}={v}" for k, v in dotted.items()]


@pytest.mark.training
def test_resume_meets_the_budget_in_steps_with_the_commands_learning_rate(trained, tmp_path):
    run, _ = trained                                    # 2 iterations of 256 steps
    resumed = tmp_path / "resumed"
    args = _with(tiny(), train__frames_per_iteration=128, train__total_frames=700,
                 train__optim__actor_lr=1e-4, hydra__run__dir=resumed)
    proc = run_cli(*args, f"resume={run}")             # the top-level alias of train.resume
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = read_csv(resumed / "metrics.csv")
    # 512 + 2 x 128 >= 700: whole iterations of the new size until the budget in steps is met
    assert [int(r["env_steps"]) for r in rows] == [256, 512, 640, 768]
    assert rows[-1]["lr_actor"] == pytest.approx(1e-4)
    state = torch.load(resumed / "checkpoint.pt", weights_only=True)
    lrs = [g["lr"] for g in state["optimizer"]["param_groups"]]
    assert lrs == [pytest.approx(1e-4), pytest.approx(3e-3)]   # the command's, not the checkpoint's
    assert all(r["steps_per_s"] > 0 and r["eval_s"] >= 0 for r in rows[2:])


@pytest.mark.training
def test_resume_refuses_other_settings_in_one_line(trained, tmp_path):
    run, _ = trained
    proc = run_cli(*_with(tiny(), seed=3, hydra__run__dir=tmp_path / "x"), f"train.resume={run}")
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert "seed (checkpoint 0, now 3)" in proc.stderr and "Traceback" not in proc.stderr


def test_resume_check_fills_env_settings_a_checkpoint_predates():
    """A checkpoint written before an env setting existed ran with its default: resuming with
    the default matches, anything else differs."""
    import dataclasses

    from srbm.env.schema import EnvConfig
    from srbm.rl.resume import resume_mismatches

    now = {"seed": 0, "env": dataclasses.asdict(EnvConfig())}
    old = {"seed": 0, "env": {**now["env"], "command": {"speed": None, "speed_range": None}}}
    assert resume_mismatches(old, now) == []
    focused = {**now, "env": {**now["env"], "command": {**now["env"]["command"], "focus_range": [2.0, 3.0]}}}
    assert resume_mismatches(old, focused) == ["env.command"]
    assert resume_mismatches({**old, "seed": 1}, now) == ["seed (checkpoint 1, now 0)"]


def test_resume_check_takes_an_undeclared_robot_and_observation_as_the_defaults():
    """A checkpoint from before the robot description and the observation terms existed (no
    ``env.robot``, no ``env.observation.terms``) ran with the default robot and the paper's
    layout: resuming under the composed defaults matches; another robot or layout differs."""
    from omegaconf import OmegaConf

    from srbm.config import compose
    from srbm.rl.resume import resume_mismatches

    now = {"seed": 0, "env": OmegaConf.to_container(compose([]).env, resolve=True)}
    assert now["env"]["robot"]["motors"] and now["env"]["observation"]["terms"]
    old_env = {k: v for k, v in now["env"].items() if k != "robot"}
    old_env["observation"] = {k: v for k, v in now["env"]["observation"].items() if k != "terms"}
    old = {"seed": 0, "env": old_env}
    assert resume_mismatches(old, now) == []
    other_robot = {**now, "env": {**now["env"], "robot": {**now["env"]["robot"], "base_body": "torso"}}}
    assert resume_mismatches(old, other_robot) == ["env.robot"]
    fewer = dict(now["env"]["observation"]["terms"])
    fewer.pop("clock")
    no_clock = {**now, "env": {**now["env"], "observation": {**now["env"]["observation"], "terms": fewer}}}
    assert resume_mismatches(old, no_clock) == ["env.observation"]


@pytest.mark.training
def test_init_from_fine_tunes_the_networks_under_another_reward(trained, tmp_path):
    """train.init_from: a new run from a checkpoint's networks, under another reward (which a
    resume refuses): its networks start as the checkpoint's, Adam starts fresh, the counters
    continue, and summary.json says where it started."""
    import json

    run, _ = trained
    source = torch.load(run / "checkpoint.pt", weights_only=True)
    tuned = tmp_path / "tuned"
    proc = run_cli(*_with(tiny(), reward="reference_free", train__total_frames=768,
                          train__init_from=str(run), hydra__run__dir=tuned))
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = read_csv(tuned / "metrics.csv")
    assert [int(r["iteration"]) for r in rows] == [3] and int(rows[0]["env_steps"]) == 768
    assert "reward_foot_speed" in rows[0] and "reward_clock" not in rows[0]   # the new reward's terms
    state = torch.load(tuned / "checkpoint.pt", weights_only=True)
    steps = {int(s["step"]) for s in state["optimizer"]["state"].values()}
    assert steps == {int(rows[0]["adam_steps"])}               # a fresh Adam: this iteration's steps only
    assert state["reward"]["name"] == "reference_free"
    # one iteration of fine-tuning moved the weights from the source's, but not far: they started there
    name = next(k for k in source["models"]["actor"] if k.endswith("lstm.weight_hh_l0"))
    before, after = source["models"]["actor"][name], state["models"]["actor"][name]
    change = float((after - before).norm() / before.norm())
    assert 0 < change < 0.2, change
    summary = json.loads((tuned / "summary.json").read_text())
    assert summary["init_from"]["env_steps"] == 512 and summary["init_from"]["reward"] == "reference"

    # the networks must fit: another hidden size is refused in one line
    proc = run_cli(*_with(tiny(), train__init_from=str(run), train__model__actor__hidden_size=8,
                          hydra__run__dir=tmp_path / "bad"))
    assert proc.returncode == 2 and "train.init_from" in proc.stderr and "Traceback" not in proc.stderr
    # and the actions must mean what they meant: another action centre is refused in one line
    proc = run_cli(*_with(tiny(), train__init_from=str(run), env__pd__centre="reference",
                          hydra__run__dir=tmp_path / "bad2"))
    assert proc.returncode == 2 and "env.pd" in proc.stderr and "Traceback" not in proc.stderr


def _widening(run_dir) -> list[str]:
    """A fine-tuning of the published policy onto env/observation=paper_path: one iteration."""
    return [*_with(tiny(), train__init_from=str(REPO / "policies/run_reference.pt"), train__total_frames=1,
                   env__pd__centre="reference_feedforward", hydra__run__dir=run_dir), "env/observation=paper_path"]


@pytest.mark.training
def test_init_from_widens_the_published_policy_onto_the_path_observation(tmp_path):
    """train.init_from=policies/run_reference.pt env/observation=paper_path: one iteration of the
    widened policy (its three new inputs' weights start at zero, srbm/rl/widen.py), the start
    naming the added blocks in one line."""
    import json

    proc = run_cli(*_widening(tmp_path / "tuned"))
    assert proc.returncode == 0, proc.stderr[-3000:]
    added = [line for line in proc.stderr.splitlines() if "gains the blocks" in line]
    assert added == ["srbm: train.init_from: the observation gains the blocks path_lateral_offset (1), "
                     "path_heading_error (2); their first-layer weights start at zero, their normaliser "
                     "statistics fresh"]
    rows = read_csv(tmp_path / "tuned" / "metrics.csv")
    assert len(rows) == 1
    state = torch.load(tmp_path / "tuned" / "checkpoint.pt", weights_only=True)
    assert state["obs_dim"] == 47
    weight = next(v for k, v in state["models"]["actor"].items() if k.endswith("lstm.weight_ih_l0"))
    assert weight.shape == (512, 47) and float(weight[:, 44:].abs().max()) > 0   # the update taught them
    count = next(v for k, v in state["models"]["actor"].items() if k.endswith(".count"))
    assert count[44:].tolist() == [int(rows[0]["env_steps"]) - 19660800] * 3      # fresh: this batch only
    summary = json.loads((tmp_path / "tuned" / "summary.json").read_text())
    assert summary["init_from"]["observation_added"] == ["path_lateral_offset", "path_heading_error"]


@pytest.mark.training
def test_the_turn_ablation_fine_tunes_without_any_turn_library(tmp_path):
    """Issue 24's ablation of the turn reference: the published policy widened onto paper_turn,
    the reference-free reward with the commanded-heading term, turns that only turn the heading
    (env.turns.reference=heading) in the training command mix, and no turn library at all: one
    iteration trains and logs the heading term."""
    proc = run_cli(*_with(tiny(), train__init_from=str(REPO / "policies/run_reference.pt"), train__total_frames=1,
                          env__pd__centre="reference_feedforward", hydra__run__dir=tmp_path / "ablation"),
                   "env/observation=paper_turn", "randomization=turns", "reward=reference_free_heading",
                   "env.turns.reference=heading", "env.turns.libraries={}", "env.turns.speed_range=[0.5,3.0]")
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = read_csv(tmp_path / "ablation" / "metrics.csv")
    assert len(rows) == 1 and 0.0 < float(rows[0]["reward_heading"]) <= 1.0


def test_init_from_refuses_a_block_of_another_width_in_one_line(tmp_path):
    proc = run_cli(*_widening(tmp_path / "bad"), "env.observation.terms.commanded_speed.func=clock")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr[-3000:]
    assert len(proc.stderr.strip().splitlines()) == 1 and "commanded_speed (width 1 in the checkpoint, 2 now)" in proc.stderr


@pytest.mark.training
def test_eval_reports_tracking_errors_and_records(trained, tmp_path):
    import json

    run, _ = trained
    proc = run_cli("task=eval", _group("train", "ppo"), f"checkpoint={run}", "speed=1.5", "env/sim=paper",
                   "train.eval.steps=30", "train.eval.episodes=4", f"robot.mjcf={cassie_xml()}",
                   *(f"reference.dir={d}" for d in REFERENCE_DIR),
                   f"hydra.run.dir={tmp_path}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    (result,) = summary["results"]
    assert summary["sim"]["timestep"] == 0.0005 and summary["sim"]["solver"] == "PGS"   # judged on the paper's
    assert result["speed"] == 1.5 and result["episodes"] == 4 and len(result["episode_lengths"]) == 4
    lengths = np.array(result["episode_lengths"])
    assert np.all((lengths >= 1) & (lengths <= 30)) and result["mean_episode_length"] == pytest.approx(lengths.mean())
    assert 0 <= result["survived_fraction"] <= 1 and sum(result["termination_reasons"].values()) == 4
    assert result["survived_fraction"] == pytest.approx(result["termination_reasons"].get("time_limit", 0) / 4)
    assert result["survived_fraction"] <= np.mean(lengths == 30)
    for key in ("speed_error", "vx_error", "orientation_error_deg", "foot_x_error", "foot_y_error"):
        assert math.isfinite(result[key]) and result[key] >= 0, key
    rollout = result["rollout"]                    # the recorded deterministic rollout
    assert 1 <= rollout["steps"] <= 30
    for key in ("vx_error", "orientation_error_deg", "angular_momentum_error", "foot_x_error"):
        assert math.isfinite(rollout[key]) and rollout[key] >= 0
    rrd = Path(result["recording"])
    assert rrd.is_file()
    rerun = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
    if rerun:
        check = subprocess.run([rerun, "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=60)
        assert check.returncode == 0, check.stderr
    assert "vx" in proc.stdout or "v_x" in proc.stdout


def test_eval_episodes_against_a_plain_loop(compose):
    """evaluate_episodes of freshly initialised models: the lengths, reasons and mean forward
    speeds re-computed by a plain loop over the same seeded env; fields consistent."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

    from srbm.bench.synthetic_reference import SyntheticProvider
    from srbm.rl.collector import env_factory
    from srbm.rl.eval_episodes import episode_env_configs, evaluate_episodes
    from srbm.rl.models import make_models

    torch.manual_seed(0)
    cfg = compose("task=train", "randomization=paper", *SYNTHETIC)
    factory = env_factory(episode_env_configs(cfg.env, 2.0), cfg.reward, cfg.randomization, SyntheticProvider(),
                          str(cassie_xml()), cfg.train.model, termination_cfg=cfg.termination)
    env = factory(num_envs=1, seed=0, seed_torch=False)
    models = make_models(cfg.train.model, 44, env.action_spec_unbatched)
    env.close()
    out = evaluate_episodes(models, factory, 2.0, episodes=3, steps=40, seed=5)
    env = factory(num_envs=3, seed=5, seed_torch=False)
    td = env.reset()
    lengths, vx, ends = np.zeros(3, int), np.zeros(3), [None] * 3
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(40):
            td = env.step(models.collect_policy(td))
            for i in range(3):
                if ends[i] is None:
                    lengths[i] += 1
                    vx[i] += env.base_env.last_state.com_vel[i, 0]
                    if bool(td["next", "terminated"][i]):
                        ends[i] = env.base_env.termination_reasons[int(td["next", "termination_reason"][i])]
            td = step_mdp(td)
    env.close()
    assert out["episode_lengths"] == lengths.tolist() and out["steps"] == 40
    assert out["speed_error"] == pytest.approx(np.abs(vx / lengths - 2.0).mean(), rel=1e-9)
    assert out["termination_reasons"] == {k: v for k, v in
                                          __import__("collections").Counter(e or "time_limit" for e in ends).items()}
    assert out["survived_fraction"] == pytest.approx(np.mean([e is None for e in ends]))
    assert out["mean_episode_length"] == pytest.approx(lengths.mean())


def test_eval_needs_a_checkpoint(tmp_path):
    proc = run_cli("task=eval", _group("train", "ppo"), f"hydra.run.dir={tmp_path}")
    assert proc.returncode == 2 and "checkpoint=PATH" in proc.stderr


@pytest.mark.training
def test_ctrl_c_saves_a_checkpoint_and_exits(tmp_path):
    run = tmp_path / "run"
    env = dict(os.environ, OMP_NUM_THREADS="1", RERUN_ANALYTICS="0")
    proc = subprocess.Popen([sys.executable, "-m", "srbm", *tiny("train.total_frames=1000000", "train.rerun=false",
                                                                "train.checkpoint_every=1000", f"hydra.run.dir={run}")],
                            cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and not (run / "metrics.csv").is_file():
            time.sleep(0.2)
        assert (run / "metrics.csv").is_file(), "no iteration finished"
        os.killpg(proc.pid, signal.SIGINT)          # what a terminal's Ctrl-C does: the whole group
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err[-3000:]
    assert "saved" in err and "train.resume=" in err
    state = torch.load(run / "checkpoint.pt", weights_only=True)
    assert state["iteration"] >= 1 and state["iteration"] == len(read_csv(run / "metrics.csv"))


@pytest.mark.training
def test_compare_stops_on_a_signal_to_its_own_pid(tmp_path):
    """``kill <pid of task=compare>``: the running training saves a checkpoint, and the next one
    never starts."""
    root = tmp_path / "cmp"
    env = dict(os.environ, OMP_NUM_THREADS="1", RERUN_ANALYTICS="0")
    args = _with(tiny("train.rerun=false", "train.checkpoint_every=1000", "train.compare.seeds=[0]"),
                 task="compare", train__total_frames=1000000, hydra__run__dir=root)
    proc = subprocess.Popen([sys.executable, "-m", "srbm", *args], cwd=REPO, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    first = root / "reference_paper_seed0"      # the first arm of conf/train/ppo.yaml
    try:
        deadline = time.time() + 120
        while time.time() < deadline and not (first / "metrics.csv").is_file():
            time.sleep(0.2)
        assert (first / "metrics.csv").is_file(), "no iteration finished"
        proc.send_signal(signal.SIGTERM)            # the parent only, not its process group
        out, err = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        subprocess.run(["pkill", "-KILL", "-f", str(root)], check=False)   # a training left behind
    assert proc.returncode == 130, err[-3000:]
    state = torch.load(first / "checkpoint.pt", weights_only=True)
    assert state["iteration"] == len(read_csv(first / "metrics.csv")) >= 1
    assert not (root / "reference_ff_seed0").exists() and not (root / "reference_free_seed0").exists()


# ---------------------------------------------------------------------- fig. 7 and sweeps
@pytest.mark.training
def test_compare_aggregates_curves_and_steps_to_stable(tmp_path):
    from srbm.rl.compare import aggregate, earliest_possible, steps_to_stable
    from srbm.rl.metrics import write_csv
    from srbm.tasks.compare import arm_budget, forwarded_overrides

    assert steps_to_stable([1, 2, 3, 4, 5], [100, 246, 250, 249, 250], 245, 3) == 2
    assert steps_to_stable([1, 2, 3, 4], [246, 250, 100, 250], 245, 3) is None
    step = 100_000
    for reward, rise in (("reference", 8), ("reference_free", 20)):
        for seed in (0, 1):
            lengths = [min(250.0, 20 + 230 * i / (rise + seed)) for i in range(1, 31)]
            write_csv(tmp_path / f"{reward}_seed{seed}" / "metrics.csv",
                      [{"iteration": i + 1, "env_steps": (i + 1) * step, "mean_episode_length": v,
                        "mean_return": v / 10, "wall_time_s": i} for i, v in enumerate(lengths)])
    from srbm.rl.stability import append_row

    for reward, first in (("reference", 3), ("reference_free", 9)):   # evaluations every 1e6 steps
        for seed in (0, 1):
            for k in range(1, 13):
                append_row(tmp_path / f"{reward}_seed{seed}",
                           {"env_steps": k * 1_000_000, "iteration": k, "survival": 1.0 if k >= first + seed else 0.5,
                            "episodes": 40, "mean_episode_length": 200.0, "speeds": [0.1, 3.5],
                            "survival_per_speed": [1.0, 1.0]})
    out = aggregate(tmp_path, ["reference", "reference_free"], [0, 1], 250, 0.98, 3, baseline="reference_free")
    ref, free = out["arms"]["reference"], out["arms"]["reference_free"]
    assert ref["steps_to_stable_eval"] == {0: 3e6, 1: 4e6} and free["steps_to_stable_eval"] == {0: 9e6, 1: 1e7}
    assert out["steps_to_stable_eval"] == {"reference": 3.5e6, "reference_free": 9.5e6}
    assert out["sample_efficiency_ratio_eval"]["reference"] == pytest.approx(9.5 / 3.5)
    assert ref["steps_to_stable"][0] < ref["steps_to_stable"][1] < free["steps_to_stable"][0]
    assert out["sample_efficiency_ratio"]["reference"] > 2 and list(out["sample_efficiency_ratio"]) == ["reference"]
    assert ref["wall_time_s"][0] == 29 and ref["steps_per_s"][1] == pytest.approx(30 * step / 29)
    assert ref["best_mean_episode_length"] == 250
    curves = (tmp_path / "curves.csv").read_text().splitlines()
    assert curves[0] == "arm,seed,iteration,env_steps,mean_episode_length,mean_return" and len(curves) == 121
    assert (tmp_path / "fig7.png").stat().st_size > 10_000
    assert out["steps_to_stable"]["reference"] == ref["mean_curve_steps_to_stable"]
    assert out["sample_efficiency_bound"]["reference"] == {"kind": "measured",
                                                           "value": out["sample_efficiency_ratio"]["reference"]}

    # an arm that never gets there: the ratio is bounded by its budget
    write_csv(tmp_path / "slow" / "reference_free_seed0" / "metrics.csv",
              [{"iteration": i + 1, "env_steps": (i + 1) * step, "mean_episode_length": 30.0,
                "mean_return": 3.0, "wall_time_s": i} for i in range(30)])
    for seed in (0,):
        (tmp_path / "slow" / f"reference_seed{seed}").mkdir(parents=True)
        (tmp_path / "slow" / f"reference_seed{seed}" / "metrics.csv").write_text(
            (tmp_path / "reference_seed0" / "metrics.csv").read_text())
    slow = aggregate(tmp_path / "slow", ["reference", "reference_free"], [0], 250, 0.98, 3, baseline="reference_free")
    assert slow["steps_to_stable"]["reference_free"] is None
    bound = slow["sample_efficiency_bound"]["reference"]
    assert bound["kind"] == "lower" and bound["value"] == pytest.approx(30 * step / slow["steps_to_stable"]["reference"])
    assert any("at least" in line for line in slow["report"])
    assert slow["steps_to_stable_bound"] == {"reference_free": {"kind": "lower", "value": 30 * step}}
    assert slow["arms"]["reference_free"]["steps_to_stable_bound"] == {0: {"kind": "lower", "value": 30 * step}}
    assert slow["steps_to_stable_eval_bound"] == {}       # no evaluations: no bound, no ratio
    assert slow["sample_efficiency_bound_eval"]["reference"] is None
    # neither arm gets there: both have only lower bounds, and the ratio is undetermined
    (tmp_path / "slow" / "reference_seed0" / "metrics.csv").write_text(
        (tmp_path / "slow" / "reference_free_seed0" / "metrics.csv").read_text())
    both = aggregate(tmp_path / "slow", ["reference", "reference_free"], [0], 250, 0.98, 3, baseline="reference_free")
    assert both["sample_efficiency_bound"]["reference"] == {
        "kind": "undetermined", "value": None, "steps_at_least": 30 * step, "baseline_steps_at_least": 30 * step}
    assert any("undetermined" in line for line in both["report"])
    # a stretch at the threshold that the next iterations could complete bounds from its start
    assert earliest_possible([1, 2, 3, 4], [250, 100, 246, 250], 245) == 3
    assert earliest_possible([1, 2, 3], [250, 246, 100], 245) == 3
    assert earliest_possible([], [], 245) is None

    kept = forwarded_overrides(["reward=reference", "train.total_frames=1e6", "seed=3", "task=compare",
                                "hydra/launcher=joblib", "hydra.run.dir=x", "train.resume=y", "env.pd.centre=standing"],
                               arm=["reward=reference_free", "env.pd.centre=reference_feedforward"])
    assert kept == ["train.total_frames=1e6"]       # the arm's own keys win over the command's
    assert arm_budget(["reward=reference", "train.total_frames=4e7"], 2_000_000) == 40_000_000
    assert arm_budget(["reward=reference"], 2_000_000) == 2_000_000


@pytest.mark.parametrize("sweep,jobs", [("ablation_rewards", 14), ("seeds", 5), ("ablation_terminations", 3),
                                        ("ablation_start_states", 9)])
def test_sweep_configs_compose(sweep, jobs, monkeypatch):
    """Every job of the sweep composes (the sweep's search path is relative to the repo root)."""
    from hydra import compose, initialize_config_dir
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from srbm.config import register_configs

    register_configs()
    monkeypatch.chdir(REPO)
    extra = [] if "train" in _default_groups() else ["+train=ppo"]
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(REPO / "sweeps"), version_base="1.3"):
            cfg = compose(config_name=sweep, overrides=extra, return_hydra_config=True)
            params = [f"{k}={v}" for k, v in cfg.hydra.sweeper.params.items()]
            batches = BasicSweeper.split_arguments(OverridesParser.create().parse_overrides(params), None)
            assert len(batches[0]) == jobs
            for job in batches[0]:
                c = compose(config_name=sweep, overrides=[*extra, *job])
                assert c.task == "train" and c.train.total_frames > 0
                if c.train.ablate_terms:
                    from srbm.rl.ablation import ablate
                    ablate(OmegaConf.to_container(c.reward, resolve=True), c.train.ablate_terms)   # real terms
    finally:
        GlobalHydra.instance().clear()
