"""``task=publish``: a small policy file that loads without pickle and evaluates like its run."""

from __future__ import annotations

import json

import pytest
import torch

from conftest import REPO, cassie_xml, run_cli

TINY = ["train.frames_per_iteration=256", "train.collector.workers=1", "train.collector.envs_per_worker=2",
        "train.sgd.seq_len=32", "train.sgd.batch_size=4", "train.sgd.epochs=1", "train.progress=false",
        "train.eval.every=0", "train.eval.speeds=[1.0]", "train.eval.steps=20", "train.eval.episodes=1",
        "train.rerun=false", "env.pd.centre=reference"]


def test_a_published_policy_is_small_plain_and_evaluates(reference_library, tmp_path):
    run = tmp_path / "run"
    common = [f"robot.mjcf={cassie_xml()}", f"reference.dir={reference_library}"]
    proc = run_cli("task=train", "train.total_frames=256", *TINY, *common, f"hydra.run.dir={run}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = tmp_path / "policies" / "p.pt"
    proc = run_cli("task=publish", f"checkpoint={run}", f"out={out}", *common, f"hydra.run.dir={tmp_path / 'pub'}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    full, small = (run / "checkpoint.pt").stat().st_size, out.stat().st_size
    assert small < 0.5 * full and small < 5e6
    state = torch.load(out, map_location="cpu", weights_only=True)    # no pickle needed
    assert not {"optimizer", "torch_rng", "metrics"} & set(state)
    assert state["published"]["env_steps"] == 256 and state["config"]["env"]["pd"]["centre"] == "reference"

    # evaluated from the command's env (which says standing), it acts around its own centre
    evals = {}
    for name, ckpt in (("run", run), ("published", out)):
        proc = run_cli("task=eval", f"checkpoint={ckpt}", "speed=1.0", *TINY[:-1], "env.pd.centre=standing",
                       *common, "randomization=none", f"hydra.run.dir={tmp_path / name}")
        assert proc.returncode == 0, proc.stderr[-3000:]
        evals[name] = json.loads((tmp_path / name / "summary.json").read_text())["results"][0]
    for key in ("mean_episode_length", "speed_error", "vx_error"):
        assert evals["run"][key] == evals["published"][key]


def test_publish_needs_both_paths(tmp_path):
    proc = run_cli("task=publish", f"checkpoint={tmp_path}", f"hydra.run.dir={tmp_path / 'pub'}")
    assert proc.returncode == 2 and "out=FILE.pt" in proc.stderr


def test_a_training_respects_rerun_off(reference_library, tmp_path, monkeypatch):
    """RERUN=off (Rerun's own switch): the training runs and says so, and writes no metrics.rrd."""
    monkeypatch.setenv("RERUN", "off")
    run = tmp_path / "run"
    tiny = [t for t in TINY if not t.startswith("train.rerun")]
    proc = run_cli("task=train", "train.total_frames=256", *tiny, f"robot.mjcf={cassie_xml()}",
                   f"reference.dir={reference_library}", f"hydra.run.dir={run}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Rerun is switched off" in proc.stderr and not (run / "metrics.rrd").exists()
    assert (run / "metrics.csv").is_file() and (run / "checkpoint.pt").is_file()


@pytest.mark.parametrize("name", ["run_reference", "run_reference_free", "run_reference_ff_paper", "run_reference_paper",
                                  "run_robust", "run_turn"])
def test_the_committed_running_policies_load_without_pickle_and_run(name, reference_library, tmp_path):
    """policies/*.pt stay loadable by the code (weights only), and the running policies (the
    reference-tracking one, fig. 7's arms, the robust and the turn fine-tunes) still run: randomized episodes at
    1 m/s on the paper's simulation setting last every step asked, near the commanded speed."""
    state = torch.load(REPO / "policies" / f"{name}.pt", map_location="cpu", weights_only=True)
    assert state["published"]["env_steps"] > 1_000_000, name
    steps = 80
    proc = run_cli("task=eval", f"checkpoint={REPO / 'policies' / f'{name}.pt'}", "speed=1.0", "env/sim=paper",
                   f"train.eval.steps={steps}", "train.eval.episodes=3", "train.eval.record=false",
                   f"robot.mjcf={cassie_xml()}", f"reference.dir={reference_library}",
                   f"hydra.run.dir={tmp_path / 'eval'}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads((tmp_path / "eval" / "summary.json").read_text())["results"][0]
    assert result["mean_episode_length"] == steps and result["speed_error"] < 0.2, result
