"""Dynamics randomization as declared event terms (``conf/randomization/*.yaml``), on the term
manager base of :mod:`srbm.env.manager` like rewards and terminations.

An event term is ``{func, mode, params}``; ``mode`` is ``startup`` (applied once per robot when
the environment is built), ``reset`` (at every episode start, the default) or ``interval``
(before every policy step, with the robot's episode time ``t`` in seconds as a keyword: a
disturbance such as a push); ``params`` are
checked against the function's signature (after ``sim, i, rng``) when the manager is built. Each function draws from the
robot's own generator (seeded from the environment's seed, so a seed reproduces every draw) and
sets a model quantity from its *default* (the value in :attr:`BatchedRobot.base`), never from
the previous draw. What each term changes, exactly:

* ``policy_rate``      ``sim.substeps[i] = round(base_substeps / f)``, f ~ U(range): the policy
  rate times f (the physics rate is fixed, so the period is a whole number of substeps).
* ``joint_damping``    ``dof_damping[d] = default[d] * f_d``, f_d ~ U(range) per dof (or one f
  when ``per_element: false``), for the dofs of ``joints`` (null: every joint but the
  floating base).
* ``joint_stiffness``  ``jnt_stiffness[j] = default[j] * f_j``, f_j ~ U(range), for ``joints``
  (null: every joint with a spring; Cassie's knee and heel springs).
* ``body_mass``        ``body_mass[b] = default[b] * f_b`` and, with ``scale_inertia``, the
  same factor on ``body_inertia[b]`` (the body keeps its shape, its density changes), for
  ``bodies`` (null: every robot body); then ``mj_setConst`` recomputes the derived constants
  (subtree masses, inverse weights).
* ``ground_friction``  ``geom_friction[g, 0] = mu``, mu ~ U(range), for the floor and every geom
  that can touch it (MuJoCo takes the larger friction of two geoms, so both sides are set).
* ``push`` (interval)  a horizontal force of ``force`` N on the pelvis (``xfrc_applied``, at its
  CoM) towards ``direction_deg`` (world frame, 0 = +x, the running direction; 90 = +y, to the
  robot's left) for ``duration`` s from episode time ``time``, repeated every ``every`` s when
  set. The force is held over whole policy steps: a step that overlaps the window by a fraction
  f of its length gets f x force, so the impulse is force x duration exactly whatever the
  (randomized) step length.
* ``random_pushes`` (interval)  training's pushes: after ``after`` s, one starts at a step with
  probability ``step / mean_interval``, force, direction (uniform) and duration drawn, applied
  like ``push``.
* ``swing_pushes`` (interval)  side pushes late in a swing: armed at random like
  ``random_pushes``, started when the reference has a foot late in its swing, towards that
  foot's side (the pushes ``srbm.bench.push_timing`` finds a policy falls to).
* ``speed_step``, ``speed_changes`` (interval)  changes of the commanded speed mid-episode:
  :mod:`srbm.env.commands`.
* ``terrain`` (reset)  bumps and a step in a height-field floor: :mod:`srbm.env.terrain`.
"""

from __future__ import annotations

import inspect
from typing import Any, Mapping

import mujoco
import numpy as np

from srbm.env.events import CONTEXT, EVENT_TERMS, MODES, step_length
from srbm.env.manager import TermManager

# the command and terrain modules register their events into the same registry
from srbm.env import commands as _commands  # noqa: F401
from srbm.env import terrain as _terrain  # noqa: F401
from srbm.env import turns as _turns  # noqa: F401


def _uniform(rng: np.random.Generator, lo_hi, size=None):
    lo, hi = (float(v) for v in lo_hi)
    if hi < lo:
        raise ValueError(f"range {lo_hi} has high < low")
    return rng.uniform(lo, hi, size=size)


@EVENT_TERMS.register("policy_rate")
def policy_rate(sim, i: int, rng: np.random.Generator, range=(0.95, 1.05)) -> None:  # noqa: A002
    factor = _uniform(rng, range)
    sim.substeps[i] = max(1, int(round(sim.base_substeps / factor)))


@EVENT_TERMS.register("joint_damping")
def joint_damping(sim, i: int, rng: np.random.Generator, range=(0.5, 3.5), joints=None,  # noqa: A002
                  per_element: bool = True) -> None:
    dofs = sim.layout.dofs_of(joints)
    factor = _uniform(rng, range, size=len(dofs) if per_element else None)
    sim.models[i].dof_damping[dofs] = sim.base.dof_damping[dofs] * factor


def sprung_joints(sim, joints) -> np.ndarray:
    """The joint ids of ``joints`` (names) in the sim's model; None: every joint with a spring."""
    model = sim.base
    if joints is None:
        return np.flatnonzero(model.jnt_stiffness > 0)
    ids = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints], dtype=int)
    if np.any(ids < 0):
        raise KeyError(f"unknown joints in {list(joints)}")
    return ids


