"""srbm: single rigid-body model maneuvers for bipeds (Batke et al. 2022), reproduced."""

from srbm.trajectory import Trajectory

__all__ = ["Trajectory", "Library"]


def __getattr__(name):
    if name == "Library":
        from srbm.library import Library

        return Library
    raise AttributeError(name)
