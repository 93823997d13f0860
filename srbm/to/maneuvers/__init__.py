"""Maneuvers of paper §IV-D as segments: a mode sequence plus the constraints that shape it.

A maneuver is a list of segments (``run``, ``turn``, ``spin_jump``, ``long_jump``,
``joined_turn``); a single maneuver is a list of one, a composition (``sequence``) is several,
each starting where the previous one ended (position, heading, time and stance-foot alternation). Continuous quantities
a sweep varies (speed, angle, height, yaw, distance) are NLP *parameters* named
``"<segment>.<name>"``, so one compiled problem serves a whole library; structural ones (steps,
knots) shape the problem. A segment's *boundary* parameters are NLP parameters too, given at
solve time rather than by the config: the running state a ``joined_turn`` starts and ends in
(srbm.gait_join).

Boundary constraints that fix the *start* of a segment are applied only to the first segment
of a maneuver: later segments inherit their start from continuity, and repeating those
equalities would make the constraint Jacobian rank deficient.

Layout: :mod:`.base` (the Segment interface, shared guess helpers, the ``SEGMENTS`` registry),
:mod:`.compose` (``compile_maneuver``), one module per kind (``run.py``, ...) and beside each
its independent NumPy re-check (``run_check.py``, registered in :mod:`.checking`). Every kind
module in this folder is registered on first use of the package's names; the check modules
load without CasADi, so ``srbm.to.verify`` stays independent of the NLP.
"""

from __future__ import annotations

import importlib
import pkgutil

_EXPORTS = {"SEGMENTS": "base", "Segment": "base", "SteppingSegment": "base", "Frame": "base",
            "ModeGuess": "base", "deg": "base", "CompiledManeuver": "compose", "compile_maneuver": "compose"}
_NOT_KINDS = {"base", "compose", "checking"}


def kind_modules() -> list[str]:
    """The maneuver-kind modules of this package (every module but the shared ones and checks)."""
    return [m.name for m in pkgutil.iter_modules(__path__)
            if m.name not in _NOT_KINDS and not m.name.endswith("_check")]


def load_kinds() -> None:
    """Import every kind module, so each registers itself in ``SEGMENTS``."""
    for name in kind_modules():
        importlib.import_module(f"{__name__}.{name}")


def __getattr__(name: str):
    # lazy, so that ``srbm.to.maneuvers.<kind>_check`` imports without CasADi
    if name in _EXPORTS:
        load_kinds()
        value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