@EVENT_TERMS.register("joint_stiffness")
def joint_stiffness(sim, i: int, rng: np.random.Generator, range=(0.8, 1.2), joints=None,  # noqa: A002
                    per_element: bool = True) -> None:
    ids = sprung_joints(sim, joints)
    factor = _uniform(rng, range, size=len(ids) if per_element else None)
    sim.models[i].jnt_stiffness[ids] = sim.base.jnt_stiffness[ids] * factor


def event_bodies(sim, bodies) -> np.ndarray:
    """The body ids of ``bodies`` (names) in the sim's model; None: every robot body."""
    if bodies is None:
        return sim.layout.robot_bodies
    ids = np.array([mujoco.mj_name2id(sim.base, mujoco.mjtObj.mjOBJ_BODY, b) for b in bodies])
    if np.any(ids < 0):
        raise KeyError(f"unknown bodies in {list(bodies)}")
    return ids


@EVENT_TERMS.register("body_mass")
def body_mass(sim, i: int, rng: np.random.Generator, range=(0.5, 1.5), bodies=None,  # noqa: A002
              per_element: bool = True, scale_inertia: bool = True) -> None:
    model = sim.models[i]
    ids = event_bodies(sim, bodies)
    factor = _uniform(rng, range, size=len(ids) if per_element else None)
    model.body_mass[ids] = sim.base.body_mass[ids] * factor
    if scale_inertia:
        model.body_inertia[ids] = sim.base.body_inertia[ids] * np.reshape(factor, (-1, 1))
    mujoco.mj_setConst(model, sim.datas[i])


@EVENT_TERMS.register("ground_friction")
def ground_friction(sim, i: int, rng: np.random.Generator, range=(0.35, 1.1)) -> None:  # noqa: A002
    model = sim.models[i]
    mu = _uniform(rng, range)
    model.geom_friction[friction_geoms(sim.base, sim.layout.floor_geom), 0] = mu


@EVENT_TERMS.register("push")
def push(sim, i: int, rng: np.random.Generator, *, t: float = 0.0, force: float = 200.0,
         direction_deg: float = 0.0, duration: float = 0.1, time: float = 2.0, every: float | None = None) -> None:
    """A horizontal push on the pelvis (mode ``interval``; see the module docstring)."""
    del rng
    step = step_length(sim, i)
    start, end = float(t), float(t) + step
    windows = [float(time)]
    if every is not None and float(every) > 0 and start > float(time):
        k = np.floor((start - float(time)) / float(every))
        windows = [float(time) + k * float(every), float(time) + (k + 1) * float(every)]
    overlap = sum(max(0.0, min(end, w + float(duration)) - max(start, w)) for w in windows)
    angle = np.radians(float(direction_deg))
    wrench = sim.datas[i].xfrc_applied[sim.layout.pelvis_body]
    wrench[:] = 0.0
    if overlap > 0:
        scale = float(force) * overlap / step      # the step's mean force: the impulse is force x duration
        wrench[0] = scale * np.cos(angle)
        wrench[1] = scale * np.sin(angle)


def _draw_push(rng: np.random.Generator, start: float, angle: float, force, duration) -> tuple:
    """A push from ``start`` towards ``angle`` (rad): (start, end, force x, force y), its force
    and duration drawn uniform in ``force`` and ``duration``."""
    magnitude = _uniform(rng, force)
    return (start, start + _uniform(rng, duration), magnitude * np.cos(angle), magnitude * np.sin(angle))


def _live_push(current, start: float):
    """``current`` if it is still on at ``start``; None when it is over or left from an earlier
    episode (its start after ``start``)."""
    if current is not None and (current[0] > start or current[1] <= start):
        return None
    return current


def _hold_push(sim, i: int, current, start: float, end: float) -> None:
    """Robot ``i``'s pelvis wrench over the step [start, end) for the push ``current`` (its start
    and end times, force x and y; None: no push): the step's mean force, as ``push`` holds it."""
    wrench = sim.datas[i].xfrc_applied[sim.layout.pelvis_body]
    wrench[:] = 0.0
    if current is not None:
        overlap = max(0.0, min(end, current[1]) - max(start, current[0]))
        wrench[0] = current[2] * overlap / (end - start)
        wrench[1] = current[3] * overlap / (end - start)


