"""What an action is an offset from (``env.pd.centre``): the PD set-points are
``centre + action_scale * action`` with the action clipped to [-1, 1].

* ``standing``: the nominal standing pose, fixed (the paper's "commanded joint PD set points"
  read as offsets around one pose; roadrunner's parametrization).
* ``reference``: the reference's retargeted joint angles at the end of the policy step (apex's
  ``ref_pos + action`` for its reference env), so a zero action follows the reference gait. It
  needs a library with full-body states (the env refuses a provider without them).
* ``reference_feedforward``: ``reference`` plus ``tau / kp``, where ``tau`` are the
  quasi-static motor torques that hold the reference's ground reaction forces in the
  reference pose (:class:`srbm.fullbody.statics.Statics`, the torques of the feasibility
  verdict). A joint PD servo ``kp (target - q)`` sags by ``tau / kp`` under load: a stance knee
  of Cassie needs ~50-100 N m, ~0.5-1 rad of set-point error at the OSU gains, so with
  ``reference`` a zero action collapses the stance leg within a step. With the feed-forward the
  zero action produces the reference's support torques at the reference pose (beyond the paper).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from srbm.registry import Registry

ACTION_CENTRES: Registry[Callable[..., np.ndarray]] = Registry("action centre")

FEEDFORWARD_GRID = 64     # phases per reference period at which the static torques are tabulated


@ACTION_CENTRES.register("standing")
def standing_centre(env, step_end_time: np.ndarray) -> np.ndarray:
    """(N, motors) the nominal standing pose's motor angles."""
    return np.broadcast_to(env.sim.nominal_motor, (env.num_envs, env.num_motors))


def _reference_joints(env, ref: dict) -> np.ndarray:
    joint = ref.get("joint_qpos")
    if joint is None:
        raise ValueError(f"env.pd.centre={env.action_centre_name} needs a reference library with full-body "
                         "states (rebuild it: python -m srbm library=<name> library.overwrite=true)")
    return joint[:, env.layout.motor_qpos]


@ACTION_CENTRES.register("reference")
def reference_centre(env, step_end_time: np.ndarray) -> np.ndarray:
    """(N, motors) each robot's reference motor angles at ``step_end_time`` (its episode time)."""
    return _reference_joints(env, env.reference_at(step_end_time))


@ACTION_CENTRES.register("reference_feedforward")
def reference_feedforward_centre(env, step_end_time: np.ndarray) -> np.ndarray:
    """(N, motors) ``reference`` plus each robot's static support torques at that phase over kp."""
    ref = env.reference_at(step_end_time)
    joints = _reference_joints(env, ref)
    tables = _feedforward(env).tables(env.references(step_end_time))        # (N, G + 1, 10), N m
    u = np.asarray(ref.get("segment_phase", ref["phase"]), float) * FEEDFORWARD_GRID
    k = np.clip(np.floor(u).astype(int), 0, FEEDFORWARD_GRID - 1)
    frac = (u - k)[:, None]
    rows = np.arange(len(k))
    tau = (1 - frac) * tables[rows, k] + frac * tables[rows, k + 1]
    return joints + tau / env.pd_kp


def _feedforward(env) -> "FeedforwardTorques":
    """The env's torque tables, built on first use from its (unrandomized) model."""
    tables = getattr(env, "_feedforward_torques", None)
    if tables is None:
        tables = env._feedforward_torques = FeedforwardTorques(env.sim.base, env.robot.motors, env.robot)
    return tables


class FeedforwardTorques:
    """Static motor torques (the robot's motor order, N m) of each reference at ``FEEDFORWARD_GRID + 1``
    phases 0, 1/G, ..., 1, computed once per reference and kept (keyed by the reference object)."""

    def __init__(self, model, motor_names: list[str], robot=None) -> None:
        from srbm.fullbody.model import Kinematics
        from srbm.fullbody.statics import Statics

        self._statics = Statics(Kinematics(model, robot))
        order = {name: k for k, name in enumerate(self._statics.kin.motor_names)}
        missing = [n for n in motor_names if n not in order]
        if missing:
            raise ValueError(f"the model has no motor named {missing[0]!r}")
        self._order = np.array([order[n] for n in motor_names])
        self.limit = self._statics.kin.torque_limit[self._order]
        self._per_ref: dict[int, tuple[object, np.ndarray]] = {}
        self._stacked: tuple[tuple[int, ...], np.ndarray] | None = None

    def table(self, ref) -> np.ndarray:
        """(G + 1, motors) torques of one looped reference over one period."""
        hit = self._per_ref.get(id(ref))
        if hit is not None and hit[0] is ref:
            return hit[1]
        times = np.linspace(0.0, ref.period, FEEDFORWARD_GRID + 1)
        times[-1] = 0.0                                    # phase 1 is phase 0 of the next loop
        sample = ref.at(times)
        out = np.zeros((times.size, self._order.size))
        contact = np.asarray(sample["contact"], bool)
        stance = np.flatnonzero(contact.any(axis=1))
        tau = self._statics.motor_torques(np.asarray(sample["qpos"])[stance], np.asarray(sample["foot_force"])[stance],
                                          contact[stance])
        # a knot whose statics has no finite solution gets no feed-forward torque
        out[stance] = np.clip(np.nan_to_num(tau[:, self._order], nan=0.0), -self.limit, self.limit)
        if len(self._per_ref) > 64:
            self._per_ref.clear()
            self._stacked = None
        self._per_ref[id(ref)] = (ref, out)
        return out

    def tables(self, refs: list) -> np.ndarray:
        """(N, G + 1, motors) the tables of ``refs`` stacked (re-stacked only when ``refs`` change)."""
        key = tuple(id(r) for r in refs)
        if self._stacked is None or self._stacked[0] != key:
            self._stacked = (key, np.stack([self.table(r) for r in refs]))
        return self._stacked[1]
