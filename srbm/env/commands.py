"""Commanded speeds that change during an episode, and the event terms that change them.

Each robot has a *goal* (the speed last asked for) and a *commanded speed*, which moves towards
the goal at ``env.command.rate`` m/s² (a request may ask for a slower ramp). The commanded speed
is what the robot is told (observation [41]), what the speed terms of the reward use, and the
speed of the running reference it tracks:

* while it moves, the reference is the library's running reference at the commanded speed
  rounded to ``env.command.quantum`` m/s (library entries when the quantum is the library's
  spacing), and the commanded speed the robot is told is that rounded speed;
* once it reaches the goal, the reference is the one at the goal itself (a blend of the two
  library entries around it, as at a reset).

The environment switches a robot's reference when its rounded speed changes. The gait phase is
kept (both references are the same cycle of modes, only the timing differs), and so is the
reference's horizontal CoM path: the new reference is shifted so that its CoM continues where the
old one was (:meth:`srbm.env.locomotion_env.LocomotionEnv.reference_at` adds the shift).

Requests come from event terms (mode ``interval``, called before every policy step with the
robot's episode time ``t`` and these commands):

* ``speed_step``     at episode time ``time`` the goal becomes ``to`` m/s; ``ramp`` > 0 s asks
  for a linear ramp of that length (never faster than ``env.command.rate``). A scenario's step
  "3.0 -> 0.5" is ``env.command.speed=3.0`` plus ``speed_step(to=0.5)``.
* ``speed_changes``  training's schedules: after ``after`` s, every policy step asks for a new
  goal with probability ``step / mean_interval`` (a change every ``mean_interval`` s on average),
  drawn uniformly from ``range`` (null: the env's commanded-speed range).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from srbm.env.events import EVENT_TERMS, step_length


class SpeedCommands:
    """Every robot's goal and commanded speed (see the module docstring)."""

    def __init__(self, num: int, *, rate: float, quantum: float, speed_range: Sequence[float]) -> None:
        if not rate > 0:
            raise ValueError(f"env.command.rate must be > 0 m/s², got {rate}")
        if not quantum > 0:
            raise ValueError(f"env.command.quantum must be > 0 m/s, got {quantum}")
        self.rate = float(rate)
        self.quantum = float(quantum)
        self.speed_range = (float(speed_range[0]), float(speed_range[1]))
        self.goal = np.zeros(num)
        self.speed = np.zeros(num)          # the commanded speed, exact (moves towards the goal)
        self._rate = np.full(num, self.rate)

    def reset(self, i: int, speed: float) -> None:
        self.goal[i] = self.speed[i] = float(speed)
        self._rate[i] = self.rate

    def request(self, i: int, speed: float, ramp: float = 0.0) -> None:
        """Robot ``i``'s goal becomes ``speed`` (clipped to the speed range), reached in ``ramp``
        seconds or at ``rate``, whichever is slower."""
        lo, hi = self.speed_range
        goal = min(max(float(speed), lo), hi)
        self.goal[i] = goal
        rate = self.rate
        if ramp and float(ramp) > 0:
            rate = min(rate, abs(goal - self.speed[i]) / float(ramp)) or self.rate
        self._rate[i] = rate

    @property
    def moving(self) -> np.ndarray:
        return self.speed != self.goal

    def advance(self, dt: np.ndarray) -> None:
        """The commanded speeds after ``dt`` (N,) seconds."""
        gap = self.goal - self.speed
        move = np.minimum(np.abs(gap), self._rate * np.asarray(dt, float))
        self.speed = np.where(np.abs(gap) <= move, self.goal, self.speed + np.sign(gap) * move)

    def reference_speed(self, i: int) -> float:
        """The speed of the reference robot ``i`` tracks (see the module docstring)."""
        if self.speed[i] == self.goal[i]:
            return float(self.goal[i])
        lo, hi = self.speed_range
        return float(min(max(round(self.speed[i] / self.quantum) * self.quantum, lo), hi))


@EVENT_TERMS.register("speed_step")
def speed_step(sim, i: int, rng: np.random.Generator, *, t: float = 0.0, commands: SpeedCommands | None = None,
               time: float = 2.0, to: float = 0.5, ramp: float = 0.0) -> None:
    """At episode time ``time`` the goal becomes ``to`` (mode ``interval``; module docstring)."""
    del rng
    if commands is None:
        raise ValueError("speed_step is an interval event: it needs the env's commands")
    if float(t) <= float(time) < float(t) + step_length(sim, i):
        commands.request(i, float(to), float(ramp))


@EVENT_TERMS.register("speed_changes")
def speed_changes(sim, i: int, rng: np.random.Generator, *, t: float = 0.0, commands: SpeedCommands | None = None,
                  mean_interval: float = 3.0, after: float = 1.0, range=None, ramp: float = 0.0) -> None:
    """Random goals, one every ``mean_interval`` s on average after ``after`` s (module docstring)."""
    if commands is None:
        raise ValueError("speed_changes is an interval event: it needs the env's commands")
    if float(t) < float(after):
        return
    if rng.uniform() < step_length(sim, i) / float(mean_interval):
        lo, hi = commands.speed_range if range is None else (float(range[0]), float(range[1]))
        commands.request(i, float(rng.uniform(lo, hi)), float(ramp))
