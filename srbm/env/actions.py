"""What an action is an offset from (``env.pd.centre``): the PD set-points are
``centre + action_scale * action`` with the action clipped to [-1, 1].

* ``standing``: the nominal standing pose, fixed (the paper's "commanded joint PD set points"
  read as offsets around one pose; roadrunner's parametrization).
* ``reference``: the reference's retargeted joint angles at the end of the policy step (apex's
  ``ref_pos + action`` for its reference env), so a zero action follows the reference gait. It
  needs a library with full-body states; a synthetic provider falls back to ``standing``.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from srbm.registry import Registry

ACTION_CENTRES: Registry[Callable[..., np.ndarray]] = Registry("action centre")


@ACTION_CENTRES.register("standing")
def standing_centre(env, step_end_time: np.ndarray) -> np.ndarray:
    """(N, 10) the nominal standing pose's motor angles."""
    return np.broadcast_to(env.sim.nominal_motor, (env.num_envs, 10))


@ACTION_CENTRES.register("reference")
def reference_centre(env, step_end_time: np.ndarray) -> np.ndarray:
    """(N, 10) each robot's reference motor angles at ``step_end_time`` (its episode time)."""
    ref = env.reference_at(step_end_time)
    joint = ref.get("joint_qpos")
    if joint is None:
        raise ValueError("env.pd.centre=reference needs a reference library with full-body states "
                         "(rebuild it: python -m srbm library=<name> library.overwrite=true)")
    return joint[:, env.layout.motor_qpos]
