"""Config schemas (dataclasses) registered once in Hydra's ConfigStore.

Each YAML in ``conf/`` extends its schema explicitly (``defaults: [/schema/<group>/...]``), so a
misspelt key or a wrong type fails while Hydra composes the config, with Hydra's one-line
message, before anything is built. The schemas of constraint terms and maneuver kinds are the
very dataclasses the builders take, so schema and builder cannot drift apart. Every default
lives once, on its dataclass field: a YAML states only what differs from its schema
(``tests/test_yaml_minimal.py`` fails on a YAML key that restates its default).
"""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path
from dataclasses import dataclass, field
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, OmegaConf

from srbm.errors import ConfigError  # noqa: F401  (the config error lives with the configs)
from srbm.leg_torque import LegTorqueFit
from srbm.robot_model import RobotModel, register_robot_resolvers
from srbm.to.constraints import CONSTRAINTS
from srbm.to.maneuvers import SEGMENTS
from srbm.to.solver_config import SolverConfig  # noqa: F401  (srbm.config.SolverConfig, as before)

# Maneuver parameters that may be given at the top level (`python -m srbm height=1.2`).
ALIASES = ("speed", "height", "angle", "yaw", "steps", "distance")


@dataclass
class RobotLimits:
    """A robot's own numbers for the beyond-the-paper TO terms (conf/robot/<name>.yaml ``limits:``):
    the constraint and maneuver YAMLs interpolate them (``${robot.limits.hip}``), so the generic
    YAMLs hold no robot's measurements. The robot YAML's comments say how each was measured."""
    leg_length_min: Optional[float] = MISSING     # m, L_min of constraints.leg_length.min (None: off)
    hip: list[float] = MISSING                     # m, left hip-roll joint from the CoM, body frame (right mirrored)
    outward_deg: float = MISSING                   # leg_workspace: lateral lean away from the midline
    inward_deg: float = MISSING                    # leg_workspace: toward the midline
    forward_slope: float = MISSING                 # leg_workspace: m ahead per m of depth beyond forward_depth
    forward_depth: float = MISSING                 # leg_workspace: m below the hip
    hip_roll_max_nm: float = MISSING               # hip_roll_torque.max_nm
    torque_motors: Optional[list[str]] = MISSING   # motor_torque.motors (left-leg names of the fit; None: all)
    torque_max_ratio: float = MISSING              # motor_torque.max_ratio
    stance_yaw_deg: float = MISSING                # stance_yaw.max_deg (the spin jump's term), within the hip-yaw range
    turn_min_height: Optional[float] = MISSING     # m, the turn's CoM band (Turn.Settings; None: that side off)
    turn_max_height: Optional[float] = MISSING
    # how `python -m srbm.fullbody.leg_torque_fit` samples the leg (srbm.fullbody.leg_torque_fit
    # FitSampling): the region (hip-to-foot length m, fore-aft and sideways angle deg), the grid's
    # counts, the other foot's poses, and whether each pose starts from its neighbour
    torque_fit: Optional[dict[str, Any]] = None


@dataclass
class RobotConfig:
    mjcf: Optional[str] = None
    mass: float = MISSING
    inertia: list[list[float]] = MISSING
    com_height: float = MISSING
    gravity: float = 9.81         # m/s^2
    leg_length_max: float = MISSING
    leg_cone_deg: float = MISSING
    mu: float = MISSING
    force_max: float = MISSING
    yank_max: float = MISSING
    omega_max: float = MISSING
    delta_min: float = MISSING
    # the legs' fitted moment arms (conf/robot/leg_torque/<robot>.yaml, srbm.leg_torque): the
    # constraint motor_torque reads them; None for a robot without a full-body model
    leg_torque: Optional[LegTorqueFit] = None
    # the numbers of the beyond-the-paper terms (leg_length.min, leg_workspace, hip_roll_torque,
    # motor_torque, the turn's CoM band); None for a robot that runs only the paper's terms. Not in
    # a library's identity as such: the constraints and maneuver blocks it fills are
    limits: Optional[RobotLimits] = None
    # the full-body description (srbm/robot_model.py): the model's sources and the names of its
    # parts; None for an SRBM-only robot (no retargeting, no environment)
    model: Optional[RobotModel] = None


