"""PPO with an LSTM policy for the Cassie running environment (paper §V).

Builders (each a registry compiled from a ``train.*`` sub-config, see :mod:`srbm.rl.schema`):
:func:`srbm.rl.models.make_models`, :func:`srbm.rl.loss.make_loss`,
:func:`srbm.rl.collector.make_collector`; the loop: :mod:`srbm.rl.trainer`; evaluation
rollouts: :mod:`srbm.rl.evaluate`; the paper's fig. 7 experiment: :mod:`srbm.rl.compare`.
"""
