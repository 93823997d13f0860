"""PPO with an LSTM policy for the Cassie running environment (paper §V), on plain data.

Everything here takes an :class:`srbm.rl.inputs.RLRun` (the composed config as plain dicts and
the :mod:`srbm.rl.schema` dataclasses, built once by ``srbm.tasks``) or parts of it, and returns
results; it reads no Hydra config and writes no summary.json.

Builders (each a registry compiled from a ``train.*`` sub-config, see :mod:`srbm.rl.schema`):
:func:`srbm.rl.models.make_models`, :func:`srbm.rl.loss.make_loss`,
:func:`srbm.rl.collector.make_collector` (with :func:`~srbm.rl.collector.sync_weights`); the
loop: :mod:`srbm.rl.trainer` with :mod:`~srbm.rl.ppo_update`, :mod:`~srbm.rl.resume`,
:mod:`~srbm.rl.interrupts`, :mod:`~srbm.rl.ablation`, :mod:`~srbm.rl.checkpoint`,
:mod:`~srbm.rl.metrics`; evaluation rollouts: :mod:`srbm.rl.evaluate`, :mod:`srbm.rl.eval_episodes`;
the paper's fig. 7 aggregation: :mod:`srbm.rl.compare`.
"""