@dataclass
class OutputConfig:
    recording: bool = True      # recording.rrd (Rerun)
    plots: bool = True          # grf.png, states.png
    verify: bool = True         # independent constraint re-check into summary.json


@dataclass
class DurationScheduleConfig:
    """Mode-duration bounds against the swept parameter: a library's stepping-frequency schedule."""
    modes: list[str] = field(default_factory=lambda: ["stance_left", "stance_right"])   # the run's / turn's single stances
    points: list[list[float]] = MISSING   # rows [value, min, max]: bounds (s) at a value, linear in between


@dataclass
class ObjectiveConfig:
    term: str = "force_squared_integral"   # srbm.to.transcription.OBJECTIVES: the paper's ∫(|F|²+|M|²)dt


@dataclass
class LibraryConfig:
    name: str = MISSING
    parameter: str = MISSING            # an NLP parameter of the maneuver: speed, angle, height, yaw
    values: Optional[list[float]] = None  # explicit values, or start/stop/step (stop inclusive)
    start: Optional[float] = None
    stop: Optional[float] = None
    step: Optional[float] = None
    # fixed, so a re-run resumes; another robot than the default gets its own (run_speeds-h1)
    dir: str = "outputs/libraries/${library.name}${robot_tag:${oc.select:robot.model.name,null}}"
    warm_start: bool = True
    retry_cold: bool = True
    overwrite: bool = False             # true: delete the old library (entries, plots, recording) and rebuild
    lock_timeout_s: float = 600.0       # a second writer of the same directory waits this long, then exits (code 6)
    durations: Optional[DurationScheduleConfig] = None   # per-entry duration bounds; None: the maneuver's


@dataclass
class SequenceConfig:
    name: str = MISSING
    kind: str = "sequence"
    knots: int = 20
    segments: list[Any] = field(default_factory=list)


@dataclass
class ReferenceConfig:
    library: Optional[str] = "run_speeds"                 # conf/library/<name>, built if missing
    dir: str = "outputs/libraries/${reference.library}${robot_tag:${oc.select:robot.model.name,null}}"   # where it is stored


