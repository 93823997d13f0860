"""The running environment of a biped (paper section V) as a batched TorchRL ``EnvBase``.

One instance simulates ``num_envs`` robots in one process (batch size ``[num_envs]``, one batched
policy call per step); it also runs inside ``ParallelEnv`` workers and collectors.

Control: one action per motor of the robot (``env.robot``; 10 for Cassie), clipped to [-1, 1] -> joint set-points ``centre + action_scale * a``
around ``env.pd.centre`` (:mod:`srbm.env.actions`: the nominal standing pose, or the reference's
retargeted joint angles at the end of the step), tracked by a joint PD servo at the simulation rate with the
motor torque limits, for ``1 / (env.sim.timestep * policy_hz)`` substeps per policy step (50 at
the paper's 0.5 ms, 25 at the fast 1 ms; ``env.sim`` also sets MuJoCo's solver and iterations).

Observation (``"observation"``, float32): the declared terms of ``env.observation.terms``
(:mod:`srbm.env.observations`; :attr:`LocomotionEnv.obs_slices`); the paper's layout,
``conf/env/observation/paper.yaml``, is for Cassie 44 numbers::

    [0:4]   pelvis orientation, quaternion w x y z (world frame, w >= 0)
    [4:7]   pelvis angular velocity, pelvis frame (rad/s)
    [7:10]  left foot point - pelvis origin, pelvis frame (m)   ("estimated foot positions")
    [10:13] right foot point - pelvis origin, pelvis frame (m)
    [13:23] motor (actuated joint) positions, rad: L hip roll, hip yaw, hip pitch, knee, foot,
            then R the same
    [23:33] motor velocities, rad/s, same order
    [33:37] unactuated joint positions: L shin, L tarsus, R shin, R tarsus (rad)
    [37:41] unactuated joint velocities, same order (rad/s)
    [41]    commanded speed (m/s)
    [42:44] clock: sin(2 pi phase), cos(2 pi phase), phase in [0, 1) of the looped reference

Sensor noise: ``observation.noise`` adds zero-mean Gaussian noise of a stated standard deviation
to named blocks of the observation, drawn from each robot's generator. Actuation delay:
``action_latency`` (s) holds the previous step's set-points for that long into each step.
Uneven ground: ``terrain.enabled`` makes the floor a height field, shaped at each reset by a
``terrain`` event and placed with its origin at the robot's start (:mod:`srbm.env.terrain`).

Episode: ``episode_steps`` (250) policy steps, then ``truncated``. At each reset a robot
(1) applies the ``reset`` randomization terms, (2) draws its commanded speed uniformly from
``command.speed_range`` (default: the provider's range) unless ``command.speed`` fixes it, and
takes ``provider.reference(speed)`` (a :class:`~srbm.looped_reference.LoopedReference`) for the whole
episode unless the commanded speed changes (3) starts at a reference phase uniform in [0, 1) (``init.random_phase``) in the state that
``init.mode`` picks (:mod:`srbm.env.start_states`): ``reference`` (default) the retargeted
full-body Cassie state of the reference at that phase, ``standing`` the nominal standing pose
under the reference CoM, or a ``mixture``; with uniform joint and velocity noise. The commanded
speed changes mid-episode when an ``interval`` event asks (``speed_step`` in a scenario,
``speed_changes`` in training): it then moves to the new goal at ``command.rate`` and the
reference follows it, with the gait phase and the CoM path kept (:mod:`srbm.env.commands`); with
``command.transitions`` the TO's joined speed change is spliced in instead
(:mod:`srbm.env.speed_changes`).

Termination (``terminated``, with ``"termination_reason"`` = index in
:attr:`LocomotionEnv.termination_reasons`, 0 ``none``): the declared terms of the ``termination``
config (:mod:`srbm.env.terminations`; default ``conf/termination/roadrunner.yaml``, whose reason
names are :data:`TERMINATION_REASONS`). A diverged simulation (also flagged in ``"diverged"``)
gets reward 0 and its observation is zeroed where not finite.

Rewards: :mod:`srbm.env.rewards`; each active term's contribution is in
``("reward_terms", name)``. Randomization: :mod:`srbm.env.randomization`.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections import OrderedDict
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDict
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from srbm.env.actions import ACTION_CENTRES
from srbm.env.commands import SpeedCommands
from srbm.env.events import EVENT_TERMS
from srbm.env.observations import ObservationManager
from srbm import rotations as quat
from srbm.env.path import reference_path
from srbm.env.randomization import RandomizationManager
from srbm.env.start_states import START_STATES, reference_has_fullbody
from srbm.env.terrain import Terrain
from srbm.env.turns import TURN_REFERENCES, Segment, TurnCommands, TurnLibraries, lead_mode, lead_phase, place, rotate_xy
from srbm.env.rewards import RewardManager
from srbm.env.speed_changes import SpeedChangeLibraries
from srbm.env.robot import RobotLayout, build_model, foot_site_point
from srbm.env.schema import EnvConfig
from srbm.errors import ConfigError
from srbm.robot_model import RobotModel, env_robot_model, load_spec, resolve_mjcf
from srbm.env.sim import BatchedRobot, StepState, configure_sim
from srbm.env.terminations import TerminationManager, default_config
from srbm.looped_reference import ReferenceBatch

TERMINATION_REASONS = ("none", "diverged", "fallen", "pelvis_low", "tilted", "low_reward")   # the default's


def _check_fullbody_needs(provider, init_mode: str, centre: str) -> None:
    """A start on the reference (``env.init.mode`` reference or mixture) and actions centred on it
    (``env.pd.centre`` reference*) need the reference's full-body states: a ValueError when the
    provider has none (a library built with ``fullbody.enabled=false``, a synthetic reference)."""
    needs = [s for s in (f"env.init.mode={init_mode}" if init_mode != "standing" else "",
                         f"env.pd.centre={centre}" if centre != "standing" else "") if s]
    if needs and not reference_has_fullbody(provider):
        raise ValueError(f"{' and '.join(needs)} need a reference with full-body states, and "
                         f"{type(provider).__name__} has none: pass env.init.mode=standing env.pd.centre=standing, "
                         "or a library built with its full-body step (fullbody.enabled=true)")


def as_config(schema, cfg):
    """``cfg`` (a dict, DictConfig or dataclass) merged onto its schema and validated there (a
    misspelt key or a wrong type fails), back as an instance of the schema's dataclass: plain
    typed data, read every step without OmegaConf's overhead."""
    if isinstance(cfg, schema):
        return copy.deepcopy(cfg)
    base = OmegaConf.structured(schema)
    if cfg is not None:
        if dataclasses.is_dataclass(cfg):
            cfg = OmegaConf.structured(cfg)
        elif isinstance(cfg, DictConfig):
            # resolved where it was composed: its interpolations (env.robot: the composed robot's
            # description) point outside the node
            cfg = OmegaConf.to_container(cfg, resolve=True)
        base = OmegaConf.merge(base, cfg)
    return OmegaConf.to_object(base)