@EVENT_TERMS.register("random_pushes")
def random_pushes(sim, i: int, rng: np.random.Generator, *, t: float = 0.0, force=(50.0, 250.0),
                  duration=(0.05, 0.2), mean_interval: float = 3.0, after: float = 1.0) -> None:
    """Training's pushes (mode ``interval``): after ``after`` s, a push starts at a policy step
    with probability ``step / mean_interval``, of a force uniform in ``force`` N towards a uniform
    direction for a duration uniform in ``duration`` s, applied like ``push``; one at a time."""
    step = step_length(sim, i)
    start, end = float(t), float(t) + step
    pushes = sim.__dict__.setdefault("_random_pushes", {})
    current = _live_push(pushes.get(i), start)
    if current is None and start >= float(after) and rng.uniform() < step / float(mean_interval):
        current = _draw_push(rng, start, rng.uniform(0.0, 2 * np.pi), force, duration)
    pushes[i] = current
    _hold_push(sim, i, current, start, end)


@EVENT_TERMS.register("swing_pushes")
def swing_pushes(sim, i: int, rng: np.random.Generator, *, t: float = 0.0, state=None, force=(150.0, 250.0),
                 duration=(0.05, 0.15), mean_interval: float = 3.0, after: float = 1.0,
                 swing_progress=(0.5, 1.0), spread_deg: float = 30.0) -> None:
    """Side pushes late in a swing (mode ``interval``), the case ``srbm.bench.push_timing`` finds
    fatal: after ``after`` s a push is armed at a step with probability ``step / mean_interval``,
    and it starts at the first step where the reference has one foot in the air with its swing
    progress (0 at lift-off, 1 at touch-down) in ``swing_progress``. It pushes towards that foot's
    side: the reference heading's left (+90°) for the left foot, right (-90°) for the right,
    turned by a uniform ±``spread_deg``; force and duration drawn as ``random_pushes`` draws them,
    applied like ``push``. One at a time; ``state`` is the env's last step (its ``ref``)."""
    step = step_length(sim, i)
    start, end = float(t), float(t) + step
    pushes = sim.__dict__.setdefault("_swing_pushes", {})
    armed, current = pushes.get(i, (None, None))
    if armed is not None and armed > start:
        armed = None                              # armed in an earlier episode
    current = _live_push(current, start)
    if armed is None and current is None and start >= float(after) and rng.uniform() < step / float(mean_interval):
        armed = start
    if armed is not None and current is None and state is not None:
        contact = np.asarray(state.ref["contact"][i], bool)
        progress = np.asarray(state.ref["swing_progress"][i], float)
        lo, hi = float(swing_progress[0]), float(swing_progress[1])
        late = [k for k in (0, 1) if not contact[k] and contact[1 - k] and lo <= progress[k] <= hi]
        if late:
            side = 1.0 if late[0] == 0 else -1.0  # left foot: towards the left
            heading = float(state.ref["heading"][i]) if "heading" in state.ref else 0.0
            angle = heading + side * np.pi / 2 + np.radians(rng.uniform(-float(spread_deg), float(spread_deg)))
            current = _draw_push(rng, start, angle, force, duration)
            armed = None
    pushes[i] = (armed, current)
    _hold_push(sim, i, current, start, end)


def friction_geoms(model, floor: int) -> np.ndarray:
    """The floor and every geom that can collide with it."""
    ct, ca = model.geom_contype, model.geom_conaffinity
    touches = ((ct & ca[floor]) != 0) | ((ca & ct[floor]) != 0)
    touches[floor] = True
    return np.flatnonzero(touches)


class RandomizationManager(TermManager):
    """Applies the declared event terms of a randomization config, in their declared order."""

    def __init__(self, cfg: Mapping[str, Any] | None, robot=None, registry=None) -> None:
        # registry: the event functions by name (None: EVENT_TERMS, MuJoCo's; a backend with its
        # own versions passes its registry, e.g. srbm.env.jiminy_sim.JIMINY_EVENT_TERMS)
        super().__init__(cfg, EVENT_TERMS if registry is None else registry, kind="randomization term",
                         leading=("sim", "i", "rng"), modes=MODES, default_mode="reset", robot=robot)
        for term in self.terms:
            clash = [k for k in CONTEXT if k in term.params]
            if clash:
                raise TypeError(f"randomization term {term.name!r}: {clash[0]!r} is given by the env, not a param")
        # the context keywords (CONTEXT) each term's function takes
        self._takes = {id(term): tuple(k for k in CONTEXT if k in inspect.signature(term.func).parameters)
                       for term in self.terms}

    def has(self, mode: str) -> bool:
        return any(term.mode == mode for term in self.terms)

    def apply(self, mode: str, sim, i: int, rng: np.random.Generator, **context) -> None:
        """Every term of ``mode`` on robot ``i`` of ``sim``, drawing from ``rng``; each also gets
        the ``context`` keywords its function takes (``interval``: ``t``, the robot's episode
        time, and ``commands``, the env's :class:`~srbm.env.commands.SpeedCommands`)."""
        for term in self.terms:
            if term.mode == mode:
                extra = {k: context[k] for k in self._takes[id(term)] if k in context}
                term.func(sim, i, rng, **extra, **term.params)