@dataclass
class Config:
    task: str = "solve"           # solve | library | rollout | train | eval | compare | publish | robustness (srbm.tasks.TASKS)
    seed: int = 0
    speed: Optional[float] = None
    height: Optional[float] = None
    angle: Optional[float] = None
    yaw: Optional[float] = None
    steps: Optional[int] = None
    distance: Optional[float] = None
    end_speed: Optional[float] = None   # a speed change's (maneuver=joined_speed_change), m/s
    robot: RobotConfig = MISSING
    maneuver: Any = MISSING
    constraints: dict[str, Any] = field(default_factory=dict)
    solver: SolverConfig = field(default_factory=SolverConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    library: Any = None
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    fullbody: Any = None          # conf/fullbody: retargeting to Cassie + the feasibility verdict
    env: Any = None
    reward: Any = None
    termination: Any = None
    randomization: Any = None
    train: Any = None
    robustness: Any = None        # conf/robustness: task=robustness's scenarios and speeds
    policy: Optional[str] = None
    checkpoint: Optional[str] = None                     # task=eval: a run directory or checkpoint.pt
    resume: Optional[str] = None                         # task=train / compare: short for train.resume
    out: Optional[str] = None                            # task=publish: the policy file to write
    objective: ObjectiveConfig = field(default_factory=ObjectiveConfig)   # conf/objective/<term>


def maneuver_schema(kind: str, settings_cls) -> type:
    """`name`, `kind` and `knots` in front of a maneuver kind's own settings."""
    fields = [("name", str, MISSING), ("kind", str, field(default=kind)), ("knots", int, field(default=20))]
    hints = typing.get_type_hints(settings_cls)
    for f in dataclasses.fields(settings_cls):
        default = f.default if f.default is not dataclasses.MISSING else dataclasses.MISSING
        factory = f.default_factory if f.default_factory is not dataclasses.MISSING else dataclasses.MISSING
        fields.append((f.name, hints[f.name], field(default=default) if factory is dataclasses.MISSING else field(default_factory=factory)))
    return dataclasses.make_dataclass(f"{kind.title().replace('_', '')}ManeuverConfig", fields)


def constraint_schema(name: str, term_cls) -> type:
    fields = [("term", str, field(default=name))]
    hints = typing.get_type_hints(term_cls)
    for f in dataclasses.fields(term_cls):
        fields.append((f.name, hints[f.name], field(default=f.default) if f.default is not dataclasses.MISSING else MISSING))
    return dataclasses.make_dataclass(f"{term_cls.__name__}Config", fields)


def param_resolver(name: str, default=None, *, _root_, _parent_):
    """`${param:height}`: the top-level alias when given, else the maneuver kind's schema
    default (so it is written once, in the kind's Settings); `${param:height,1.1}`: else 1.1."""
    value = _root_.get(name) if name in _root_ else None
    if value is not None:
        return value
    if default is not None:
        return default
    settings = {f.name: f for f in dataclasses.fields(SEGMENTS.get(_parent_.get("kind")).Settings)}
    f = settings[name]
    return f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default


def run_label(*, _root_) -> str:
    """A readable job-directory suffix: the maneuver, the library or the reward set."""
    task = _root_.get("task")
    if task == "library" and _root_.get("library") is not None:
        return str(_root_.library.name)
    if task in ("solve",):
        return str(_root_.maneuver.name)
    reward = _root_.get("reward")
    return str(reward.get("name", "reward")) if reward is not None and hasattr(reward, "get") else str(task)


_PROCESS_ID: list[str] = []


def process_id() -> str:
    """``${uid:}``: a short id fixed for this process (pid + random), so that two jobs started
    in the same second never share a run directory."""
    if not _PROCESS_ID:
        import os
        import uuid

        _PROCESS_ID.append(f"{os.getpid()}{uuid.uuid4().hex[:4]}")
    return _PROCESS_ID[0]


_registered = False


def register_configs() -> None:
    global _registered
    if _registered:
        return
    cs = ConfigStore.instance()
    cs.store(group="schema", name="config", node=Config)
    cs.store(group="schema", name="robot", node=RobotConfig)
    cs.store(group="schema/robot", name="leg_torque", node=LegTorqueFit)
    cs.store(group="schema", name="solver", node=SolverConfig)
    cs.store(group="schema", name="library", node=LibraryConfig)
    cs.store(group="schema", name="objective", node=ObjectiveConfig)
    for kind, seg_cls in SEGMENTS.items():
        cs.store(group="schema/maneuver", name=kind, node=maneuver_schema(kind, seg_cls.Settings))
    cs.store(group="schema/maneuver", name="sequence", node=SequenceConfig)
    for name, term_cls in CONSTRAINTS.items():
        cs.store(group="schema/constraints", name=name, node=constraint_schema(name, term_cls))
    _register_side_schemas(cs)
    if not OmegaConf.has_resolver("param"):
        OmegaConf.register_new_resolver("param", param_resolver)
    if not OmegaConf.has_resolver("uid"):
        OmegaConf.register_new_resolver("uid", process_id)
    if not OmegaConf.has_resolver("run_label"):
        OmegaConf.register_new_resolver("run_label", run_label)
    register_robot_resolvers()   # default_robot, robot_tag (also registered when srbm.robot_model is imported)
    _registered = True


def _register_side_schemas(cs: ConfigStore) -> None:
    """Schemas of the full-body and RL sides (plain dataclasses; their modules import no torch or
    MuJoCo), imported here so that importing srbm.config stays light."""
    from srbm.env.schema import register_env_schemas
    from srbm.fullbody.config import register_fullbody_schemas
    from srbm.rl.schema import register_train_schemas

    for register in (register_env_schemas, register_fullbody_schemas, register_train_schemas):
        register(cs)


CONFIG_DIR = str(Path(__file__).resolve().parent.parent / "conf")


def compose(overrides=(), config_name: str | None = "config"):
    """The app's config composed as the CLI composes it (Hydra's compose API over ``conf/``, the
    schemas registered): the one helper that benchmarks, tests and notebooks use.
    ``config_name=None`` composes only the groups the overrides add (``+env=cassie``, ...)."""
    from hydra import compose as hydra_compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
            return hydra_compose(config_name=config_name, overrides=list(overrides))
    finally:
        GlobalHydra.instance().clear()
