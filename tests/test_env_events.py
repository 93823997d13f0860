"""Randomization events on the term-manager base (srbm.env.manager): ``{func, mode, params}``,
params checked against the function's signature when the manager is built, each term applied
in its own mode only, draws from the robot's generator."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from srbm.env.manager import TermManager
from srbm.env.randomization import RandomizationManager


def _sim(n: int = 2, base_substeps: int = 50):
    return SimpleNamespace(substeps=[base_substeps] * n, base_substeps=base_substeps)


def test_events_share_the_term_manager_base():
    manager = RandomizationManager({"terms": {"rate": {"func": "policy_rate", "params": {"range": [0.9, 1.1]}}}})
    assert isinstance(manager, TermManager) and manager.names == ["rate"]
    assert manager.terms[0].mode == "reset"                              # the default mode
    assert manager.terms[0].params == {"range": [0.9, 1.1]}


def test_a_term_applies_in_its_own_mode_only_and_draws_from_the_robots_generator():
    manager = RandomizationManager({"terms": {
        "at_start": {"func": "policy_rate", "mode": "startup", "params": {"range": [0.5, 0.6]}}}})
    sim = _sim()
    manager.apply("reset", sim, 1, np.random.default_rng(3))
    assert sim.substeps == [50, 50]                                      # not its mode: untouched
    manager.apply("startup", sim, 1, np.random.default_rng(3))
    factor = np.random.default_rng(3).uniform(0.5, 0.6)                  # the same draw, by hand
    assert sim.substeps == [50, int(round(50 / factor))] and 83 <= sim.substeps[1] <= 100


def test_params_and_modes_are_checked_when_the_manager_is_built():
    with pytest.raises(TypeError, match="'rate' \\(policy_rate\\).*rnage"):
        RandomizationManager({"terms": {"rate": {"func": "policy_rate", "params": {"rnage": [0.9, 1.1]}}}})
    with pytest.raises(ValueError, match="mode must be one of"):
        RandomizationManager({"terms": {"rate": {"func": "policy_rate", "mode": "interval"}}})
    with pytest.raises(KeyError, match="unknown randomization term 'policy_rat'"):
        RandomizationManager({"terms": {"rate": {"func": "policy_rat"}}})
    with pytest.raises(ValueError, match="needs a func"):
        RandomizationManager({"terms": {"rate": {"mode": "reset"}}})
