"""``task=publish out=<file>.onnx``: the policy as ONNX runs under onnxruntime like the PyTorch policy.

The published run_reference.pt is exported through the CLI, then one randomized 250-step
episode at 1 m/s (training sim, paper randomization) is driven by the ONNX policy (observation in,
action and LSTM state out, the state fed back); at every step the PyTorch policy (the networks'
own modules, from its own state) gets the same observation. Their actions must agree to 1e-5.
"""

from __future__ import annotations

import json

import numpy as np
import torch

from conftest import REPO, cassie_xml, run_cli

POLICY = REPO / "policies" / "run_reference.pt"


def test_the_onnx_policy_is_the_pytorch_policy_over_an_episode(reference_library, tmp_path):
    import onnx
    import onnxruntime as ort

    from srbm.config import compose
    from srbm.rl.checkpoint import load_checkpoint
    from srbm.rl.collector import env_factory
    from srbm.rl.evaluate import eval_env_configs, policy_env_config, policy_models
    from srbm.tasks.reference import load_provider
    from srbm.tasks.rl_config import rl_run

    out = tmp_path / "run_reference.onnx"
    common = [f"robot.mjcf={cassie_xml()}", f"reference.dir={reference_library}"]
    proc = run_cli("task=publish", f"checkpoint={POLICY}", f"out={out}", *common, f"hydra.run.dir={tmp_path / 'pub'}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "published" in proc.stdout and out.stat().st_size < 5e6

    proto = onnx.load(str(out))
    meta = {p.key: p.value for p in proto.metadata_props}
    state = load_checkpoint(POLICY)
    assert int(meta["srbm_observation_dim"]) == state["obs_dim"]
    assert json.loads(meta["srbm_env_pd"])["centre"] == state["config"]["env"]["pd"]["centre"]
    session = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    assert [i.name for i in session.get_inputs()] == ["observation", "h", "c"]

    cfg = compose(["task=eval", *common])
    run = rl_run(cfg)
    env_cfg, rand_cfg = eval_env_configs(policy_env_config(run.env, state), run.randomization, 1.0, True)
    factory = env_factory(env_cfg, state["reward"], rand_cfg, load_provider(cfg), run.mjcf, state["model_config"],
                          termination_cfg=run.termination)
    env = factory(num_envs=1, seed=3, seed_torch=False).base_env
    models = policy_models(state)
    core = models.actor_core
    obs = env.reset_arrays()["observation"]
    torch_state = core.zero_state(1)
    h, c = (s.numpy() for s in core.zero_state(1))
    worst, steps = 0.0, 0
    with torch.no_grad():
        for _ in range(250):
            out_t, torch_state = core.step(models.obs_norm(torch.from_numpy(obs)), torch_state)
            action_t = models.deterministic_action(models.dist(out_t)).numpy()
            action, h, c = session.run(None, {"observation": obs, "h": h, "c": c})
            worst = max(worst, float(np.max(np.abs(action - action_t))),
                        float(np.max(np.abs(h - torch_state[0].numpy()))), float(np.max(np.abs(c - torch_state[1].numpy()))))
            step = env.step_arrays(action)
            steps += 1
            if step["done"].any():
                break
            obs = step["observation"]
    assert steps == 250, f"the ONNX-driven episode ended after {steps} steps"
    assert worst < 1e-5, worst

    # the committed policies/run_reference.onnx is this export (same outputs on random inputs)
    committed = ort.InferenceSession(str(REPO / "policies" / "run_reference.onnx"), providers=["CPUExecutionProvider"])
    rng = np.random.default_rng(0)
    feed = {"observation": rng.normal(size=(5, state["obs_dim"])).astype(np.float32),
            "h": (0.1 * rng.normal(size=(2, 5, 128))).astype(np.float32),
            "c": (0.1 * rng.normal(size=(2, 5, 128))).astype(np.float32)}
    for fresh, kept in zip(session.run(None, feed), committed.run(None, feed)):
        np.testing.assert_allclose(kept, fresh, atol=1e-6, rtol=0)
