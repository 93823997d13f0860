"""The registry of event terms (randomization, disturbances, command changes) and their modes.

Kept apart from the manager (:mod:`srbm.env.randomization`) so that the modules that register
terms (:mod:`srbm.env.commands`, :mod:`srbm.env.terrain`) import it without importing the manager.
"""

from __future__ import annotations

from typing import Callable

from srbm.registry import Registry

EVENT_TERMS: Registry[Callable[..., None]] = Registry("randomization term")
MODES = ("startup", "reset", "interval")
CONTEXT = ("t", "commands", "turns", "state")   # keywords the env passes to the terms that take them
# (state: the env's last StepState, its reference at the step's start in state.ref)


def step_length(sim, i: int) -> float:
    """Robot ``i``'s current policy step in seconds (its substeps, randomized by ``policy_rate``)."""
    return float(sim.substeps[i]) * float(sim.base.opt.timestep)
