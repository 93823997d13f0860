"""Full-body Cassie from SRBM trajectories: retargeting (mink IK), storage and a feasibility verdict.

* :func:`retarget` / :class:`Retargeter` (``retarget.py``): qpos/qvel at every knot and residuals;
* :func:`kinematics_verdict` (``feasibility.py``): the ``kinematics`` block of a summary;
* :class:`RetargetConfig`, :class:`FeasibilityTolerances`, :class:`FullBodyConfig` and
  :func:`register_fullbody_schemas` (``config.py``), extended by ``conf/fullbody/default.yaml``.

The IK modules (mink, qpsolvers) load on first use, so the config schemas import cheaply.
"""

from srbm.fullbody.config import (FeasibilityTolerances, FullBodyConfig, RetargetConfig, fullbody_config,
                                  register_fullbody_schemas)

_LAZY = {"VERDICT_KEYS": "feasibility", "kinematics_verdict": "feasibility",
         "FullBodyMotion": "retarget", "Retargeter": "retarget", "retarget": "retarget"}

__all__ = ["FeasibilityTolerances", "FullBodyConfig", "FullBodyMotion", "RetargetConfig", "Retargeter",
           "VERDICT_KEYS", "fullbody_config", "kinematics_verdict", "register_fullbody_schemas", "retarget"]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"srbm.fullbody.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'srbm.fullbody' has no attribute {name!r}")