def _per_motor(values, name: str, motors: int, robot: RobotModel) -> np.ndarray:
    """One value per motor: ``motors`` values, or half as many for the left leg, mirrored;
    ``values`` None: the robot description's (``robot.model.pd``)."""
    if values is None:
        values = robot.pd.get(name)
        if values is None:
            raise ConfigError(f"env.pd.{name} is not set, and the {robot.name} description has no model.pd.{name}")
    values = np.asarray(list(values), float)
    if motors % 2 == 0 and values.shape == (motors // 2,):
        return np.concatenate([values, values])
    if values.shape == (motors,):
        return values
    raise ConfigError(f"env.pd.{name} (or robot.model.pd.{name}) needs {motors // 2} values (per leg, mirrored) "
                      f"or {motors}, got {values.size}")


class LocomotionEnv(EnvBase):
    """Batched running environment of the robot ``env.robot`` describes; see the module docstring."""

    event_terms = EVENT_TERMS      # the randomization events this env's simulator can apply

    def __init__(self, env_cfg, reward_cfg, randomization_cfg, provider, *, termination_cfg=None, mjcf=None,
                 model=None, num_envs: int = 1, seed: int = 0, device="cpu") -> None:
        super().__init__(device=device, batch_size=torch.Size([int(num_envs)]))
        self.cfg = as_config(EnvConfig, env_cfg)
        self.robot = env_robot_model(self.cfg.robot, self.cfg.name)
        self.provider = provider
        self.num_envs = int(num_envs)
        cfg = self.cfg

        terrain = Terrain.from_config(cfg.terrain) if cfg.terrain.enabled else None
        if terrain is not None:
            if model is not None:
                raise ValueError("env.terrain builds its own model from robot.mjcf: pass mjcf, not model")
            path = resolve_mjcf(mjcf, self.robot)
            if path is None:
                raise ValueError(f"env.terrain needs a model file (robot.mjcf or {self.robot.env_var}), not Menagerie's")
            model = terrain.build(load_spec(path, self.robot))
        model = build_model(mjcf, self.robot) if model is None else copy.deepcopy(model)
        simc = cfg.sim
        substeps = 1.0 / (float(simc.timestep) * float(cfg.rates.policy_hz))
        if abs(substeps - round(substeps)) > 1e-6:
            raise ValueError(f"1 / (env.sim.timestep * env.rates.policy_hz) = {substeps:g} is not a whole number "
                             "of substeps")
        configure_sim(model, solver=str(simc.solver), iterations=int(simc.iterations),
                      ls_iterations=int(simc.ls_iterations), timestep=float(simc.timestep),
                      tolerance=float(simc.tolerance), integrator=str(simc.integrator))
        self.dt_sim = model.opt.timestep
        self.layout = RobotLayout.from_model(model, self.robot)
        self.terrain = terrain
        self.num_motors = motors = len(self.layout.motor_actuator)
        self.pd_kp = _per_motor(cfg.pd.kp, "kp", motors, self.robot)
        # the point foot in the foot body's frame: the env's own, else the robot's foot sites'
        self.foot_point = (foot_site_point(model, self.layout).tolist() if cfg.observation.foot_point is None
                           else [float(v) for v in cfg.observation.foot_point])
        self.sim = self._make_sim(model, kp=self.pd_kp, kd=_per_motor(cfg.pd.kd, "kd", motors, self.robot),
                                  substeps=int(round(substeps)))
        self.sim.terrain = terrain
        latency = float(cfg.action_latency) / self.dt_sim
        if not (abs(latency - round(latency)) < 1e-6 and 0 <= round(latency) < self.sim.base_substeps):
            raise ValueError(f"env.action_latency={cfg.action_latency} s must be a whole number of physics steps "
                             f"({self.dt_sim:g} s) below one policy step")
        self.sim.latency_substeps = int(round(latency))
        self.observations = ObservationManager(cfg.observation.terms, self.robot, cfg.observation.noise)
        self.action_scale = _per_motor(cfg.pd.action_scale, "action_scale", motors, self.robot)
        centre = str(cfg.pd.centre)
        _check_fullbody_needs(provider, str(cfg.init.mode), centre)
        self.action_centre_name = centre
        self._action_centre = ACTION_CENTRES.get(centre)
        self.policy_dt = 1.0 / float(cfg.rates.policy_hz)
        # reward, termination and randomization configs: plain declared terms, built (and their
        # params checked against their functions) by the term managers
        self.rewards = RewardManager(reward_cfg, self.robot)
        self.termination_cfg = default_config() if termination_cfg is None else termination_cfg
        self.terminations = TerminationManager(self.termination_cfg, self.robot)
        self.randomization = RandomizationManager(randomization_cfg, self.robot, registry=self.event_terms)
        self._has_interval_events = self.randomization.has("interval")
        self.turn_libraries = TurnLibraries(cfg.turns.libraries)
        self._turns_cfg = cfg.turns
        if cfg.turns.reference not in TURN_REFERENCES:
            raise ConfigError(f"env.turns.reference={cfg.turns.reference!r}: one of {', '.join(TURN_REFERENCES)}")
        if not float(cfg.turns.periods) > 0:
            raise ConfigError(f"env.turns.periods={cfg.turns.periods}: a turn lasts a positive number of running periods")
        if cfg.turns.speed_range is not None and (len(cfg.turns.speed_range) != 2
                                                  or float(cfg.turns.speed_range[0]) > float(cfg.turns.speed_range[1])):
            raise ConfigError(f"env.turns.speed_range={list(cfg.turns.speed_range)}: [low, high] m/s")
        self._check_turn_angles()
        self.episode_steps = int(cfg.episode_steps)
        self.clock_smoothing = float(cfg.clock_smoothing)
        # the settings read every step / reset (typed dataclasses: srbm/env/schema.py)
        self._init = cfg.init
        self._command = cfg.command

        n = self.num_envs
        self.commands = SpeedCommands(n, rate=float(cfg.command.rate), quantum=float(cfg.command.quantum),
                                      speed_range=self.speed_range)
        self.speed_changes = SpeedChangeLibraries(cfg.command.transitions)
        if not float(cfg.command.transition_min) > 0:
            raise ConfigError(f"env.command.transition_min={cfg.command.transition_min}: a speed change of at least "
                              "a positive number of m/s")
        self._changing = np.zeros(n, bool)   # from a speed change's request to its end (srbm.env.speed_changes)
        self._change = [None] * n            # the change under way: (from, to, start, end) speeds (m/s) and times (s)
        self.speed_change_log: list[list[dict]] = [[] for _ in range(n)]   # each accepted speed change
        self._speed = np.zeros(n)           # the speed of each robot's reference: the commanded speed told
        self._ref_offset = np.zeros((n, 3))  # the shift that keeps the CoM path across a reference switch
        self._ref_yaw = np.zeros(n)          # the rotation of the reference about z (its heading frame, after turns)
        self._phase0 = np.zeros(n)           # gait phase = (phase0 + cycles * the reference's phase) mod 1
        self._cycles = np.ones(n)
        self._segment: list[Segment | None] = [None] * n   # the current segment, when a turn is
        self._pending: list[list[Segment]] = [[] for _ in range(n)]   # scheduled segments (srbm.env.turns)
        self._turning = np.zeros(n, bool)    # from a turn's request to its end
        self._target_heading = np.zeros(n)   # the commanded heading (rad): the path's after the last turn
        self.turns = TurnCommands(n, self.request_turn)
        self.turn_log: list[list[dict]] = [[] for _ in range(n)]   # each accepted turn: times, angle, target
        self._path = np.zeros((n, 3))        # each robot's reference path: x0, y0 (m), heading (rad) (srbm.env.path)
        self._t0 = np.zeros(n)
        self._time = np.zeros(n)
        self._steps = np.zeros(n, dtype=int)
        self._prev_action = np.zeros((n, self.num_motors))
        self._inertia = np.zeros((n, 3, 3))   # each robot's SRBM inertia J (its reference's)
        self._refs: list[Any] = [None] * n
        self._ref_cache: OrderedDict[float, Any] = OrderedDict()
        self._ref_batch = None
        noisy = self.robot.init_noise_joints if cfg.init.noisy_joints is None else cfg.init.noisy_joints
        unknown = [j for j in noisy if j not in self.layout.joint_qpos]
        if unknown:
            raise ConfigError(f"env.init.noisy_joints: the {self.robot.name} has no hinge or slide joint {unknown} "
                              f"(it has {', '.join(sorted(self.layout.joint_qpos))})")
        self._noisy_qpos = np.array([self.layout.joint_qpos[j] for j in noisy], dtype=int)
        self.last_state: StepState | None = None
        self.last_reward_values: dict[str, np.ndarray] = {}   # each term's raw value at the last step
        self.last_termination_flags: dict[str, np.ndarray] = {}   # each termination term's flags at the last step
        self._make_specs()
        self._set_seed(seed)
        for i in range(n):
            self.randomization.apply("startup", self.sim, i, self._rngs[i])
        for i in range(n):
            self._reset_robot(i)
        # evaluate every term once on a start state: a bad term parameter fails here
        probe = self._state(self._prev_action, self._prev_action)
        self.observations.check(self, probe)
        probe.diverged, probe.reward, probe.steps = np.zeros(n, bool), np.ones(n), self._steps.copy()
        self.terminations.compute(probe)

    def _make_sim(self, model, *, kp: np.ndarray, kd: np.ndarray, substeps: int):
        """The batch of simulated robots (MuJoCo's :class:`BatchedRobot`; another backend
        overrides this, e.g. :class:`srbm.env.jiminy_sim.JiminyLocomotionEnv`)."""
        return BatchedRobot(model, self.layout, self.num_envs, kp=kp, kd=kd, substeps=substeps,
                            foot_point=self.foot_point,
                            max_joint_velocity=float(self.cfg.sim.max_joint_velocity))

    @property
    def termination_reasons(self) -> tuple[str, ...]:
        """Names of the ``"termination_reason"`` codes (0: ``none``)."""
        return self.terminations.reasons

    # ------------------------------------------------------------------ specs
    def _make_specs(self) -> None:
        n = self.num_envs
        shape = torch.Size([n])
        terms = Composite({name: Unbounded(shape=(n, 1), dtype=torch.float32, device=self.device)
                           for name in self.rewards.names}, shape=shape, device=self.device)
        self.observation_spec = Composite(
            observation=Unbounded(shape=(n, self.observations.size), dtype=torch.float32, device=self.device),
            reward_terms=terms,
            diverged=Categorical(2, shape=(n, 1), dtype=torch.bool, device=self.device),
            termination_reason=Categorical(len(self.termination_reasons), shape=(n, 1), dtype=torch.int64,
                                           device=self.device),
            shape=shape, device=self.device)
        self.action_spec = Bounded(low=-1.0, high=1.0, shape=(n, self.num_motors), dtype=torch.float32,
                                   device=self.device)
        self.reward_spec = Unbounded(shape=(n, 1), dtype=torch.float32, device=self.device)
        self.done_spec = Composite(
            done=Categorical(2, shape=(n, 1), dtype=torch.bool, device=self.device),
            terminated=Categorical(2, shape=(n, 1), dtype=torch.bool, device=self.device),
            truncated=Categorical(2, shape=(n, 1), dtype=torch.bool, device=self.device),
            shape=shape, device=self.device)

    def _set_seed(self, seed: int | None) -> None:
        seq = np.random.SeedSequence(seed)
        self._rngs = [np.random.default_rng(s) for s in seq.spawn(self.num_envs)]

    # ------------------------------------------------------------------ references
    @property
    def speed_range(self) -> tuple[float, float]:
        rng = self._command.speed_range
        if rng is not None:
            return float(rng[0]), float(rng[1])
        lo, hi = self.provider.speed_range
        return float(lo), float(hi)

    def _draw_speed(self, rng: np.random.Generator) -> float:
        """A commanded speed: ``command.speed``, else uniform in the speed range, or with probability
        ``command.focus_fraction`` in ``command.focus_range`` (drawn only when it is set, so a
        configuration without it keeps its random stream)."""
        command = self._command
        if command.speed is not None:
            return float(command.speed)
        lo, hi = self.speed_range
        focus = getattr(command, "focus_range", None)
        if focus is not None and rng.uniform() < float(command.focus_fraction):
            lo, hi = float(focus[0]), float(focus[1])
        return float(rng.uniform(lo, hi))

    def _reference(self, speed: float):
        key = float(speed)
        ref = self._ref_cache.get(key)
        if ref is None:
            ref = self.provider.reference(key)
            self._ref_cache[key] = ref
            if len(self._ref_cache) > 64:
                self._ref_cache.popitem(last=False)
        return ref

    def _active(self, times: np.ndarray):
        """Each robot's segment at episode ``times`` (N,): refs, t0, yaw, offset, phase0, cycles and
        the segments themselves (None: the current running reference)."""
        refs, t0, yaw, off = list(self._refs), self._t0.copy(), self._ref_yaw.copy(), self._ref_offset.copy()
        phase0, cycles, segs = self._phase0.copy(), self._cycles.copy(), list(self._segment)
        for i, pending in enumerate(self._pending):
            for seg in pending:
                if times[i] >= seg.start - 1e-9:
                    refs[i], t0[i], yaw[i], off[i] = seg.ref, seg.t0, seg.yaw, seg.offset
                    phase0[i], cycles[i], segs[i] = seg.phase0, seg.cycles, seg
        return refs, t0, yaw, off, phase0, cycles, segs

    def _batch(self, refs: list):
        key = tuple(id(r) for r in refs)
        if self._ref_batch is None or self._ref_batch[0] != key:   # rebuilt only when some reference changed
            unique: dict[int, int] = {}
            kept, which = [], []
            for ref in refs:
                if id(ref) not in unique:
                    unique[id(ref)] = len(kept)
                    kept.append(ref)
                which.append(unique[id(ref)])
            self._ref_batch = (key, ReferenceBatch(kept, self.clock_smoothing), np.asarray(which))
        return self._ref_batch[1], self._ref_batch[2]

    def reference_at(self, times: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Each robot's reference at its episode time (or at ``times`` (N,)), stacked (N, ...),
        in the world: its segment's reference rotated and shifted into place
        (:func:`srbm.env.turns.place`). Besides the reference's keys: ``phase`` is the gait phase
        (a turn's counts its steps as running's), ``segment_phase`` the reference's own,
        ``turn_progress`` a turn's phase (0 outside turns) and ``heading`` the heading frame's yaw."""
        times = self._time if times is None else np.asarray(times, float)
        refs, t0, yaw, off, phase0, cycles, segs = self._active(times)
        batch, which = self._batch(refs)
        out = batch.at(t0 + times, which)
        if np.any(yaw != 0.0):
            out = place(out, yaw, off)
        else:
            out["p"] = out["p"] + off
            out["foot_pos"] = out["foot_pos"] + off[:, None, :]
        raw = out["phase"]
        out["segment_phase"] = raw
        turning = np.array([s is not None and s.angle != 0.0 for s in segs])
        spliced = np.array([s is not None and s.spliced for s in segs])
        heading = yaw.copy()
        progress = np.where(turning, raw, 0.0)
        if spliced.any():
            out["phase"] = np.where(spliced, np.mod(phase0 + cycles * raw, 1.0), raw)
            for i in np.flatnonzero(turning):
                if segs[i].heading_only:        # running turned at once: the heading is its placement's
                    progress[i] = min(max((times[i] - segs[i].start) / segs[i].duration, 0.0), 1.0)
                    continue
                d = float(quat.yaw(out["q"][i])) - yaw[i] - segs[i].yaw0_local
                heading[i] = yaw[i] + quat.wrap_angle(d)
        out["turn_progress"] = progress
        out["heading"] = heading
        self._active_segments = segs
        return out

    def references(self, times: np.ndarray | None = None) -> list[Any]:
        """Each robot's reference (at its episode time, or at ``times`` (N,): a scheduled turn's or
        running's after it where they have begun)."""
        return list(self._refs) if times is None else self._active(np.asarray(times, float))[0]

    def _follow_commands(self) -> None:
        """Advance the commanded speeds by one step; switch the reference of every robot whose
        reference speed changed (:mod:`srbm.env.commands`), or splice in a speed change
        (:mod:`srbm.env.speed_changes`). A turning robot's command is frozen; a changing one's
        follows its change."""
        step = self.sim.substeps * self.dt_sim
        if self.speed_changes:
            for i in np.flatnonzero(self.commands.moving & ~self._turning & ~self._changing):
                self.request_speed_change(int(i))
        self.commands.advance(np.where(self._turning | self._changing, 0.0, step))
        for i in range(self.num_envs):
            if self._changing[i]:
                self._follow_change(i, float(self._time[i] + np.broadcast_to(step, self._time.shape)[i]))
                continue
            speed = self.commands.reference_speed(i)
            if speed != self._speed[i] and not self._turning[i]:
                self._switch_reference(i, speed)

    # ------------------------------------------------------------------ speed changes (srbm.env.speed_changes)
    def request_speed_change(self, i: int) -> bool:
        """Splice the speed change towards robot ``i``'s goal in (:mod:`srbm.env.speed_changes`):
        True when it is scheduled; False (the goal is ramped to) for a change of
        ``env.command.transition_min`` or less, a goal with no end speed on the way to it, or a speed
        outside the libraries' start speeds."""
        v, goal = float(self._speed[i]), float(self.commands.goal[i])
        end = self.speed_changes.toward(v, goal)
        if end is None or abs(end - v) <= float(self._command.transition_min) or not self.speed_changes.covers(end, v):
            return False
        change = self.speed_changes.reference(end, v)
        run, yaw = self._refs[i], float(self._ref_yaw[i])
        phi = lead_phase(run, change.traj)
        start, p_start = self._next_touch_down(i, phi)
        start = float(start)
        offset = p_start - quat.rotate_z(change.traj.p[0], yaw)
        seg_change = Segment(ref=change, start=start, t0=-start, yaw=yaw, offset=offset, phase0=phi,
                             cycles=len(change.traj.modes) / len(run.traj.modes), speed_change=True)
        after = self._reference(end)
        finish = start + float(change.period)
        clock_after = (1.0 + phi) * after.period
        p_end = quat.rotate_z(change.traj.p[-1], yaw) + offset
        after_off = p_end - quat.rotate_z(after.com_position(clock_after), yaw)
        seg_after = Segment(ref=after, start=finish, t0=clock_after - finish, yaw=yaw, offset=after_off,
                            path=self._running_path(after, yaw, after_off))
        self._pending[i] = [seg_change, seg_after]
        self._changing[i] = True
        self._change[i] = (v, end, start, finish)
        self.speed_change_log[i].append({"requested": float(self._time[i]), "start": float(start),
                                         "end": float(finish), "from": v, "to": end, "goal": goal})
        return True

    def _follow_change(self, i: int, t: float) -> None:
        """The commanded speed of a changing robot at episode time ``t`` (the end of this policy
        step, as the ramp's): its speed until the change starts, then linear to the end speed over it."""
        v, end, start, finish = self._change[i]
        s = min(max((t - start) / (finish - start), 0.0), 1.0)
        self._speed[i] = v + (end - v) * s

    def _finish_change(self, i: int) -> None:
        """Robot ``i``'s change is over: it runs at the end speed, from where the goal (if it
        differs) is ramped to."""
        end = self._change[i][1]
        self._speed[i] = end
        self.commands.speed[i] = end
        self._changing[i] = False
        self._change[i] = None

    def _switch_reference(self, i: int, speed: float) -> None:
        """Robot ``i`` onto the reference at ``speed`` at its current time: the same loop and phase,
        the CoM continuing horizontally where the old reference's was."""
        old = self._refs[i]
        clock = self._t0[i] + self._time[i]
        loops = np.floor(clock / old.period)
        phase = clock / old.period - loops
        new = self._reference(speed)
        t0 = (loops + phase) * new.period - self._time[i]
        yaw = self._ref_yaw[i]
        p_old = rotate_xy(yaw, old.com_position(clock)) + self._ref_offset[i, :2]
        p_new = rotate_xy(yaw, new.com_position(t0 + self._time[i]))
        self._ref_offset[i, :2] = p_old - p_new
        self._t0[i] = t0
        self._speed[i] = speed
        self._refs[i] = new

    # ------------------------------------------------------------------ turns (srbm.env.turns)
    def _check_turn_angles(self) -> None:
        """Every turn event's angles have a library (env.turns.libraries; without a turn reference:
        are a turn, :meth:`_check_heading_angle`): a ConfigError otherwise."""
        from srbm.env.turns import command_mix, random_turns, turn

        check = self._check_heading_angle if self._turns_cfg.reference == "heading" else self.turn_libraries.check
        for term in self.randomization.terms:
            if term.func is turn:
                check(float(term.params.get("angle", 90.0)))
            elif term.func is random_turns or term.func is command_mix:
                for angle in term.params.get("angles", (90.0, -90.0)):
                    check(float(angle))

    @staticmethod
    def _check_heading_angle(angle: float) -> None:
        if not 1e-6 < abs(float(angle)) < 360.0:
            raise ConfigError(f"turn angle {float(angle):g} deg: a turn turns, by less than a full circle")

    def request_turn(self, i: int, angle: float) -> str | None:
        """Schedule robot ``i``'s turn by ``angle`` degrees (:mod:`srbm.env.turns`): None when
        accepted, else why not (``"turning"``, ``"speed"``); an angle without a library is a ConfigError."""
        if self._turns_cfg.reference == "heading":
            return self._request_heading_turn(i, angle)
        libs = self.turn_libraries
        libs.check(angle)
        if self._turning[i]:
            return "turning"
        if self._changing[i]:
            return "changing speed"
        speed = float(self._speed[i])
        lo, hi = libs.speed_range(angle)
        if not lo - 1e-9 <= speed <= hi + 1e-9:
            return "speed"
        turn = libs.reference(angle, min(max(speed, lo), hi))
        run, yaw = self._refs[i], float(self._ref_yaw[i])
        phi = lead_phase(run, turn.traj)
        start, p_start = self._next_touch_down(i, phi)
        turn_off = p_start - quat.rotate_z(turn.traj.p[0], yaw)
        path = self._path[i].copy()
        seg_turn = Segment(ref=turn, start=start, t0=-start, yaw=yaw, offset=turn_off, phase0=phi,
                           cycles=len(turn.traj.modes) / len(run.traj.modes), angle=math.radians(angle),
                           yaw0_local=float(quat.yaw(turn.traj.q[0])), path_rel=path[:2] - p_start[:2],
                           path_heading0=float(path[2]))
        end = start + turn.period
        new_yaw = yaw + math.radians(angle)
        clock_after = (1.0 + phi) * run.period
        p_end = quat.rotate_z(turn.traj.p[-1], yaw) + turn_off
        after_off = p_end - quat.rotate_z(run.com_position(clock_after), new_yaw)
        after_path = self._running_path(run, new_yaw, after_off)
        seg_after = Segment(ref=run, start=end, t0=clock_after - end, yaw=new_yaw, offset=after_off,
                            path=after_path)
        self._schedule_turn(i, [seg_turn, seg_after], angle, speed)
        return None

    def _next_touch_down(self, i: int, phi: float) -> tuple[float, np.ndarray]:
        """The episode time of robot ``i``'s next running phase ``phi`` (its lead foot's
        touch-down) and its reference CoM there, in the world."""
        run, yaw = self._refs[i], float(self._ref_yaw[i])
        clock = self._t0[i] + self._time[i]
        start_clock = (math.ceil(clock / run.period - phi - 1e-9) + phi) * run.period
        return start_clock - self._t0[i], quat.rotate_z(run.com_position(start_clock), yaw) + self._ref_offset[i]

    @staticmethod
    def _running_path(run, yaw: float, offset: np.ndarray) -> np.ndarray:
        """The path (x0, y0, heading) of running reference ``run`` placed by ``yaw`` and ``offset``."""
        local = reference_path(run)
        return np.array([*(rotate_xy(yaw, local[:2]) + offset[:2]), yaw + local[2]])

    def _schedule_turn(self, i: int, segments: list[Segment], angle: float, speed: float) -> None:
        """Robot ``i`` turns through ``segments`` (the turn's, then running's after it, whose path
        heading is the new command), logged in :attr:`turn_log`."""
        start, end, target = segments[0].start, segments[1].start, float(segments[1].path[2])
        self._pending[i] = segments
        self._turning[i] = True
        self._target_heading[i] = target
        self.turn_log[i].append({"requested": float(self._time[i]), "start": float(start), "end": float(end),
                                 "angle": float(angle), "speed": speed, "target_heading": target})

    def _request_heading_turn(self, i: int, angle: float) -> str | None:
        """:meth:`request_turn` without a turn reference (``env.turns.reference=heading``,
        :mod:`srbm.env.turns`): at the lead foot's next touch-down the running reference, its
        heading frame and its path turn by ``angle`` about its CoM there."""
        self._check_heading_angle(angle)
        if self._turning[i]:
            return "turning"
        if self._changing[i]:
            return "changing speed"
        speed, limits = float(self._speed[i]), self._turns_cfg.speed_range
        if limits is not None and not float(limits[0]) - 1e-9 <= speed <= float(limits[1]) + 1e-9:
            return "speed"
        run, yaw = self._refs[i], float(self._ref_yaw[i])
        start, p_start = self._next_touch_down(i, lead_phase(run, first=lead_mode(angle)))
        new_yaw = yaw + math.radians(angle)
        start_clock = self._t0[i] + start
        new_off = p_start - quat.rotate_z(run.com_position(start_clock), new_yaw)
        new_path = self._running_path(run, new_yaw, new_off)
        duration = float(self._turns_cfg.periods) * run.period
        seg_turn = Segment(ref=run, start=start, t0=float(self._t0[i]), yaw=new_yaw, offset=new_off,
                           angle=math.radians(angle), path=new_path, heading_only=True, duration=duration)
        seg_after = Segment(ref=run, start=start + duration, t0=float(self._t0[i]), yaw=new_yaw, offset=new_off,
                            path=new_path)
        self._schedule_turn(i, [seg_turn, seg_after], angle, speed)
        return None

    def _promote_segments(self) -> None:
        """Make every scheduled segment that has begun the robot's current one."""
        for i, pending in enumerate(self._pending):
            while pending and self._time[i] >= pending[0].start - 1e-9:
                seg = pending.pop(0)
                self._refs[i], self._t0[i], self._ref_yaw[i] = seg.ref, seg.t0, seg.yaw
                self._ref_offset[i] = seg.offset
                self._phase0[i], self._cycles[i] = seg.phase0, seg.cycles
                self._segment[i] = seg if seg.spliced else None
                if seg.path is not None:
                    self._path[i] = seg.path
                if not seg.spliced and not pending:
                    self._turning[i] = False
                    if self._changing[i]:
                        self._finish_change(i)

    def _current_path(self, ref: dict[str, np.ndarray]) -> np.ndarray:
        """(N, 3) each robot's path; during a turn it turns with the turn reference's heading about
        its CoM (continuous at both ends: srbm.env.turns)."""
        path = self._path.copy()
        for i, seg in enumerate(self._active_segments):
            if seg is not None and seg.angle != 0.0 and not seg.heading_only:
                d = float(ref["heading"][i] - seg.yaw)
                path[i, :2] = ref["p"][i, :2] + rotate_xy(d, seg.path_rel)
                path[i, 2] = seg.path_heading0 + d
        return path

    # ------------------------------------------------------------------ reset
    def _reset_robot(self, i: int) -> None:
        rng, init = self._rngs[i], self._init
        self.randomization.apply("reset", self.sim, i, rng)
        speed = self._draw_speed(rng)
        ref = self._reference(speed)
        if init.random_phase:
            phase = float(rng.uniform(0.0, 1.0))
        else:
            phase = 0.0
        t0 = phase * ref.period
        r0 = ref.at(t0)

        qpos, qvel = START_STATES.get(str(init.mode))(self.sim, i, r0, init, rng, self._noisy_qpos)
        targets = self.sim.nominal_motor
        if self.action_centre_name != "standing" and r0.get("qpos") is not None:
            targets = np.asarray(r0["qpos"], float)[self.layout.motor_qpos]
        if self.terrain is not None:      # the terrain's origin at the start (srbm.env.terrain)
            self.terrain.place(self.sim.models[i], self.layout.floor_geom, float(qpos[self.layout.pelvis_qpos_pos[0]]))
        self.sim.reset(i, qpos, qvel, targets)

        self._speed[i] = speed
        self.commands.reset(i, speed)
        self._ref_offset[i] = 0.0
        self._ref_yaw[i] = self._phase0[i] = 0.0
        self._cycles[i] = 1.0
        self._segment[i] = None
        self._pending[i] = []
        self._turning[i] = False
        self._changing[i] = False
        self._change[i] = None
        self.speed_change_log[i] = []
        self.turns.reset(i)
        self.turn_log[i] = []
        self._path[i] = reference_path(ref)
        self._target_heading[i] = self._path[i, 2]
        self._refs[i] = ref
        self._inertia[i] = np.asarray(ref.inertia, float)
        self._t0[i] = t0
        self._time[i] = 0.0
        self._steps[i] = 0
        self._prev_action[i] = 0.0

    def _reset(self, tensordict: TensorDict | None = None, **kwargs) -> TensorDict:
        mask = None
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(self.num_envs).cpu().numpy().astype(bool)
        return self._to_td(self.reset_arrays(mask))

    def reset_arrays(self, mask: np.ndarray | None = None) -> dict[str, Any]:
        """Reset the robots where ``mask`` (N,) is True (all if None): the reset's outputs as
        NumPy arrays (what ``_reset`` puts in its tensordict; the lean collector calls this)."""
        for i in range(self.num_envs):
            if mask is None or mask[i]:
                self._reset_robot(i)
        state = self._state(self._prev_action, self._prev_action)
        self.last_state = state
        n = self.num_envs
        return {
            "observation": self._observe(state),
            "reward_terms": {name: np.zeros((n, 1), np.float32) for name in self.rewards.names},
            "diverged": np.zeros((n, 1), bool),
            "termination_reason": np.zeros((n, 1), np.int64),
            "done": np.zeros((n, 1), bool),
            "terminated": np.zeros((n, 1), bool),
            "truncated": np.zeros((n, 1), bool),
        }

    # ------------------------------------------------------------------ step
    def _step(self, tensordict: TensorDict) -> TensorDict:
        return self._to_td(self.step_arrays(tensordict.get("action").detach().to("cpu").numpy()))

    def step_arrays(self, action: np.ndarray) -> dict[str, Any]:
        """One policy step of every robot for ``action`` (N, motors), its outputs as NumPy arrays
        (what ``_step`` puts in its tensordict; the lean collector calls this)."""
        action = np.asarray(action, np.float64).reshape(self.num_envs, self.num_motors)
        action = np.clip(np.nan_to_num(action, nan=0.0), -1.0, 1.0)
        if self._has_interval_events:
            for i in range(self.num_envs):
                self.randomization.apply("interval", self.sim, i, self._rngs[i], t=float(self._time[i]),
                                         commands=self.commands, turns=self.turns, state=self.last_state)
            if self.commands.moving.any() or self._changing.any():
                self._follow_commands()
        targets = self._action_centre(self, self._time + self.policy_dt) + self.action_scale * action
        diverged = self.sim.step(targets)
        self._time += self.sim.substeps * self.dt_sim
        self._steps += 1
        self._promote_segments()
        state = self._state(action, self._prev_action)
        self.last_state = state
        reward, contributions, self.last_reward_values = self.rewards.compute(state)
        reward = np.where(diverged, 0.0, reward)
        reasons = self._termination(state, diverged, reward)
        terminated = reasons > 0
        truncated = (self._steps >= self.episode_steps) & ~terminated
        self._prev_action = action.copy()
        n = self.num_envs
        out = {
            "observation": self._observe(state),
            "reward": reward.reshape(n, 1).astype(np.float32),
            "reward_terms": {name: np.where(diverged, 0.0, c).reshape(n, 1).astype(np.float32)
                             for name, c in contributions.items()},
            "diverged": diverged.reshape(n, 1),
            "termination_reason": reasons.reshape(n, 1).astype(np.int64),
            "done": (terminated | truncated).reshape(n, 1),
            "terminated": terminated.reshape(n, 1),
            "truncated": truncated.reshape(n, 1),
        }
        return out

    def preview_step(self) -> None:
        """One policy step of the command stream and the references alone, without the
        simulation, the events or the rewards: where the references go under the requests made
        through :attr:`commands` and :meth:`request_turn` (plots, srbm/bench/speed_step.py)."""
        if self.commands.moving.any() or self._changing.any():
            self._follow_commands()
        self._time += self.sim.substeps * self.dt_sim
        self._promote_segments()

    # ------------------------------------------------------------------ pieces
    def _state(self, action: np.ndarray, prev_action: np.ndarray) -> StepState:
        state = self.sim.read()
        state.action = action
        state.prev_action = prev_action
        state.speed = self._speed.copy()
        state.time = self._time.copy()
        state.ref = self.reference_at()
        state.srbm_inertia = self._inertia.copy()
        state.steps = self._steps.copy()
        state.path = self._current_path(state.ref)
        state.heading = state.ref["heading"]
        state.target_heading = self._target_heading.copy()
        return state

    def _observe(self, state: StepState) -> np.ndarray:
        return self.observations.compute(self, state, self._rngs)

    @property
    def obs_slices(self) -> dict[str, slice]:
        """Each observation block's place (``env.observation.terms``, in order)."""
        return self.observations.slices

    def _termination(self, state: StepState, diverged: np.ndarray, reward: np.ndarray | None = None) -> np.ndarray:
        """Reason codes (N,): the first declared termination term that fires (0: none)."""
        state.diverged = np.asarray(diverged, bool)
        state.reward = np.ones(self.num_envs) if reward is None else np.asarray(reward, float)
        codes, self.last_termination_flags = self.terminations.compute(state)
        return codes

    def _to_td(self, out: dict[str, Any]) -> TensorDict:
        cpu = self.device is None or torch.device(self.device).type == "cpu"

        def convert(value):
            if isinstance(value, dict):
                return TensorDict({k: convert(v) for k, v in value.items()}, batch_size=self.batch_size)
            tensor = torch.from_numpy(np.ascontiguousarray(value))
            return tensor if cpu else tensor.to(self.device, non_blocking=True)
        return TensorDict({k: convert(v) for k, v in out.items()}, batch_size=self.batch_size,
                          device=None if cpu else self.device)

    # ------------------------------------------------------------------ introspection
    @property
    def commanded_speed(self) -> np.ndarray:
        """(N,) the commanded speed each robot is told (its reference's speed)."""
        return self._speed.copy()

    @property
    def speed_goal(self) -> np.ndarray:
        """(N,) the speed last asked for (equal to :attr:`commanded_speed` once reached)."""
        return self.commands.goal.copy()

    @property
    def episode_time(self) -> np.ndarray:
        return self._time.copy()


