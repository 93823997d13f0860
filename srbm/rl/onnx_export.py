"""A policy as ONNX: the deterministic actor with its observation normaliser and explicit LSTM state.

    python -m srbm task=publish checkpoint=policies/run_reference.pt out=policies/run_reference.onnx format=onnx

The graph is one policy step of ``N`` robots (``N`` is a dynamic axis):

======================  ==========================  =============================================
input / output          shape                       meaning
======================  ==========================  =============================================
``observation``         (N, obs_dim) float32        the env's observation, raw (the graph holds
                                                    the normaliser's mean, variance and clip)
``h``, ``c``            (layers, N, hidden) float32  the actor LSTM's state (zeros at an episode's
                                                    start); absent for a feed-forward actor
``action``              (N, motors) float32         the deterministic action in [-1, 1] units
                                                    (the distribution's mean, or its tanh), before
                                                    the env's clip
``h_next``, ``c_next``  (layers, N, hidden)         the state to feed back at the next step
======================  ==========================  =============================================

The ONNX file's metadata (``metadata_props``) holds the observation layout
(``env.observation.terms``, :mod:`srbm.env.observations`), the motors in action order, the action interface
(``env.pd``: the centre the actions offset and their scale, the PD gains) and where the policy
came from, as JSON, so a user without srbm can run it (policies/README.md shows how with
``onnxruntime``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch
from torch import nn

from srbm.io import atomic_write_bytes

OPSET = 18


class PolicyStep(nn.Module):
    """``observation -> action`` on the networks of ``models`` (a feed-forward actor)."""

    def __init__(self, models) -> None:
        super().__init__()
        self.norm = models.obs_norm
        self.lstm = models.actor_core.lstm
        self.head = models.actor_core.head
        self.scale = models.action_scale
        self.tanh = models.distribution[0].__name__ == "TanhNormal"

    def action(self, out: torch.Tensor) -> torch.Tensor:
        loc, _ = self.scale(out)
        return torch.tanh(loc) if self.tanh else loc

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return self.action(self.head(self.norm(observation)))


class RecurrentPolicyStep(PolicyStep):
    """``(observation, h, c) -> (action, h_next, c_next)`` (an LSTM actor)."""

    def forward(self, observation: torch.Tensor, h: torch.Tensor, c: torch.Tensor):
        y, (h_next, c_next) = self.lstm(self.norm(observation).unsqueeze(1), (h, c))
        return self.action(self.head(y[:, 0])), h_next, c_next


def policy_step(models) -> PolicyStep:
    return (RecurrentPolicyStep if models.actor_core.recurrent else PolicyStep)(models).eval()


def metadata(state: dict[str, Any], source: str) -> dict[str, str]:
    from srbm.env.observations import ObservationManager
    from srbm.robot_model import RobotModel

    env = (state.get("config") or {}).get("env") or {}
    robot = RobotModel.from_plain(env.get("robot"))   # None (a checkpoint from before robots were declared): the default
    return {
        "srbm_source": str(source),
        "srbm_env_steps": str(int(state.get("env_steps", 0))),
        "srbm_reward": str((state.get("reward") or {}).get("name")),
        "srbm_robot": robot.name,
        "srbm_action_joints": json.dumps(list(robot.motors)),
        "srbm_env_pd": json.dumps(env.get("pd"), default=str),
        "srbm_policy_hz": json.dumps((env.get("rates") or {}).get("policy_hz"), default=str),
        "srbm_observation_dim": str(int(state["obs_dim"])),
        "srbm_observation_layout": json.dumps([list(item) for item in ObservationManager(
            (env.get("observation") or {}).get("terms"), robot).layout]),
    }


def export_onnx(state: dict[str, Any], out: str | Path, source: str = "") -> Path:
    """Write the policy of ``state`` (a loaded checkpoint) to ``out`` as ONNX; returns the path."""
    import contextlib
    import io
    import logging
    import warnings

    from srbm.errors import ConfigError

    try:
        import onnx
        import onnxscript  # noqa: F401 - torch's ONNX exporter needs it
    except ImportError:
        raise ConfigError("writing ONNX needs the onnx extra: pip install 'srbm[onnx]' "
                          "(onnx, onnxscript, onnxruntime)") from None

    from srbm.rl.evaluate import policy_models

    step = policy_step(policy_models(state))
    n = 2
    robots = torch.export.Dim("robots", min=1, max=65_536)
    inputs: tuple[torch.Tensor, ...] = (torch.zeros(n, int(state["obs_dim"])),)
    names_in, names_out = ["observation"], ["action"]
    shapes: tuple[dict[int, Any], ...] = ({0: robots},)
    if isinstance(step, RecurrentPolicyStep):
        shape = (step.lstm.num_layers, n, step.lstm.hidden_size)
        inputs += (torch.zeros(shape), torch.zeros(shape))
        names_in += ["h", "c"]
        names_out += ["h_next", "c_next"]
        shapes += ({1: robots}, {1: robots})
    log = io.StringIO()
    loggers = [logging.getLogger(name) for name in ("onnx_ir", "onnxscript", "torch.onnx")]
    levels = [lg.level for lg in loggers]
    try:
        for lg in loggers:       # the exporter's progress chatter, not the user's business
            lg.setLevel(logging.ERROR)
        with torch.no_grad(), warnings.catch_warnings(), contextlib.redirect_stdout(log):
            warnings.simplefilter("ignore")
            program = torch.onnx.export(step, inputs, input_names=names_in, output_names=names_out,
                                        dynamic_shapes=shapes, opset_version=OPSET, dynamo=True, verbose=False)
    finally:
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)
    proto = program.model_proto
    for key, value in metadata(state, source).items():
        entry = proto.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.checker.check_model(proto)
    return atomic_write_bytes(Path(out).expanduser(), proto.SerializeToString())
