"""Settings of the full-body retargeting and the tolerances of the feasibility verdict.

The dataclasses are the config schema (``register_fullbody_schemas``) and what the code takes;
``conf/fullbody/default.yaml`` extends them.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class RetargetConfig:
    # swing feet: a lift-off -> apex -> touch-down path (see srbm.fullbody.swing)
    swing_apex_m: float = 0.10          # clearance bump above the straight lift-off/touch-down line
    swing_reach_m: float = 0.90         # swing targets farther than this from the CoM are pulled in
    # IK stopping rule, per knot: every hard residual under its tolerance, or a step below step_tol
    com_tol_m: float = 1e-4
    foot_tol_m: float = 1e-4            # stance feet
    swing_tol_m: float = 2e-3           # swing feet (a soft task)
    loop_tol_m: float = 1e-5            # the closed-chain (connect) residual
    orientation_tol_rad: float = 1e-3   # pelvis orientation
    step_tol: float = 1e-4              # a knot stops when an IK step moves no coordinate more
    max_iterations: int = 30            # per knot, warm-started from the previous knot
    first_knot_iterations: int = 300    # the first knot starts from the standing pose
    predict: bool = True                # start a knot from the previous two extrapolated
    # task costs (mink's weights; only their ratios matter, damping aside)
    com_cost: float = 10.0
    pelvis_orientation_cost: float = 10.0
    stance_foot_cost: float = 10.0
    swing_foot_cost: float = 1.0
    foot_orientation_cost: float = 0.3  # soles level, toes along the pelvis heading
    loop_cost: float = 300.0            # the four rods (EqualityConstraintTask)
    posture_cost: float = 1e-2          # toward the standing pose (leg joints only)
    spring_posture_cost: float = 10.0   # shin and heel springs held at their rest angle
    damping: float = 1e-4               # Levenberg-Marquardt damping of every IK step
    solver: str = "daqp"


@dataclass
class FeasibilityTolerances:
    """Why these values: where Cassie can reach a target the IK residuals are ~0.1 mm or less,
    and they jump to millimetres only with a joint at its limit (measured: the 1.2 m spin jump's
    push-off at L = 1.0 m misses by 7 mm, at 0.98 m by 0.05 mm), so millimetre tolerances
    separate reachable from unreachable without flagging IK round-off."""

    com_m: float = 0.005          # the 5 mm: a CoM offset that size moves the GRF's moment arm
                                  # by < 1 % of a 0.9 m leg -- what the SRBM's dynamics can tolerate
    foot_m: float = 0.005         # the 5 mm, the same argument for the stance foot points
    loop_m: float = 0.001         # the 1 mm; the model's printed standing pose is 6.6 mm open
                                  # (a visible snap at reset), the IK closes the rods to ~0.01 mm
    joint_margin_rad: float = -1e-6  # the model's ranges are hard limits (MuJoCo pushes back beyond
                                     # them); -1 µrad forgives the IK's round-off at a limit, no more
    torque_ratio: float = 1.0     # gear x ctrlrange is the model's peak motor torque (ctrl is clipped),
                                  # more cannot be produced even briefly; lower it to keep a margin


@dataclass
class FullBodyConfig:
    enabled: bool = True
    retarget: RetargetConfig = field(default_factory=RetargetConfig)
    tolerances: FeasibilityTolerances = field(default_factory=FeasibilityTolerances)


def register_fullbody_schemas(cs) -> None:
    """Store the schema as ``schema/fullbody`` (``conf/fullbody/*.yaml`` extend it)."""
    cs.store(group="schema", name="fullbody", node=FullBodyConfig)


def fullbody_config(node=None) -> FullBodyConfig:
    """A :class:`FullBodyConfig` from a composed ``cfg.fullbody`` (DictConfig), a dict or None."""
    if node is None:
        return FullBodyConfig()
    if isinstance(node, FullBodyConfig):
        return node
    if hasattr(node, "_metadata"):  # an OmegaConf node
        from omegaconf import OmegaConf

        node = OmegaConf.to_container(node, resolve=True)
    data = dict(node)
    return FullBodyConfig(enabled=bool(data.get("enabled", True)),
                          retarget=from_mapping(RetargetConfig, data.get("retarget")),
                          tolerances=from_mapping(FeasibilityTolerances, data.get("tolerances")))


def from_mapping(cls, mapping) -> object:
    """A dataclass from a (possibly partial) dict or DictConfig; unknown keys are an error."""
    if mapping is None:
        return cls()
    if isinstance(mapping, cls):
        return mapping
    data = dict(mapping.items()) if hasattr(mapping, "items") else dict(mapping)
    known = set(cls.__dataclass_fields__)
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"{cls.__name__} has no setting(s) {unknown}")
    return cls(**{k: v for k, v in data.items()})
